#include "kestrel/dualstage/simulation_io.hpp"

#include <limits>

#include "kestrel/dualstage/config.hpp"
#include "kestrel/io/csv_table.hpp"

namespace kestrel::dualstage {

using nlohmann::json;

namespace {

constexpr const char* kParameterKeys[kNumAdaptedParameters] = {
    "theta_yu", "theta_y1", "theta_y2", "theta_y3", "theta_fu", "theta_f1", "theta_f2", "theta_f3"};

double number(const json& value) {
  return value.is_null() ? std::numeric_limits<double>::quiet_NaN() : value.get<double>();
}

json pair_to_json(const ResonancePair& pair) {
  return {{"zero_hz", pair.zero_hz}, {"pole_hz", pair.pole_hz}, {"damping", pair.damping}};
}

}  // namespace

json parameter_vector_to_json(const ParameterVector& theta) {
  json out = json::object();
  for (std::size_t i = 0; i < kNumAdaptedParameters; ++i) out[kParameterKeys[i]] = theta[i];
  return out;
}

json metrics_to_json(const SimulationMetrics& m) {
  json out = {{"diverged", m.diverged},
              {"max_error_deg", m.max_error_deg},
              {"rms_error_deg", m.rms_error_deg},
              {"max_coarse_error_deg", m.max_coarse_error_deg},
              {"first_period_max_error_deg", m.first_period_max_error_deg},
              {"last_period_max_error_deg", m.last_period_max_error_deg},
              {"max_umy", m.max_umy},
              {"max_uf", m.max_uf},
              {"umy_saturated_fraction", m.umy_saturated_fraction},
              {"uf_saturated_fraction", m.uf_saturated_fraction},
              {"max_eta", m.max_eta},
              {"stroke_usage", m.stroke_usage},
              {"stroke_exceeded", m.stroke_exceeded},
              {"final_estimates", parameter_vector_to_json(m.final_estimates)},
              {"coulomb_error_at_check", m.coulomb_error_at_check},
              {"coulomb_error_final", m.coulomb_error_final}};
  if (m.diverged) out["diverged_at"] = m.diverged_at;
  return out;
}

json truth_to_json(const TruthPlantSettings& t) {
  json out = {{"plant", plant_parameters_to_json(t.plant)},
              {"sign_regularization", t.sign_regularization},
              {"stribeck_ratio", t.stribeck_ratio},
              {"stribeck_velocity", t.stribeck_velocity},
              {"cable_stiffness", t.cable_stiffness},
              {"disturbance_amplitude", t.disturbance_amplitude},
              {"disturbance_frequency", t.disturbance_frequency}};
  if (t.unmodeled)
    out["unmodeled"] = {{"gimbal", pair_to_json(t.unmodeled->gimbal)},
                        {"lens", pair_to_json(t.unmodeled->lens)},
                        {"coil_pole_hz", t.unmodeled->coil_pole_hz},
                        {"delay", t.unmodeled->delay}};
  return out;
}

json distribution_to_json(const Distribution& d) {
  return {{"min", d.min}, {"p50", d.p50}, {"p90", d.p90},
          {"p95", d.p95}, {"p99", d.p99}, {"max", d.max}};
}

SimulationMetrics metrics_from_json(const json& j) {
  SimulationMetrics m;
  m.diverged = j.at("diverged").get<bool>();
  m.max_error_deg = number(j.at("max_error_deg"));
  m.rms_error_deg = number(j.at("rms_error_deg"));
  m.max_coarse_error_deg = number(j.at("max_coarse_error_deg"));
  m.first_period_max_error_deg = number(j.at("first_period_max_error_deg"));
  m.last_period_max_error_deg = number(j.at("last_period_max_error_deg"));
  m.max_umy = number(j.at("max_umy"));
  m.max_uf = number(j.at("max_uf"));
  m.umy_saturated_fraction = number(j.at("umy_saturated_fraction"));
  m.uf_saturated_fraction = number(j.at("uf_saturated_fraction"));
  m.max_eta = number(j.at("max_eta"));
  m.stroke_usage = number(j.at("stroke_usage"));
  m.stroke_exceeded = j.at("stroke_exceeded").get<bool>();
  const json& estimates = j.at("final_estimates");
  for (std::size_t i = 0; i < kNumAdaptedParameters; ++i)
    m.final_estimates[i] = number(estimates.at(kParameterKeys[i]));
  m.coulomb_error_at_check = number(j.at("coulomb_error_at_check"));
  m.coulomb_error_final = number(j.at("coulomb_error_final"));
  if (m.diverged) m.diverged_at = number(j.at("diverged_at"));
  return m;
}

json factors_to_json(const MonteCarloFactors& f) {
  return {{"inertia", f.inertia},
          {"torque_constant", f.torque_constant},
          {"back_emf_constant", f.back_emf_constant},
          {"viscous", f.viscous},
          {"coulomb", f.coulomb},
          {"lens_frequency", f.lens_frequency},
          {"lens_damping", f.lens_damping},
          {"lens_input_gain", f.lens_input_gain},
          {"gimbal_resonance_frequency", f.gimbal_resonance_frequency},
          {"gimbal_resonance_damping", f.gimbal_resonance_damping},
          {"lens_resonance_frequency", f.lens_resonance_frequency},
          {"lens_resonance_damping", f.lens_resonance_damping}};
}

MonteCarloFactors factors_from_json(const json& j) {
  MonteCarloFactors f;
  f.inertia = j.at("inertia").get<double>();
  f.torque_constant = j.at("torque_constant").get<double>();
  f.back_emf_constant = j.at("back_emf_constant").get<double>();
  f.viscous = j.at("viscous").get<double>();
  f.coulomb = j.at("coulomb").get<double>();
  f.lens_frequency = j.at("lens_frequency").get<double>();
  f.lens_damping = j.at("lens_damping").get<double>();
  f.lens_input_gain = j.at("lens_input_gain").get<double>();
  f.gimbal_resonance_frequency = j.at("gimbal_resonance_frequency").get<double>();
  f.gimbal_resonance_damping = j.at("gimbal_resonance_damping").get<double>();
  f.lens_resonance_frequency = j.at("lens_resonance_frequency").get<double>();
  f.lens_resonance_damping = j.at("lens_resonance_damping").get<double>();
  return f;
}

namespace {

// An exception in the simulation, as opposed to a finished run outside the limits.
bool is_error(const MonteCarloDraw& d) { return d.failure.rfind("simulation failed", 0) == 0; }

}  // namespace

json draw_to_json(const MonteCarloDraw& d) {
  json row = {{"index", d.index},
              {"seed", d.seed},
              {"status", !d.failed     ? "ok"
                         : is_error(d) ? "error"
                                       : "failed"}};
  if (d.failed) row["failure"] = d.failure;
  row["parameters"] = factors_to_json(d.factors);
  if (!is_error(d)) row["metrics"] = metrics_to_json(d.metrics);
  return row;
}

MonteCarloDraw draw_from_json(const json& row, const TruthPlantSettings& base) {
  MonteCarloDraw d;
  d.index = row.at("index").get<int>();
  d.seed = row.at("seed").get<std::uint64_t>();
  d.failed = row.at("status").get<std::string>() != "ok";
  if (d.failed) d.failure = row.at("failure").get<std::string>();
  d.factors = factors_from_json(row.at("parameters"));
  d.truth = apply_factors(base, d.factors);
  if (row.contains("metrics")) d.metrics = metrics_from_json(row.at("metrics"));
  return d;
}

json monte_carlo_options_to_json(const MonteCarloOptions& options) {
  const MonteCarloBounds& b = options.bounds;
  auto range = [](const FactorRange& r) { return json::array({r.lower, r.upper}); };
  return {{"case", to_string(options.case_id)},
          {"runs", options.runs},
          {"seed", options.seed},
          {"duration", options.duration},
          {"max_error_limit_deg", options.max_error_limit_deg},
          {"max_saturated_fraction", options.max_saturated_fraction},
          {"sensors", sensor_settings_to_json(options.sensors)},
          {"bounds",
           {{"inertia", range(b.inertia)},
            {"torque_constant", range(b.torque_constant)},
            {"back_emf_constant", range(b.back_emf_constant)},
            {"viscous", range(b.viscous)},
            {"coulomb", range(b.coulomb)},
            {"lens_frequency", range(b.lens_frequency)},
            {"lens_damping", range(b.lens_damping)},
            {"lens_input_gain", range(b.lens_input_gain)},
            {"resonance_frequency", range(b.resonance_frequency)},
            {"resonance_damping", range(b.resonance_damping)}}}};
}

json monte_carlo_to_json(const MonteCarloSummary& s, const MonteCarloOptions& options) {
  json failures = json::array();
  for (const MonteCarloDraw& d : s.draws)
    if (d.failed)
      failures.push_back({{"index", d.index},
                          {"seed", d.seed},
                          {"failure", d.failure},
                          {"parameters", factors_to_json(d.factors)},
                          {"truth", truth_to_json(d.truth)}});
  json out = {{"format", kMonteCarloFormat}, {"version", kMonteCarloFormatVersion}};
  out.update(monte_carlo_options_to_json(options));
  out.update({{"failures", s.failures},
              {"worst_index", s.worst_index},
              {"max_error_deg", distribution_to_json(s.max_error_deg)},
              {"rms_error_deg", distribution_to_json(s.rms_error_deg)},
              {"max_umy", distribution_to_json(s.max_umy)},
              {"max_uf", distribution_to_json(s.max_uf)},
              {"stroke_usage", distribution_to_json(s.stroke_usage)},
              {"failed_draws", std::move(failures)},
              {"rows", "runs.jsonl"}});
  if (s.worst_index >= 0) {
    const MonteCarloDraw& worst = s.draws[static_cast<std::size_t>(s.worst_index)];
    out["worst_parameters"] = factors_to_json(worst.factors);
    out["worst_truth"] = truth_to_json(worst.truth);
  }
  return out;
}

std::string series_csv(const SimulationResult& result) {
  return io::format_csv_table(result.header, result.series);
}

}  // namespace kestrel::dualstage
