// Physical parameters of the dual-stage inertially stabilized platform (Song, Zhou, Sun & Qi 2018),
// with the proposed Table 1 of docs/dualstage-model.md (section 3) as defaults, and the
// linear-in-parameters coordinates of its equation (9). SI units throughout (rad, m, s, V).
#pragma once

#include <array>
#include <cstddef>
#include <numbers>

namespace kestrel::dualstage {

// Coarse stage: gimbal on a DC torque motor, Js w' = (Kt/R)(u - Ke qr') - Bfy qr' - Afy sgn(qr') -
// dl, with qr' = w - wb the rate relative to the base.
struct GimbalParameters {
  double inertia = 0.05;           // Js [kg m^2]
  double torque_constant = 0.5;    // Kt [N m / A]
  double back_emf_constant = 0.5;  // Ke [V s / rad]
  double resistance = 5.0;         // R [ohm]
  double viscous = 0.01;           // Bfy [N m s / rad]
  double coulomb = 0.20;           // Afy [N m]
  double load_offset = 0.02;       // dlyn: constant imbalance / cable torque [N m]
  double voltage_limit = 24.0;     // |umy| [V]

  double theta_yu() const { return torque_constant / (inertia * resistance); }
  double theta_y1() const {
    return (torque_constant * back_emf_constant / resistance + viscous) / inertia;
  }
  double theta_y2() const { return coulomb / inertia; }
  double theta_y3() const { return load_offset / inertia; }
};

// Fine stage: micro-scan lens after its inner damping loop,
// eta'' + 2 df wf eta' + wf^2 eta = Af uf - L w' + df. Af is the input gain [m/(V s^2)]
// (decision 1 of docs/dualstage.md: not the DC gain).
struct LensParameters {
  double natural_frequency = 2.0 * std::numbers::pi * 150.0;  // wf [rad/s]
  double damping = 0.7;                                       // df
  double input_gain = 44.41;                                  // Af [m/(V s^2)]
  double voltage_limit = 10.0;                                // |uf| [V]
  double stroke = 0.5e-3;                                     // |eta| limit [m]
  double los_gain = 20.0;                                     // Ag [rad/m]: LOS = theta + Ag eta
  double lever_arm = 0.06;                                    // L [m]: coupling -L w'
  double load_offset = 0.0;                                   // d_fn [m/s^2]

  double theta_fu() const { return input_gain; }
  double theta_f1() const { return natural_frequency * natural_frequency; }
  double theta_f2() const { return 2.0 * damping * natural_frequency; }
  double theta_f3() const { return load_offset; }
};

struct PlantParameters {
  GimbalParameters gimbal;
  LensParameters lens;
};

// The adapted parameters of equations (15)-(18), in this order.
enum AdaptedParameter : std::size_t {
  kThetaYu,
  kThetaY1,
  kThetaY2,
  kThetaY3,
  kThetaFu,
  kThetaF1,
  kThetaF2,
  kThetaF3,
  kNumAdaptedParameters
};
using ParameterVector = std::array<double, kNumAdaptedParameters>;

// The nominal values of the adapted parameters.
ParameterVector nominal_parameter_vector(const PlantParameters& plant);

}  // namespace kestrel::dualstage
