// Stability margins of the dual-stage loop broken at the plant inputs [umy, uf] (lti/margins.hpp):
// loop at a time (gimbal = umy, lens = uf) classical gain/phase margins and balanced disk
// margins, and the multi-loop disk margin bound, on a given stage model (nominal or measured),
// continuous or as the sampled loop of the implementation (ZOH plant at the control period, the
// controller discretized like check_robustness, N samples of computation delay).
//
// The loop is L = -C(s) G(s) (2 x 2): G the stages [umy, uf] -> [theta, omega, Ag eta, Ag eta'],
// C the linear part of the runtime controller (feedback_controller; u = C m is positive feedback,
// so -C is the negative-feedback gain margins expects).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/lti/margins.hpp"

namespace kestrel::dualstage {

struct InputLoopMargins {
  lti::LoopMargins loop;  // channels[0] gimbal (umy), channels[1] lens (uf)
  double sample_time = 0.0;
  int delay_samples = 0;
};

// stages: 4 outputs [theta, omega, Ag eta, Ag eta'], 2 inputs [umy, uf] (continuous).
// sample_time 0: the continuous loop (delay_samples must be 0).
InputLoopMargins input_loop_margins(const Design& design, Compensation compensation,
                                    const lti::StateSpace& stages, double sample_time = 0.0,
                                    int delay_samples = 0);

// The nominal and the measured (unmodeled dynamics, Pade delay) stage models.
lti::StateSpace nominal_stages(const PlantParameters& plant);
lti::StateSpace measured_stages(const PlantParameters& plant, const UnmodeledDynamics& unmodeled);

// {stable, gimbal: {gain_margin_db, gain_margin_hz, phase_margin_deg, phase_margin_hz,
// disk_gain_db, disk_phase_deg, disk_hz}, lens: {...}, multiloop: {disk_gain_db,
// disk_phase_deg}, sample_time, delay_samples, max_real_pole (continuous) or spectral_radius
// (sampled)}; a margin that does not exist is null (JSON has no infinity).
nlohmann::json margins_to_json(const InputLoopMargins& margins);

}  // namespace kestrel::dualstage
