#include "kestrel/dualstage/design_margins.hpp"

#include <cmath>
#include <numbers>

#include "kestrel/lti/discretization.hpp"
#include "kestrel/lti/interconnect.hpp"

namespace kestrel::dualstage {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

nlohmann::json finite_or_null(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}

nlohmann::json channel_json(const lti::ChannelMargins& c) {
  return {{"gain_margin_db", finite_or_null(c.classical.gain_margin_db)},
          {"gain_margin_hz", finite_or_null(c.classical.gain_margin_frequency / kTwoPi)},
          {"phase_margin_deg", finite_or_null(c.classical.phase_margin_deg)},
          {"phase_margin_hz", finite_or_null(c.classical.phase_margin_frequency / kTwoPi)},
          {"disk_gain_db", finite_or_null(c.disk.gain_db)},
          {"disk_phase_deg", finite_or_null(c.disk.phase_deg)},
          {"disk_hz", finite_or_null(c.disk.frequency / kTwoPi)}};
}

}  // namespace

lti::StateSpace nominal_stages(const PlantParameters& plant) {
  return lti::append(gimbal_nominal_model(plant.gimbal), lens_nominal_model(plant.lens));
}

lti::StateSpace measured_stages(const PlantParameters& plant, const UnmodeledDynamics& unmodeled) {
  return lti::append(gimbal_measured_model(plant.gimbal, unmodeled),
                     lens_measured_model(plant.lens, unmodeled));
}

InputLoopMargins input_loop_margins(const Design& design, Compensation compensation,
                                    const lti::StateSpace& stages, double sample_time,
                                    int delay_samples) {
  if (delay_samples < 0 || (sample_time == 0.0 && delay_samples != 0))
    throw_invalid("delay_samples",
                  "expected 0 for a continuous loop and >= 0 for a sampled one, "
                  "got " +
                      std::to_string(delay_samples));
  const lti::StateSpace negative_controller = -feedback_controller(design, compensation);
  InputLoopMargins out;
  out.sample_time = sample_time;
  out.delay_samples = delay_samples;
  if (sample_time == 0.0) {
    out.loop = lti::loop_margins(negative_controller * stages);
    return out;
  }
  const lti::StateSpace plant_d = lti::c2d(stages, sample_time);
  const lti::StateSpace controller_d = lti::c2d(negative_controller, sample_time);
  const lti::StateSpace delayed = plant_d * lti::sample_delay(2, delay_samples, sample_time);
  out.loop = lti::loop_margins(controller_d * delayed);
  return out;
}

nlohmann::json margins_to_json(const InputLoopMargins& m) {
  const lti::DiskMargin& multi = m.loop.multiloop.bound;
  nlohmann::json out = {{"stable", m.loop.closed_loop_stable},
                        {"gimbal", channel_json(m.loop.channels.at(0))},
                        {"lens", channel_json(m.loop.channels.at(1))},
                        {"multiloop",
                         {{"disk_gain_db", finite_or_null(multi.gain_db)},
                          {"disk_phase_deg", finite_or_null(multi.phase_deg)}}},
                        {"sample_time", m.sample_time},
                        {"delay_samples", m.delay_samples}};
  // The closed-loop poles: max Re (continuous) or max modulus (sampled).
  out[m.sample_time > 0.0 ? "spectral_radius" : "max_real_pole"] =
      m.loop.closed_loop_stability_margin;
  return out;
}

}  // namespace kestrel::dualstage
