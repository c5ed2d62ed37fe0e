// The nonlinear "truth" plant the dual-stage controller is simulated against
// (docs/dualstage-model.md sections 2-4 and 7; decisions in docs/dualstage.md).
//
// Gimbal (outer axis), stator on the base, so back-EMF and friction act on qr' = w - wb:
//   theta' = w
//   Js w' = (Kt/R)(um - Ke qr') - Bfy qr' - Ff(qr') - dl0 - kc (theta - theta_b) - dd(t)
//   Ff(v) = (Fc + (Fs - Fc) exp(-(v/vs)^2)) tanh(v / eps)     (Coulomb with optional Stribeck)
// Fine stage (micro-scan lens after its damping loop), with the gimbal-acceleration coupling:
//   eta'' = Af uf_eff - 2 df wf eta' - wf^2 eta - L w' + dfn
// Line of sight yT = theta + Ag eta. The amplifiers saturate (|umy| <= 24 V, |uf| <= 10 V)
// before everything else. |eta| beyond the stroke is flagged by the simulation, not clamped.
//
// Unmodeled dynamics (the "measured" plant of section 4), all on the actuator inputs so that
// the linear FRFs are exactly G_nom(s) * F(s):
//   um = F_G(s) umy_sat,   uf_eff = F_M(s) / (s / wc + 1) * uf_sat(t - tau)
// with F(s) = (s^2/wz^2 + 2 z s/wz + 1) / (s^2/wp^2 + 2 z s/wp + 1) (unit DC gain; zero_hz = 0
// turns a pair off). The delay
// tau is a delay line on the zero-order-held input (exact, no Pade), applied by the simulation.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <optional>

#include "kestrel/dualstage/parameters.hpp"
#include "kestrel/dualstage/unmodeled_dynamics.hpp"

namespace kestrel::dualstage {

// Everything the truth plant needs beyond the nominal model. The defaults are the truth of
// section 7 (Stribeck Fs/Fc = 1.5 at vs = 0.01 rad/s, cable spring 0.5 N m/rad, 0.01 N m at
// 2 Hz); no_extra_effects() switches them off.
struct TruthPlantSettings {
  PlantParameters plant;                // the true physical parameters
  double sign_regularization = 1e-4;    // sgn(v) ~ tanh(v / eps) [rad/s]
  double stribeck_ratio = 1.5;          // Fs / Fc (1 = plain Coulomb)
  double stribeck_velocity = 0.01;      // vs [rad/s]
  double cable_stiffness = 0.5;         // kc [N m / rad] on theta - theta_b
  double disturbance_amplitude = 0.01;  // dd(t) = a sin(2 pi f t) [N m]
  double disturbance_frequency = 2.0;   // [Hz]
  // The "measured" plant of section 4 when set (pade_order is ignored: the delay is exact).
  std::optional<UnmodeledDynamics> unmodeled;

  // Throws InvalidInput "<field>: expected ..., got ..." for a non-physical setting.
  void validate() const;
};

// The truth plant with every effect beyond the nominal model switched off (plain Coulomb, no
// spring, no disturbance torque, no unmodeled dynamics): the model the compensation assumes,
// with only the sign regularized.
TruthPlantSettings no_extra_effects(const PlantParameters& plant);

// Base (carrier) motion theta_b = a sin(2 pi f t), analytic.
struct BaseMotion {
  double amplitude = 0.0;  // [rad]
  double frequency = 0.0;  // [Hz]

  double angle(double t) const;
  double rate(double t) const;
};

enum PlantStateIndex : std::size_t {
  kTheta,        // gimbal inertial angle [rad]
  kOmega,        // gimbal inertial rate [rad/s]
  kEta,          // lens displacement [m]
  kEtaRate,      // [m/s]
  kGimbalMode0,  // states of F_G (controllable canonical form)
  kGimbalMode1,
  kLensMode0,  // states of F_M
  kLensMode1,
  kCoil,  // output of the coil pole
  kNumPlantStates
};
using PlantState = std::array<double, kNumPlantStates>;

// The voltages the amplifiers are commanded (the simulation applies the lens delay first).
struct PlantInput {
  double umy = 0.0;
  double uf = 0.0;
};

class TruthPlant {
 public:
  // Validates the settings (throws InvalidInput).
  explicit TruthPlant(const TruthPlantSettings& settings);

  const TruthPlantSettings& settings() const { return settings_; }

  // State at rest with the gimbal moving at omega0 (filters in steady state for zero input).
  PlantState initial_state(double omega0) const;

  // dx/dt at time t (the base motion and dd(t) are analytic in t).
  PlantState derivative(double t, const PlantState& x, const PlantInput& u,
                        const BaseMotion& base) const;

  // One classical Runge-Kutta step of length h with the input held (ZOH).
  void rk4_step(double t, double h, PlantState& x, const PlantInput& u,
                const BaseMotion& base) const;

  // Friction torque Ff(v) + Bfy v on the relative rate v [N m]; opposes v.
  double friction_torque(double relative_rate) const;

  double saturate_umy(double u) const;
  double saturate_uf(double u) const;
  double line_of_sight(const PlantState& x) const { return x[kTheta] + ag_ * x[kEta]; }

  // Mechanical energy of the gimbal relative to a fixed base: Js w^2 / 2 + kc theta^2 / 2.
  double gimbal_energy(const PlantState& x) const;

 private:
  struct Biquad {  // q'' + b1 q' + b0 q = u, y = g ((a0 - b0) q + (a1 - b1) q') + g u
    bool active = false;
    double a0 = 0, a1 = 0, b0 = 0, b1 = 0, g = 1;
  };
  static Biquad make_biquad(const ResonancePair* pair);
  static double biquad_output(const Biquad& f, double q0, double q1, double u);

  TruthPlantSettings settings_;
  Biquad gimbal_mode_, lens_mode_;
  double coil_rate_ = 0.0;  // wc [rad/s], 0 = no pole
  double kt_over_r_, ke_, inv_js_, ag_;
};

}  // namespace kestrel::dualstage
