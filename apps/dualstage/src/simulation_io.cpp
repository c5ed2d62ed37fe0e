#include "kestrel/dualstage/simulation_io.hpp"

#include "kestrel/dualstage/config.hpp"
#include "kestrel/io/csv_table.hpp"

namespace kestrel::dualstage {

using nlohmann::json;

namespace {

constexpr const char* kParameterKeys[kNumAdaptedParameters] = {
    "theta_yu", "theta_y1", "theta_y2", "theta_y3", "theta_fu", "theta_f1", "theta_f2", "theta_f3"};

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

json monte_carlo_to_json(const MonteCarloSummary& s, const MonteCarloOptions& options) {
  json failures = json::array(), draws = json::array();
  for (const MonteCarloDraw& d : s.draws) {
    json draw = {{"index", d.index},
                 {"seed", d.seed},
                 {"failed", d.failed},
                 {"metrics", metrics_to_json(d.metrics)}};
    if (d.failed) {
      draw["failure"] = d.failure;
      failures.push_back({{"index", d.index},
                          {"seed", d.seed},
                          {"failure", d.failure},
                          {"truth", truth_to_json(d.truth)}});
    }
    draws.push_back(std::move(draw));
  }
  const MonteCarloBounds& b = options.bounds;
  auto range = [](const FactorRange& r) { return json::array({r.lower, r.upper}); };
  json out = {{"format", kMonteCarloFormat},
              {"version", kSimulationFormatVersion},
              {"case", to_string(options.case_id)},
              {"runs", s.runs},
              {"seed", options.seed},
              {"max_error_limit_deg", options.max_error_limit_deg},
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
                {"resonance_damping", range(b.resonance_damping)}}},
              {"failures", s.failures},
              {"worst_index", s.worst_index},
              {"max_error_deg", distribution_to_json(s.max_error_deg)},
              {"rms_error_deg", distribution_to_json(s.rms_error_deg)},
              {"max_umy", distribution_to_json(s.max_umy)},
              {"max_uf", distribution_to_json(s.max_uf)},
              {"stroke_usage", distribution_to_json(s.stroke_usage)},
              {"failed_draws", std::move(failures)},
              {"draws", std::move(draws)}};
  if (s.worst_index >= 0)
    out["worst_truth"] = truth_to_json(s.draws[static_cast<std::size_t>(s.worst_index)].truth);
  return out;
}

std::string series_csv(const SimulationResult& result) {
  return io::format_csv_table(result.header, result.series);
}

}  // namespace kestrel::dualstage
