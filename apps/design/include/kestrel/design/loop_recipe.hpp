// `kestrel design` with `recipe: loop`: a single-loop output-feedback H-inf controller for the
// user's own plant, from measured FRFs to verified controller source (docs/user-guide.md,
// "Design for your own plant"). The loop is u = K e, e = r - y, S = 1/(1 + G K), T = G K S.
//
// Stages (each a function here, so that C++ callers and tests reach them one by one):
//  1. measurements: read every run (weights::read_frf_file), one grid (combine_measurements);
//  2. nominal: the given model, or identified from the runs (weights::identify_model, the delay
//     as a Pade approximation inside the model, so every later stage sees one rational G);
//  3. uncertainty: the radius of the runs about G (additive |G_r - G| or multiplicative
//     |G_r - G| / |G|), W1 fitted to it and certified between the grid points (weights/w1_fit);
//  4. weights: Wp = makeweight(dc_gain, [crossover, 1], hf_gain) on S; the effort gain on K S;
//  5. synthesis: augw(G_d, Wp, [W1; effort], -) (additive) or augw(G_d, Wp, effort, W1)
//     (multiplicative), G_d = G times a Pade model of the implementation delay (ZOH half sample
//     plus the computation delay), output-feedback gamma-iteration (DGKF), the controller at
//     (1 + suboptimality) gamma_opt, discretized at the sample time;
//  6. checks of the implemented discrete controller with its computation delay and the ZOH:
//     robust stability ||W1 K S|| (or ||W1 T||) < 1 on the nominal, and, independently, the
//     winding of det(1 + L_run) / det(1 + L_nominal) on every measured run; loop-at-a-time gain,
//     phase and disk margins on the nominal (exact sampled loop) and on every run (grid); the
//     spectral radius of the sampled closed loop on the nominal;
//  7. controller source (codegen::generate_state_space_module), compiled and replayed bit for
//     bit against the library's reference step on a closed-loop record;
//  8. summary.json, controller.json, report.html.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "kestrel/design/loop_config.hpp"
#include "kestrel/lti/frequency_response_data.hpp"
#include "kestrel/lti/hinf_synthesis.hpp"
#include "kestrel/lti/margins.hpp"
#include "kestrel/lti/state_space.hpp"
#include "kestrel/weights/identification.hpp"
#include "kestrel/weights/performance_weight.hpp"
#include "kestrel/weights/w1_fit.hpp"

namespace kestrel::design {

inline constexpr const char* kLoopSummaryFormat = "kestrel-loop-design-summary";

// Stage 1: every run of every file, on one grid (rad/s).
struct LoopMeasurements {
  std::vector<lti::FrequencyResponse> runs;
  std::vector<std::string> names;  // "run1.csv" or "file.uff #2"
  Vector frequencies;
  std::string grid;  // what combine_measurements did
};
// Throws InvalidInput naming the file (unreadable, not SISO, grids that do not overlap) or
// "plant.frf: ... covers up to X Hz, expected at least 3 x crossover_hz" when the data end
// before the loop's crossover band.
LoopMeasurements read_loop_measurements(const LoopConfig& config);

// Stage 2.
struct LoopNominal {
  lti::StateSpace model = lti::StateSpace::gain(Matrix::Zero(1, 1));  // continuous SISO
  bool identified = false;
  std::optional<weights::IdentificationResult> identification;
  double delay = 0.0;  // s, the identified delay (inside `model` as a Pade approximation)
};
LoopNominal loop_nominal(const LoopConfig& config, const LoopMeasurements& measurements);

// Stage 3.
struct LoopUncertainty {
  Vector radius;  // on measurements.frequencies
  weights::W1FitResult fit;
};
LoopUncertainty fit_loop_uncertainty(const LoopConfig& config, const LoopMeasurements& measurements,
                                     const lti::StateSpace& nominal);

// Stage 4 + 5.
struct LoopSynthesis {
  weights::PerformanceWeight performance{lti::StateSpace::gain(Matrix::Ones(1, 1))};
  lti::StateSpace design_plant = lti::StateSpace::gain(Matrix::Zero(1, 1));  // G_d
  lti::OutputFeedbackResult hinf;
  lti::StateSpace controller = lti::StateSpace::gain(Matrix::Zero(1, 1));  // continuous K
  lti::StateSpace discrete = lti::StateSpace::gain(Matrix::Zero(1, 1));    // K(z), Ts
};
// Throws std::runtime_error with the synthesis message when no controller results.
LoopSynthesis synthesize_loop(const LoopConfig& config, const lti::StateSpace& nominal,
                              const lti::StateSpace& W1);

// Stage 6: the checks of an implemented discrete controller (any: a test passes its own).
struct RunCheck {
  std::string name;
  lti::GridMargins margins;  // winding and closed_loop_stable set
  // The winding test is closed only when the grid holds every gain crossover: |L| > 1 at its
  // first point and < 1 at its last (else the data cannot show the loop's Nyquist curve whole).
  bool crossovers_on_grid = false;
  bool stable = false;  // the winding says stable, and crossovers_on_grid
};
struct LoopChecks {
  // ||W1 K S|| (additive) or ||W1 T|| (multiplicative) of the implemented controller on the
  // nominal, max over the measured grid and a dense log grid up to the Nyquist frequency.
  double robust_peak = 0.0;
  double robust_peak_hz = 0.0;
  bool robust_ok = false;  // robust_peak < 1 (meaningful with sampled_stable)
  std::vector<RunCheck> runs;
  bool runs_stable = false;
  lti::LoopMargins nominal_margins;  // of the exact sampled loop c2d_zoh(G) z^-N K
  double sampled_radius = 0.0;       // max |pole| of its closed loop
  bool sampled_stable = false;
  double bandwidth_hz = 0.0;  // first |S| = 1/sqrt(2) from below (nominal; NaN: never)
  double peak_sensitivity = 0.0, peak_sensitivity_hz = 0.0;
  // Worst over the runs (grid margins): smallest |GM|, |PM| and disk margin.
  double gain_margin_db = 0.0, phase_margin_deg = 0.0;
  lti::DiskMargin disk;
  bool certified() const { return robust_ok && runs_stable && sampled_stable; }
};
LoopChecks check_loop_controller(const LoopMeasurements& measurements,
                                 const lti::StateSpace& nominal, const lti::StateSpace& W1,
                                 weights::UncertaintyForm form, const lti::StateSpace& discrete,
                                 Index computation_delay);

// Stage 7: the golden record, e[k] of the nominal sampled loop's step response (the plant
// c2d_zoh(G), N samples of delay, the library's reference step of the module), `steps` long.
std::vector<double> record_loop_errors(const lti::StateSpace& nominal,
                                       const lti::StateSpace& discrete, Index computation_delay,
                                       int steps);
struct LoopReplay {
  int steps = 0;
  int mismatches = 0;
  int first_mismatch = -1;
  double max_abs_difference = 0.0;
  bool forbidden_symbols = false;
  std::string message;
  bool passed() const { return steps > 0 && mismatches == 0 && !forbidden_symbols; }
};
// Compiles the module (with `cxx`, in `dir`) and a driver, replays `errors` and compares the
// status (0) and u bit for bit with codegen::reference_step. Throws std::runtime_error with the
// compiler log when it does not compile.
LoopReplay replay_loop_controller(const lti::StateSpace& discrete,
                                  const std::vector<double>& errors,
                                  const std::filesystem::path& dir, const std::string& cxx);

struct LoopRunOptions {
  std::filesystem::path config;  // where `config` was read from (named in summary.json)
  bool skip_compile = false;     // generate the controller source, do not compile/replay it
};

// Runs the stages ("[i/8] name ..." on `progress`), writing every file under `dir` (fresh,
// empty; the caller makes it appear whole, io::StagedDirectory), and returns summary.json's
// contents. Throws std::runtime_error naming the stage that failed (bad data included: a
// configuration is checked by read_loop_config, data only when read). A check that fails is not an
// error: it is in summary["verdict"]["failed"] (failed_checks).
nlohmann::json run_loop_recipe(const LoopConfig& config, const LoopRunOptions& options,
                               const std::filesystem::path& dir, std::ostream* progress);

// The checks that failed, each "name: numbers" (empty: certified and verified).
std::vector<std::string> failed_checks(const nlohmann::json& summary);

// The one-line result.
std::string loop_summary_line(const nlohmann::json& summary);

}  // namespace kestrel::design
