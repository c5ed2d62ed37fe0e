#include "kestrel/dualstage/monte_carlo.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <tuple>
#include <utility>

#include "kestrel/base/parallel.hpp"
#include "kestrel/base/random.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::dualstage {

namespace {

void validate_range(const FactorRange& r, const char* name) {
  if (!(r.lower > 0.0) || !std::isfinite(r.upper))
    throw_invalid(name, "expected a factor range with 0 < lower <= upper, got [" +
                            format_double(r.lower) + ", " + format_double(r.upper) + "]");
  if (r.lower > r.upper)
    throw_invalid(name, "inverted range: lower " + format_double(r.lower) + " > upper " +
                            format_double(r.upper));
}

double percentile(const std::vector<double>& sorted, double p) {
  const double position = p * static_cast<double>(sorted.size() - 1);
  const std::size_t below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, sorted.size() - 1);
  const double fraction = position - static_cast<double>(below);
  return sorted[below] + fraction * (sorted[above] - sorted[below]);
}

// The acceptance check of one finished simulation; empty when it passed.
std::string failure_of(const SimulationMetrics& m, double limit_deg, double saturated_limit) {
  if (m.diverged) return "diverged at t = " + format_double(m.diverged_at) + " s";
  const double saturated = std::max(m.umy_saturated_fraction, m.uf_saturated_fraction);
  if (saturated > saturated_limit)
    return "saturated in " + format_double(saturated) + " of the steps (umy " +
           format_double(m.umy_saturated_fraction) + ", uf " +
           format_double(m.uf_saturated_fraction) + "), above the limit " +
           format_double(saturated_limit);
  if (!(m.max_error_deg <= limit_deg))
    return "max |e| " + format_double(m.max_error_deg) + " deg above the limit " +
           format_double(limit_deg) + " deg";
  if (m.stroke_exceeded)
    return "lens stroke exceeded (usage " + format_double(m.stroke_usage) + ")";
  return "";
}

}  // namespace

// Every range of MonteCarloBounds with its name (validate, set_bound).
constexpr std::pair<const char*, FactorRange MonteCarloBounds::*> kBoundFields[] = {
    {"inertia", &MonteCarloBounds::inertia},
    {"torque_constant", &MonteCarloBounds::torque_constant},
    {"back_emf_constant", &MonteCarloBounds::back_emf_constant},
    {"viscous", &MonteCarloBounds::viscous},
    {"coulomb", &MonteCarloBounds::coulomb},
    {"lens_frequency", &MonteCarloBounds::lens_frequency},
    {"lens_damping", &MonteCarloBounds::lens_damping},
    {"lens_input_gain", &MonteCarloBounds::lens_input_gain},
    {"resonance_frequency", &MonteCarloBounds::resonance_frequency},
    {"resonance_damping", &MonteCarloBounds::resonance_damping}};

void MonteCarloBounds::validate() const {
  for (const auto& [name, range] : kBoundFields)
    validate_range(this->*range, ("bounds." + std::string(name)).c_str());
}

void set_bound(MonteCarloBounds& bounds, const std::string& spec) {
  const std::size_t equals = spec.find('='), colon = spec.find(':', equals);
  if (equals == std::string::npos || colon == std::string::npos)
    throw InvalidInput("--bound '" + spec + "': expected name=lower:upper");
  const std::string name = spec.substr(0, equals);
  FactorRange* target = nullptr;
  std::string names;
  for (const auto& [field, range] : kBoundFields) {
    if (name == field) target = &(bounds.*range);
    names += names.empty() ? field : std::string(", ") + field;
  }
  if (!target)
    throw InvalidInput("--bound '" + spec + "': unknown parameter '" + name + "' (one of " + names +
                       ")");
  auto number = [&](const std::string& text) {
    std::size_t used = 0;
    double value = 0.0;
    try {
      value = std::stod(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != text.size())
      throw InvalidInput("--bound '" + spec + "': '" + text + "' is not a number");
    return value;
  };
  const FactorRange range{number(spec.substr(equals + 1, colon - equals - 1)),
                          number(spec.substr(colon + 1))};
  validate_range(range, ("bounds." + name).c_str());
  *target = range;
}

std::uint64_t draw_seed(std::uint64_t seed, int index) {
  return substream_seed(seed, static_cast<std::uint64_t>(index));
}

double draw_factor(SplitMix64& stream, const FactorRange& range) {
  return uniform(stream, range.lower, range.upper);
}

MonteCarloFactors draw_factors(const MonteCarloBounds& bounds, std::uint64_t seed) {
  SplitMix64 g(seed);
  MonteCarloFactors f;
  // Always draw every factor, in a fixed order, so a draw does not depend on the scenario.
  f.inertia = draw_factor(g, bounds.inertia);
  f.torque_constant = draw_factor(g, bounds.torque_constant);
  f.back_emf_constant = draw_factor(g, bounds.back_emf_constant);
  f.viscous = draw_factor(g, bounds.viscous);
  f.coulomb = draw_factor(g, bounds.coulomb);
  f.lens_frequency = draw_factor(g, bounds.lens_frequency);
  f.lens_damping = draw_factor(g, bounds.lens_damping);
  f.lens_input_gain = draw_factor(g, bounds.lens_input_gain);
  f.gimbal_resonance_frequency = draw_factor(g, bounds.resonance_frequency);
  f.gimbal_resonance_damping = draw_factor(g, bounds.resonance_damping);
  f.lens_resonance_frequency = draw_factor(g, bounds.resonance_frequency);
  f.lens_resonance_damping = draw_factor(g, bounds.resonance_damping);
  return f;
}

TruthPlantSettings apply_factors(const TruthPlantSettings& base, const MonteCarloFactors& f) {
  TruthPlantSettings truth = base;
  GimbalParameters& gimbal = truth.plant.gimbal;
  LensParameters& lens = truth.plant.lens;
  gimbal.inertia *= f.inertia;
  gimbal.torque_constant *= f.torque_constant;
  gimbal.back_emf_constant *= f.back_emf_constant;
  gimbal.viscous *= f.viscous;
  gimbal.coulomb *= f.coulomb;
  lens.natural_frequency *= f.lens_frequency;
  lens.damping *= f.lens_damping;
  lens.input_gain *= f.lens_input_gain;
  if (truth.unmodeled) {
    for (auto [pair, frequency, damping] :
         {std::tuple{&truth.unmodeled->gimbal, f.gimbal_resonance_frequency,
                     f.gimbal_resonance_damping},
          std::tuple{&truth.unmodeled->lens, f.lens_resonance_frequency,
                     f.lens_resonance_damping}}) {
      pair->zero_hz *= frequency;
      pair->pole_hz *= frequency;
      pair->damping *= damping;
    }
  }
  return truth;
}

TruthPlantSettings draw_truth(const TruthPlantSettings& base, const MonteCarloBounds& bounds,
                              std::uint64_t seed) {
  return apply_factors(base, draw_factors(bounds, seed));
}

Distribution distribution(std::vector<double> values) {
  Distribution d;
  if (values.empty()) return d;
  std::sort(values.begin(), values.end());
  d.min = values.front();
  d.p50 = percentile(values, 0.50);
  d.p90 = percentile(values, 0.90);
  d.p95 = percentile(values, 0.95);
  d.p99 = percentile(values, 0.99);
  d.max = values.back();
  return d;
}

void validate(const MonteCarloOptions& options) {
  if (options.runs < 1)
    throw_invalid("runs", "expected at least 1, got " + std::to_string(options.runs));
  if (options.threads < 0)
    throw_invalid("threads",
                  "expected >= 0 (0 = all cores), got " + std::to_string(options.threads));
  if (!(options.max_error_limit_deg > 0.0))
    throw_invalid("max_error_limit_deg",
                  "expected > 0, got " + format_double(options.max_error_limit_deg));
  if (!(options.max_saturated_fraction >= 0.0 && options.max_saturated_fraction <= 1.0))
    throw_invalid("max_saturated_fraction",
                  "expected in [0, 1], got " + format_double(options.max_saturated_fraction));
  options.bounds.validate();
}

MonteCarloDraw failed_draw(const Scenario& scenario_template, const MonteCarloOptions& options,
                           int index, const std::string& error) {
  MonteCarloDraw draw;
  draw.index = index;
  draw.seed = draw_seed(options.seed, index);
  draw.factors = draw_factors(options.bounds, draw.seed);
  draw.truth = apply_factors(scenario_template.truth, draw.factors);
  draw.failure = "simulation failed: " + error;
  draw.failed = true;
  return draw;
}

MonteCarloDraw run_draw(const ControllerModel& controller, const Scenario& scenario_template,
                        const MonteCarloOptions& options, int index) {
  MonteCarloDraw draw = failed_draw(scenario_template, options, index, "");
  try {
    Scenario scenario = scenario_template;
    scenario.log_interval = 0.0;
    scenario.truth = draw.truth;
    scenario.sensors = options.sensors;
    scenario.sensors.seed = draw_seed(options.sensors.seed, index);
    draw.metrics = simulate(controller, scenario).metrics;
    draw.failure =
        failure_of(draw.metrics, options.max_error_limit_deg, options.max_saturated_fraction);
  } catch (const std::exception& error) {
    draw.metrics = SimulationMetrics{};
    draw.failure = std::string("simulation failed: ") + error.what();
  }
  draw.failed = !draw.failure.empty();
  return draw;
}

MonteCarloSummary summarize(std::vector<MonteCarloDraw> draws) {
  MonteCarloSummary summary;
  summary.runs = static_cast<int>(draws.size());
  summary.draws = std::move(draws);
  // Worst: the first draw that did not finish (diverged or threw), else the largest max |e|.
  std::vector<double> max_error, rms_error, umy, uf, stroke;
  int worst_finished = -1, first_unfinished = -1;
  for (const MonteCarloDraw& draw : summary.draws) {
    summary.failures += draw.failed ? 1 : 0;
    const SimulationMetrics& m = draw.metrics;
    const bool finished_run = !m.diverged && draw.failure.rfind("simulation failed", 0) != 0;
    if (!finished_run) {
      if (first_unfinished < 0) first_unfinished = draw.index;
      continue;
    }
    max_error.push_back(m.max_error_deg);
    rms_error.push_back(m.rms_error_deg);
    umy.push_back(m.max_umy);
    uf.push_back(m.max_uf);
    stroke.push_back(m.stroke_usage);
    if (worst_finished < 0 ||
        m.max_error_deg >
            summary.draws[static_cast<std::size_t>(worst_finished)].metrics.max_error_deg)
      worst_finished = draw.index;
  }
  summary.worst_index = first_unfinished >= 0 ? first_unfinished : worst_finished;
  summary.max_error_deg = distribution(max_error);
  summary.rms_error_deg = distribution(rms_error);
  summary.max_umy = distribution(umy);
  summary.max_uf = distribution(uf);
  summary.stroke_usage = distribution(stroke);
  return summary;
}

MonteCarloSummary run_monte_carlo(const ControllerModel& controller, const PlantParameters& nominal,
                                  const MonteCarloOptions& options) {
  validate(options);
  options.sensors.validate(controller.Ts);
  const Scenario scenario_template = make_scenario(options.case_id, nominal, options.duration);

  std::vector<MonteCarloDraw> draws(static_cast<std::size_t>(options.runs));
  std::mutex progress_mutex;
  int finished = 0;
  parallel_for(options.runs, options.threads, [&](std::int64_t i) {
    draws[static_cast<std::size_t>(i)] = run_draw(controller, scenario_template, options, static_cast<int>(i));
    if (options.progress) {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      options.progress(++finished, options.runs);
    }
  });
  return summarize(std::move(draws));
}

}  // namespace kestrel::dualstage
