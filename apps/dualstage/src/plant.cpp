#include "kestrel/dualstage/plant.hpp"

#include <algorithm>
#include <numbers>
#include <string>

#include "kestrel/dualstage/config.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::dualstage {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

void require_positive(double value, const char* name) {
  if (!(value > 0.0) || !std::isfinite(value))
    throw_invalid(name, "expected a finite value > 0, got " + format_double(value));
}

void require_nonnegative(double value, const char* name) {
  if (!(value >= 0.0) || !std::isfinite(value))
    throw_invalid(name, "expected a finite value >= 0, got " + format_double(value));
}

void validate_pair(const ResonancePair& pair, const std::string& name) {
  if (pair.zero_hz == 0.0) return;
  require_positive(pair.zero_hz, (name + ".zero_hz").c_str());
  require_positive(pair.pole_hz, (name + ".pole_hz").c_str());
  require_positive(pair.damping, (name + ".damping").c_str());
}

}  // namespace

void TruthPlantSettings::validate() const {
  dualstage::validate(plant);  // "plant.gimbal.inertia: ..." (config.hpp)
  if (!std::isfinite(plant.gimbal.load_offset))
    throw_invalid("plant.gimbal.load_offset", "expected a finite value");
  if (!std::isfinite(plant.lens.load_offset))
    throw_invalid("plant.lens.load_offset", "expected a finite value");
  require_positive(sign_regularization, "sign_regularization");
  require_positive(stribeck_ratio, "stribeck_ratio");
  require_positive(stribeck_velocity, "stribeck_velocity");
  require_nonnegative(cable_stiffness, "cable_stiffness");
  require_nonnegative(disturbance_amplitude, "disturbance_amplitude");
  require_nonnegative(disturbance_frequency, "disturbance_frequency");
  if (unmodeled) {
    validate_pair(unmodeled->gimbal, "unmodeled.gimbal");
    validate_pair(unmodeled->lens, "unmodeled.lens");
    require_nonnegative(unmodeled->coil_pole_hz, "unmodeled.coil_pole_hz");
    require_nonnegative(unmodeled->delay, "unmodeled.delay");
  }
}

TruthPlantSettings no_extra_effects(const PlantParameters& plant) {
  TruthPlantSettings settings;
  settings.plant = plant;
  settings.stribeck_ratio = 1.0;
  settings.cable_stiffness = 0.0;
  settings.disturbance_amplitude = 0.0;
  settings.unmodeled.reset();
  return settings;
}

double BaseMotion::angle(double t) const { return amplitude * std::sin(kTwoPi * frequency * t); }

double BaseMotion::rate(double t) const {
  return amplitude * kTwoPi * frequency * std::cos(kTwoPi * frequency * t);
}

TruthPlant::Biquad TruthPlant::make_biquad(const ResonancePair* pair) {
  Biquad f;
  if (pair == nullptr || pair->zero_hz == 0.0) return f;
  const double wz = kTwoPi * pair->zero_hz;
  const double wp = kTwoPi * pair->pole_hz;
  f.active = true;
  f.a0 = wz * wz;
  f.a1 = 2.0 * pair->damping * wz;
  f.b0 = wp * wp;
  f.b1 = 2.0 * pair->damping * wp;
  f.g = (wp * wp) / (wz * wz);
  return f;
}

double TruthPlant::biquad_output(const Biquad& f, double q0, double q1, double u) {
  if (!f.active) return u;
  return f.g * ((f.a0 - f.b0) * q0 + (f.a1 - f.b1) * q1 + u);
}

TruthPlant::TruthPlant(const TruthPlantSettings& settings) : settings_(settings) {
  settings_.validate();
  const std::optional<UnmodeledDynamics>& u = settings_.unmodeled;
  gimbal_mode_ = make_biquad(u ? &u->gimbal : nullptr);
  lens_mode_ = make_biquad(u ? &u->lens : nullptr);
  coil_rate_ = u ? kTwoPi * u->coil_pole_hz : 0.0;
  const GimbalParameters& g = settings_.plant.gimbal;
  kt_over_r_ = g.torque_constant / g.resistance;
  ke_ = g.back_emf_constant;
  inv_js_ = 1.0 / g.inertia;
  ag_ = settings_.plant.lens.los_gain;
}

PlantState TruthPlant::initial_state(double omega0) const {
  PlantState x{};
  x[kOmega] = omega0;
  return x;
}

double TruthPlant::friction_torque(double v) const {
  const GimbalParameters& g = settings_.plant.gimbal;
  double coulomb = g.coulomb;
  if (settings_.stribeck_ratio != 1.0) {
    const double r = v / settings_.stribeck_velocity;
    coulomb += (settings_.stribeck_ratio - 1.0) * g.coulomb * std::exp(-r * r);
  }
  return g.viscous * v + coulomb * std::tanh(v / settings_.sign_regularization);
}

double TruthPlant::saturate_umy(double u) const {
  const double limit = settings_.plant.gimbal.voltage_limit;
  return std::clamp(u, -limit, limit);
}

double TruthPlant::saturate_uf(double u) const {
  const double limit = settings_.plant.lens.voltage_limit;
  return std::clamp(u, -limit, limit);
}

PlantState TruthPlant::derivative(double t, const PlantState& x, const PlantInput& u,
                                  const BaseMotion& base) const {
  PlantState dx{};
  const GimbalParameters& g = settings_.plant.gimbal;
  const LensParameters& l = settings_.plant.lens;

  // Gimbal: amplifier limit, then the structural mode on the motor voltage.
  const double umy = saturate_umy(u.umy);
  const double motor_voltage = biquad_output(gimbal_mode_, x[kGimbalMode0], x[kGimbalMode1], umy);
  if (gimbal_mode_.active) {
    dx[kGimbalMode0] = x[kGimbalMode1];
    dx[kGimbalMode1] = umy - gimbal_mode_.b0 * x[kGimbalMode0] - gimbal_mode_.b1 * x[kGimbalMode1];
  }
  const double relative_rate = x[kOmega] - base.rate(t);
  double torque = kt_over_r_ * (motor_voltage - ke_ * relative_rate) -
                  friction_torque(relative_rate) - g.load_offset -
                  settings_.cable_stiffness * (x[kTheta] - base.angle(t));
  if (settings_.disturbance_amplitude != 0.0)
    torque -=
        settings_.disturbance_amplitude * std::sin(kTwoPi * settings_.disturbance_frequency * t);
  dx[kTheta] = x[kOmega];
  dx[kOmega] = torque * inv_js_;

  // Lens: amplifier limit, second mode, coil pole.
  const double uf = saturate_uf(u.uf);
  double coil_input = biquad_output(lens_mode_, x[kLensMode0], x[kLensMode1], uf);
  if (lens_mode_.active) {
    dx[kLensMode0] = x[kLensMode1];
    dx[kLensMode1] = uf - lens_mode_.b0 * x[kLensMode0] - lens_mode_.b1 * x[kLensMode1];
  }
  double lens_voltage = coil_input;
  if (coil_rate_ > 0.0) {
    dx[kCoil] = coil_rate_ * (coil_input - x[kCoil]);
    lens_voltage = x[kCoil];
  }
  const double wf = l.natural_frequency;
  dx[kEta] = x[kEtaRate];
  dx[kEtaRate] = l.input_gain * lens_voltage - 2.0 * l.damping * wf * x[kEtaRate] -
                 wf * wf * x[kEta] - l.lever_arm * dx[kOmega] + l.load_offset;
  return dx;
}

void TruthPlant::rk4_step(double t, double h, PlantState& x, const PlantInput& u,
                          const BaseMotion& base) const {
  const PlantState k1 = derivative(t, x, u, base);
  PlantState y;
  for (std::size_t i = 0; i < kNumPlantStates; ++i) y[i] = x[i] + 0.5 * h * k1[i];
  const PlantState k2 = derivative(t + 0.5 * h, y, u, base);
  for (std::size_t i = 0; i < kNumPlantStates; ++i) y[i] = x[i] + 0.5 * h * k2[i];
  const PlantState k3 = derivative(t + 0.5 * h, y, u, base);
  for (std::size_t i = 0; i < kNumPlantStates; ++i) y[i] = x[i] + h * k3[i];
  const PlantState k4 = derivative(t + h, y, u, base);
  for (std::size_t i = 0; i < kNumPlantStates; ++i)
    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

double TruthPlant::gimbal_energy(const PlantState& x) const {
  return 0.5 * settings_.plant.gimbal.inertia * x[kOmega] * x[kOmega] +
         0.5 * settings_.cable_stiffness * x[kTheta] * x[kTheta];
}

}  // namespace kestrel::dualstage
