// The dual-stage design: what the H-inf step (design_dualstage) produces and what the runtime
// controller, the simulation and the code generator consume.
//
// Error state (equation (12)): x = [ec, ec', e, e'], ec = yd - theta, e = yd - theta - Ag eta.
// Augmented state (equation (21)): xe = [x (4); xW1 (W1.num_states()); xW2 (W2.num_states())],
// the W1 states driven by the virtual input v = [vy, vf] (acceleration units), the W2 states by
// Ce x = [e; ec]. The robust law is v = K xe; the applied voltages are
//   umy = (yd'' + theta_y^T phi_y + vy) / theta_yu^,   uf = (theta_f^T phi_f + vf / Ag) / theta_fu^
// (equations (14)-(16), full cancellation; docs/dualstage.md).
#pragma once

#include <string>
#include <vector>

#include "kestrel/dualstage/parameters.hpp"
#include "kestrel/lti/hinf_synthesis.hpp"
#include "kestrel/lti/state_space.hpp"

namespace kestrel::dualstage {

// Which model compensation runs around the robust gain.
enum class Compensation {
  adaptive,        // "AH": full model compensation (14)-(16) with adaptation (17)-(19)
  nominal_linear,  // "conventional H-inf" (H-lin): the same K plus the fixed nominal linear
                   // inversion (theta_y1 qr', theta_f1 eta, theta_f2 eta'); no yd'' feed-forward,
                   // no friction or offset compensation, no adaptation
  none,            // "H-raw": umy = vy / theta_yu, uf = vf / (Ag theta_fu)
};

// Adaptation (17)-(19): theta^ <- clip(theta^ + Ts Gamma tau, lower, upper), element-wise, which
// is the discontinuous projection for a diagonal Gamma.
struct AdaptationSettings {
  ParameterVector initial{};  // theta^(0)
  ParameterVector lower{};    // projection bounds
  ParameterVector upper{};
  ParameterVector gains{};            // diagonal of Gamma (0 = not adapted)
  double sign_regularization = 1e-4;  // sgn(v) ~ tanh(v / eps) in phi_y [rad/s] (the truth's)
};

// Defaults of docs/dualstage-model.md section 6 for the given nominal plant.
AdaptationSettings default_adaptation(const PlantParameters& nominal);

struct Design {
  PlantParameters nominal;  // the model the compensation and the weights are built on
  lti::StateSpace W1 = lti::StateSpace::gain(Matrix::Zero(2, 2));  // 2 x 2, on v, continuous
  lti::StateSpace W2 = lti::StateSpace::gain(Matrix::Zero(2, 2));  // 2 x 2, on [e; ec], continuous
  lti::StateSpace augmented = lti::StateSpace::gain(Matrix::Zero(0, 0));  // (21): in [w; v], out z
  Matrix K;                                                               // 2 x ne, v = K xe
  Matrix P;  // ne x ne, the H-inf ARE solution (sigma_i = d_i' P xe)
  double gamma_opt = 0.0;
  double gamma = 0.0;
  std::vector<lti::GammaTest> gamma_log;
  double control_period = 1e-4;  // [s], the controller runs discretely with ZOH
  AdaptationSettings adaptation;

  Index num_augmented_states() const { return K.cols(); }
};

}  // namespace kestrel::dualstage
