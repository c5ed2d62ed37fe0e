#include "kestrel/dualstage/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace kestrel::dualstage {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kDeg = 180.0 / std::numbers::pi;

void require_positive(double value, const char* name) {
  if (!(value > 0.0) || !std::isfinite(value))
    throw_invalid(name, "expected a finite value > 0, got " + format_double(value));
}

std::vector<std::string> series_header() {
  return {"t",  "yd",    "theta", "theta_b", "eta",   "los",   "e",     "ec",    "umy",
          "uf", "th_yu", "th_y1", "th_y2",   "th_y3", "th_fu", "th_f1", "th_f2", "th_f3"};
}

}  // namespace

Reference SineReference::at(double t) const {
  const double w = kTwoPi * frequency;
  return {amplitude * std::sin(w * t), amplitude * w * std::cos(w * t),
          -amplitude * w * w * std::sin(w * t)};
}

const char* to_string(CaseId id) {
  switch (id) {
    case CaseId::case1:
      return "case1";
    case CaseId::case2:
      return "case2";
    case CaseId::case3:
      return "case3";
    case CaseId::experiment:
      return "experiment";
  }
  return "?";
}

CaseId case_from_string(const std::string& name) {
  if (name == "1" || name == "case1") return CaseId::case1;
  if (name == "2" || name == "case2") return CaseId::case2;
  if (name == "3" || name == "case3") return CaseId::case3;
  if (name == "experiment" || name == "x") return CaseId::experiment;
  throw_invalid("case", "expected 1, 2, 3 or experiment, got '" + name + "'");
}

Scenario make_scenario(CaseId id, const PlantParameters& nominal, double duration) {
  Scenario s;
  s.name = to_string(id);
  s.truth.plant = nominal;
  const double deg = 1.0 / kDeg;
  switch (id) {
    case CaseId::case1:
      s.duration = 10.0;
      s.reference = {5.0 * deg, 0.3};
      break;
    case CaseId::case2:
      s.duration = 5.0;
      s.base = {2.0 * deg, 2.0};
      break;
    case CaseId::case3:
      s.duration = 6.0;
      s.base = {2.0 * deg, 2.0};
      s.truth.plant.gimbal.coulomb = 1.1 * nominal.gimbal.coulomb;
      s.truth.stribeck_ratio = 1.0;  // so that the estimate can be checked exactly
      s.period = 0.5;
      s.estimate_check_time = 3.0;
      break;
    case CaseId::experiment:
      s.duration = 5.0;
      s.base = {2.0 * deg, 2.0};
      s.truth.unmodeled = UnmodeledDynamics{};
      break;
  }
  if (duration > 0.0) s.duration = duration;
  return s;
}

double coulomb_estimate_error(const ParameterVector& estimates, const TruthPlantSettings& truth) {
  const double exact = truth.plant.gimbal.theta_y2();
  return std::abs(estimates[kThetaY2] - exact) / exact;
}

SimulationResult simulate(const ControllerModel& controller, const Scenario& scenario) {
  require_positive(scenario.duration, "duration");
  require_positive(scenario.max_step, "max_step");
  if (!(scenario.log_interval >= 0.0))
    throw_invalid("log_interval", "expected >= 0, got " + format_double(scenario.log_interval));
  if (!(scenario.metric_start >= 0.0) || scenario.metric_start >= scenario.duration)
    throw_invalid("metric_start",
                  "expected in [0, duration), got " + format_double(scenario.metric_start));
  const TruthPlant plant(scenario.truth);
  const double Ts = controller.Ts;
  const long substeps = std::max(1L, static_cast<long>(std::ceil(Ts / scenario.max_step - 1e-9)));
  const double h = Ts / static_cast<double>(substeps);
  const long steps = static_cast<long>(std::llround(scenario.duration / Ts));
  const std::optional<UnmodeledDynamics>& um = scenario.truth.unmodeled;
  const long delay_steps = um ? std::lround(um->delay / h) : 0L;
  MeasurementChannel channel(scenario.sensors, Ts);
  // The voltages commanded at step k reach the amplifiers at step k + delay (held, DAC-quantized).
  const long delay = scenario.sensors.ideal ? 0L : scenario.sensors.computation_delay;
  std::vector<double> umy_history(static_cast<std::size_t>(steps), 0.0);
  std::vector<double> uf_history(static_cast<std::size_t>(steps), 0.0);

  SimulationResult result;
  SimulationMetrics& m = result.metrics;
  const long log_every =
      scenario.log_interval > 0.0 ? std::max(1L, std::lround(scenario.log_interval / Ts)) : 0L;
  if (log_every > 0) {
    result.header = series_header();
    result.series.resize(steps / log_every + 1, static_cast<Index>(result.header.size()));
  }
  Index rows = 0;

  ControllerData data = make_controller_data(controller);
  PlantState x = plant.initial_state(scenario.reference.at(0.0).yd_rate);
  const double stroke = scenario.truth.plant.lens.stroke;
  double sum_sq = 0.0;
  long count = 0, umy_sat = 0, uf_sat = 0;
  const long check_step =
      scenario.estimate_check_time > 0.0 ? std::lround(scenario.estimate_check_time / Ts) : -1;
  const double last_period_start = scenario.duration - scenario.period;

  for (long k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * Ts;
    const Reference r = scenario.reference.at(t);
    const Measurements y = channel.measure(x[kTheta], x[kOmega], scenario.base.angle(t),
                                           scenario.base.rate(t), x[kEta], x[kEtaRate]);
    const double e = r.yd - plant.line_of_sight(x);
    const double ec = r.yd - x[kTheta];
    if (!std::isfinite(e) || std::abs(e) > scenario.divergence_limit) {
      m.diverged = true;
      m.diverged_at = t;
      break;
    }
    if (k == check_step)
      m.coulomb_error_at_check = coulomb_estimate_error(data.theta_hat, scenario.truth);
    const ControlOutput u = controller_step(controller, data, y, r);
    umy_history[static_cast<std::size_t>(k)] = channel.dac(u.umy, controller.umy_limit);
    uf_history[static_cast<std::size_t>(k)] = channel.dac(u.uf, controller.uf_limit);

    const double abs_e = std::abs(e) * kDeg;
    if (t >= scenario.metric_start) {
      m.max_error_deg = std::max(m.max_error_deg, abs_e);
      m.max_coarse_error_deg = std::max(m.max_coarse_error_deg, std::abs(ec) * kDeg);
      sum_sq += abs_e * abs_e;
      ++count;
    }
    if (scenario.period > 0.0) {
      if (t < scenario.period)
        m.first_period_max_error_deg = std::max(m.first_period_max_error_deg, abs_e);
      if (t >= last_period_start)
        m.last_period_max_error_deg = std::max(m.last_period_max_error_deg, abs_e);
    }
    m.max_umy = std::max(m.max_umy, std::abs(u.umy));
    m.max_uf = std::max(m.max_uf, std::abs(u.uf));
    umy_sat += data.umy_saturated ? 1 : 0;
    uf_sat += data.uf_saturated ? 1 : 0;
    m.max_eta = std::max(m.max_eta, std::abs(x[kEta]));

    if (log_every > 0 && k % log_every == 0) {
      auto row = result.series.row(rows++);
      row(0) = t;
      row(1) = r.yd;
      row(2) = x[kTheta];
      row(3) = scenario.base.angle(t);
      row(4) = x[kEta];
      row(5) = plant.line_of_sight(x);
      row(6) = e;
      row(7) = ec;
      row(8) = u.umy;
      row(9) = u.uf;
      for (std::size_t i = 0; i < kNumAdaptedParameters; ++i)
        row(10 + static_cast<Index>(i)) = data.theta_hat[i];
    }

    // Plant over [t, t + Ts): umy held, uf held and delayed by delay_steps RK4 steps, both
    // commanded `delay` periods earlier.
    PlantInput input{k >= delay ? umy_history[static_cast<std::size_t>(k - delay)] : 0.0, 0.0};
    for (long s = 0; s < substeps; ++s) {
      const long j = (k - delay) * substeps + s - delay_steps;
      input.uf = j >= 0 ? uf_history[static_cast<std::size_t>(j / substeps)] : 0.0;
      plant.rk4_step(t + static_cast<double>(s) * h, h, x, input, scenario.base);
    }
  }
  if (log_every > 0) result.series.conservativeResize(rows, result.series.cols());
  m.rms_error_deg = count > 0 ? std::sqrt(sum_sq / static_cast<double>(count)) : 0.0;
  m.umy_saturated_fraction =
      steps > 0 ? static_cast<double>(umy_sat) / static_cast<double>(steps) : 0.0;
  m.uf_saturated_fraction =
      steps > 0 ? static_cast<double>(uf_sat) / static_cast<double>(steps) : 0.0;
  m.stroke_usage = m.max_eta / stroke;
  m.stroke_exceeded = m.max_eta > stroke;
  m.final_estimates = data.theta_hat;
  m.coulomb_error_final = coulomb_estimate_error(data.theta_hat, scenario.truth);
  return result;
}

}  // namespace kestrel::dualstage
