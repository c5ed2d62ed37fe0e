// Monte-Carlo robustness of the dual-stage loop: N random truth plants around the design's
// nominal one, each simulated in one scenario (default: the experiment case, i.e. with the
// unmodeled dynamics of section 4) and checked against acceptance limits.
//
// Draw i uses its own generator, seeded with output i of a SplitMix64 stream from seed, so every
// draw, and therefore the summary, is the same whatever the number of threads and the order they
// finish in.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "kestrel/dualstage/simulation.hpp"

namespace kestrel::dualstage {

// A uniform draw of a multiplicative factor on a nominal value, in [lower, upper].
struct FactorRange {
  double lower = 1.0;
  double upper = 1.0;
};

// The uncertain parameters, each a factor on its value in the scenario's truth plant.
struct MonteCarloBounds {
  FactorRange inertia{0.8, 1.2};            // Js
  FactorRange torque_constant{0.9, 1.1};    // Kt
  FactorRange back_emf_constant{0.9, 1.1};  // Ke
  FactorRange viscous{0.5, 2.0};            // Bfy
  FactorRange coulomb{0.8, 1.2};            // Afy
  // The fine loop is the sensitive one (docs/dualstage.md): with the nominal spring cancelled, a
  // true wf 10 percent low or Af 20 percent high locks the lens at its stroke.
  FactorRange lens_frequency{0.95, 1.05};  // wf
  FactorRange lens_damping{0.8, 1.2};      // df
  FactorRange lens_input_gain{0.9, 1.1};   // Af
  // Unmodeled dynamics (when the scenario has them): both frequencies of each pair scale by the
  // same factor (the zero/pole ratio is the mode's mass ratio), the damping by its own.
  FactorRange resonance_frequency{0.9, 1.1};
  FactorRange resonance_damping{0.8, 1.2};

  // Throws InvalidInput "<field>: ..." for inverted or non-positive ranges.
  void validate() const;
};

// Sets one range from "name=lower:upper" (name as in MonteCarloBounds, e.g.
// "lens_frequency=0.9:1.1"); throws InvalidInput naming the problem (unknown name, malformed
// numbers, an invalid range).
void set_bound(MonteCarloBounds& bounds, const std::string& spec);

struct MonteCarloOptions {
  int runs = 100;
  std::uint64_t seed = 1;
  int threads = 0;  // 0 = std::thread::hardware_concurrency()
  CaseId case_id = CaseId::experiment;
  double duration = 0.0;  // <= 0: the scenario's default
  MonteCarloBounds bounds;
  double max_error_limit_deg = 0.011;  // a draw fails above this max |e| (the paper's AH)
  // A draw fails when either amplifier is at its limit in more than this fraction of the
  // control steps (a loop that lives in saturation is not the loop that was designed).
  double max_saturated_fraction = 0.01;
  // The measurement channel of every draw; draw i's noise streams are seeded with output i of
  // the SplitMix64 stream from sensors.seed (draw_seed), so each draw sees its own noise.
  SensorSettings sensors = ideal_sensors();
  // Called after each finished draw with (finished, runs), from the worker threads but never
  // concurrently.
  std::function<void(int, int)> progress;
};

// One draw's factors (the parameters of a run), in the order they are drawn.
struct MonteCarloFactors {
  double inertia = 1.0, torque_constant = 1.0, back_emf_constant = 1.0, viscous = 1.0,
         coulomb = 1.0, lens_frequency = 1.0, lens_damping = 1.0, lens_input_gain = 1.0,
         gimbal_resonance_frequency = 1.0, gimbal_resonance_damping = 1.0,
         lens_resonance_frequency = 1.0, lens_resonance_damping = 1.0;
};

struct MonteCarloDraw {
  int index = 0;
  std::uint64_t seed = 0;  // of this draw's generator
  MonteCarloFactors factors;
  TruthPlantSettings truth;
  SimulationMetrics metrics;
  bool failed = false;
  std::string failure;  // why (diverged, error above the limit, stroke, invalid draw ...)
};

// Percentiles by linear interpolation between order statistics (numpy's default).
struct Distribution {
  double min = 0.0, p50 = 0.0, p90 = 0.0, p95 = 0.0, p99 = 0.0, max = 0.0;
};

struct MonteCarloSummary {
  int runs = 0;
  int failures = 0;
  int worst_index = -1;        // the draw with the largest max |e|
  Distribution max_error_deg;  // over the draws that ran to the end
  Distribution rms_error_deg;
  Distribution max_umy, max_uf, stroke_usage;
  std::vector<MonteCarloDraw> draws;  // all, in index order
};

// One draw's factors within bounds, from its generator's seed.
MonteCarloFactors draw_factors(const MonteCarloBounds& bounds, std::uint64_t draw_seed);
// The base settings with the factors applied.
TruthPlantSettings apply_factors(const TruthPlantSettings& base, const MonteCarloFactors& factors);
// One draw's truth plant: apply_factors(base, draw_factors(bounds, draw_seed)).
TruthPlantSettings draw_truth(const TruthPlantSettings& base, const MonteCarloBounds& bounds,
                              std::uint64_t draw_seed);

// The seed of draw i: output i (from 0) of the SplitMix64 stream started at seed.
std::uint64_t draw_seed(std::uint64_t seed, int index);

// Throws InvalidInput for bad options (runs, threads, limit, bounds).
void validate(const MonteCarloOptions& options);

// Draw index of a campaign: its factors applied to scenario_template's truth, simulated and
// checked against the limit. Never throws: a simulation that throws is a failed draw.
MonteCarloDraw run_draw(const ControllerModel& controller, const Scenario& scenario_template,
                        const MonteCarloOptions& options, int index);
// The draw recorded when its run failed with `error` (no metrics): failure "simulation failed:
// <error>".
MonteCarloDraw failed_draw(const Scenario& scenario_template, const MonteCarloOptions& options,
                           int index, const std::string& error);
// Failures, worst draw and distributions of draws (all runs, in index order).
MonteCarloSummary summarize(std::vector<MonteCarloDraw> draws);

// Runs every draw on a pool of options.threads threads. Throws InvalidInput for bad options.
MonteCarloSummary run_monte_carlo(const ControllerModel& controller, const PlantParameters& nominal,
                                  const MonteCarloOptions& options);

Distribution distribution(std::vector<double> values);

}  // namespace kestrel::dualstage
