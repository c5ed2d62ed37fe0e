// The runtime AH controller: discrete (period Ts, zero-order hold), the W1 and W2 states inside
// it, the error state of equation (12) from the measurements, the robust law v = K xe and the
// model compensation (14)-(16) with the adaptation laws (17)-(19).
//
// Shape (Pinocchio's Model/Data split, what issue 7 generates code from):
//   ControllerModel  const, built once by make_controller (validates, discretizes, allocates);
//   ControllerData   caller-owned state and workspace, sized by make_controller_data;
//   controller_step  model x data x measurements -> voltages; allocates nothing, throws nothing.
//
// Per step k (all at t = k Ts):
//   x   = [yd - theta, yd' - w, yd - theta - Ag eta, yd' - w - Ag eta']      (12)
//   xe  = [x; xW1; xW2],  v = [vy; vf] = K xe                                (25)
//   adaptive:       umy = (yd'' + th_y' phi_y + vy) / th_yu,  uf = (th_f' phi_f + vf/Ag) / th_fu
//   nominal_linear: umy = (th_y1 qr' + vy) / th_yu,           uf = (th_f1 eta + th_f2 eta' + vf/Ag)
//   / th_fu none:           umy = vy / th_yu,                          uf = vf / (Ag th_fu) phi_y =
//   [qr', tanh(qr'/eps), 1],  phi_f = [eta, eta', -1]; both voltages clipped to the amplifier
//   limits, and the clipped values are what the adaptation sees. sigma = De' P xe (De = [D; 0; 0]);
//   tau_y = phi_y sigma_y, tau_yu = -umy sigma_y, tau_f = Ag phi_f sigma_f, tau_fu = -Ag uf
//   sigma_f; th <- clip(th + Ts Gamma tau, lower, upper) element-wise. For a DIAGONAL Gamma this
//   clip is exactly the discontinuous projection (19) (Yao & Tomizuka 1997) applied to the
//   forward-Euler step; for a non-diagonal Gamma it would not be, which is why Gamma is a vector
//   here. xW1 <- AW1d xW1 + BW1d v,  xW2 <- AW2d xW2 + BW2d [e; ec]   (W1, W2 by ZOH at Ts)
#pragma once

#include <string>

#include "kestrel/dualstage/design.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::dualstage {

// "adaptive", "nominal_linear", "none"; compensation_from_string throws InvalidInput otherwise.
const char* to_string(Compensation compensation);
Compensation compensation_from_string(const std::string& name);

struct ControllerOptions {
  Compensation compensation = Compensation::adaptive;
  double control_period = 0.0;  // [s]; 0 = the design's control_period
  // The sampled nominal error loop must have spectral radius below this (else "too slow").
  double max_spectral_radius = 0.9999;
};

struct ControllerModel {
  Compensation compensation = Compensation::adaptive;
  double Ts = 0.0;
  Index n_w1 = 0, n_w2 = 0, n_e = 0;  // W1 states, W2 states, augmented states (4 + n_w1 + n_w2)
  Matrix K;                           // 2 x n_e
  Matrix sigma_gain;                  // 2 x n_e, De' P
  Matrix AW1, BW1, AW2, BW2;          // discrete weights (ZOH at Ts)
  ParameterVector nominal{};          // nominal theta, used by nominal_linear and none
  AdaptationSettings adaptation;      // initial, bounds, gains (used by adaptive)
  double los_gain = 0.0;              // Ag
  double umy_limit = 0.0, uf_limit = 0.0;
  double spectral_radius = 0.0;  // of the sampled nominal error loop (certificate)
  double fastest_pole = 0.0;     // max |lambda(Ae + B2e K)| of the continuous loop [1/s]
};

struct ControllerData {
  Vector xe;                    // n_e: [x; xW1; xW2] of the current step
  Vector w1, w2;                // W1 and W2 states
  Vector w1_next, w2_next;      // workspace
  Vector v, sigma, w2_input;    // 2 each
  ParameterVector theta_hat{};  // current estimates
  double umy = 0.0, uf = 0.0;   // last applied (clipped) voltages
  bool umy_saturated = false, uf_saturated = false;
};

struct Measurements {
  double theta = 0.0;          // gimbal angle [rad]
  double omega = 0.0;          // gimbal inertial rate (gyro) [rad/s]
  double relative_rate = 0.0;  // qr' = w - wb (encoder) [rad/s]
  double eta = 0.0;            // lens displacement [m]
  double eta_rate = 0.0;       // [m/s]
};

struct Reference {
  double yd = 0.0, yd_rate = 0.0, yd_accel = 0.0;
};

struct ControlOutput {
  double umy = 0.0, uf = 0.0;
};

// Validates the design (sizes, finite K and P, bounds lower <= initial <= upper, gains >= 0,
// Ts > 0) and the sample time: the sampled nominal error loop (ZOH on the error dynamics the
// compensation leaves: double integrators for adaptive and nominal_linear, the uncompensated
// nominal plant for none; W1, W2 discretized) must be stable with margin; otherwise InvalidInput "control_period: ...
// too slow ..." naming the spectral radius and Ts |lambda_max|.
ControllerModel make_controller(const Design& design, const ControllerOptions& options = {});

// Zero weight states, estimates at adaptation.initial.
ControllerData make_controller_data(const ControllerModel& model);
void reset(const ControllerModel& model, ControllerData& data);

// One control period. No heap allocation, no exceptions.
ControlOutput controller_step(const ControllerModel& model, ControllerData& data,
                              const Measurements& y, const Reference& r);

}  // namespace kestrel::dualstage
