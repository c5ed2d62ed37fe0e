// The truth plant: energy and limit checks of the model equations (docs/dualstage-model.md (5)-(8)).
#include "kestrel/dualstage/plant.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dualstage_fixture.hpp"
#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::dualstage {
namespace {

// The gimbal alone as a lossless oscillator: no back-EMF, friction, offset or disturbance; the
// cable spring kc on theta. Js w' = -kc theta, so theta = (w0 / wn) sin(wn t), wn^2 = kc / Js.
TruthPlantSettings lossless_gimbal() {
  TruthPlantSettings s = no_extra_effects(PlantParameters{});
  s.plant.gimbal.back_emf_constant = 0.0;
  s.plant.gimbal.viscous = 0.0;
  s.plant.gimbal.coulomb = 0.0;
  s.plant.gimbal.load_offset = 0.0;
  s.cable_stiffness = 0.5;
  return s;
}

TEST(TruthPlant, FreeMotionWithoutFrictionConservesEnergyToRk4Accuracy) {
  const TruthPlant plant(lossless_gimbal());
  const double omega0 = 1.0, h = 1e-4;
  PlantState x = plant.initial_state(omega0);
  const double e0 = plant.gimbal_energy(x);
  double max_drift = 0.0;
  const int steps = 20000;  // 2 s, about one period of wn = sqrt(10) rad/s
  for (int k = 0; k < steps; ++k) {
    plant.rk4_step(k * h, h, x, {}, {});
    max_drift = std::max(max_drift, std::abs(plant.gimbal_energy(x) - e0) / e0);
  }
  // RK4 on a harmonic oscillator loses energy at (wn h)^6 / 72 per step: ~ 1e-17 here, so the
  // drift is rounding.
  EXPECT_LT(max_drift, 1e-12);
  const double wn = std::sqrt(0.5 / 0.05), t = steps * h;
  EXPECT_NEAR(x[kTheta], omega0 / wn * std::sin(wn * t), 1e-12);
  EXPECT_NEAR(x[kOmega], omega0 * std::cos(wn * t), 1e-12);
}

TEST(TruthPlant, Rk4ErrorFallsAtFourthOrder) {
  const TruthPlant plant(lossless_gimbal());
  const double wn = std::sqrt(10.0), t_end = 1.0;
  auto error_with = [&](int steps) {
    PlantState x = plant.initial_state(1.0);
    const double h = t_end / steps;
    for (int k = 0; k < steps; ++k) plant.rk4_step(k * h, h, x, {}, {});
    return std::abs(x[kTheta] - std::sin(wn * t_end) / wn);
  };
  const double ratio = error_with(10) / error_with(20);
  EXPECT_NEAR(std::log2(ratio), 4.0, 0.2);
}

TEST(TruthPlant, FrictionOpposesMotionAndDissipatesEnergy) {
  TruthPlantSettings s = lossless_gimbal();
  s.cable_stiffness = 0.0;
  s.plant.gimbal.viscous = 0.01;
  s.plant.gimbal.coulomb = 0.2;
  s.stribeck_ratio = 1.5;
  const TruthPlant plant(s);
  for (double v : {1e-5, 1e-3, 0.01, 0.1, 1.0, 10.0}) {
    EXPECT_GT(plant.friction_torque(v), 0.0) << v;
    EXPECT_DOUBLE_EQ(plant.friction_torque(-v), -plant.friction_torque(v)) << v;
  }
  EXPECT_EQ(plant.friction_torque(0.0), 0.0);
  // Far above the Stribeck velocity: Coulomb plus viscous; near it, up to the static level.
  EXPECT_NEAR(plant.friction_torque(1.0), 0.2 + 0.01, 1e-12);
  EXPECT_NEAR(plant.friction_torque(1e-3), 0.2 * (1.0 + 0.5 * std::exp(-0.01)) + 1e-5, 1e-4);

  // Coasting from 0.5 rad/s with no input: the kinetic energy never grows and the gimbal stops
  // (the Coulomb torque alone would stop it in Js w0 / Afy = 0.125 s).
  PlantState x = plant.initial_state(0.5);
  double energy = plant.gimbal_energy(x);
  const double h = 1e-5;
  for (int k = 0; k < 20000; ++k) {
    plant.rk4_step(k * h, h, x, {}, {});
    const double next = plant.gimbal_energy(x);
    ASSERT_LE(next, energy * (1.0 + 1e-12)) << "step " << k;
    energy = next;
  }
  EXPECT_LT(std::abs(x[kOmega]), 1e-3);
  EXPECT_GT(x[kTheta], 0.0);
  EXPECT_LT(x[kTheta], 0.5 * 0.5 * 0.125);  // less than with a constant deceleration of 4 rad/s^2
}

TEST(TruthPlant, BackEmfAndFrictionActOnTheRelativeRate) {
  TruthPlantSettings s = no_extra_effects(PlantParameters{});
  s.plant.gimbal.load_offset = 0.0;
  const TruthPlant plant(s);
  const BaseMotion base{0.1, 2.0};  // base rate at t = 0: 0.1 * 4 pi rad/s
  PlantState x = plant.initial_state(base.rate(0.0));
  // Riding with the base: no relative motion, so no motor, friction or spring torque.
  EXPECT_NEAR(plant.derivative(0.0, x, {}, base)[kOmega], 0.0, 1e-15);
  // At rest in inertial space, the base drags the gimbal along: friction and back-EMF push
  // it in the direction of the base rate, by theta_y1 qr' + theta_y2 tanh(qr'/eps).
  x[kOmega] = 0.0;
  const GimbalParameters& g = s.plant.gimbal;
  const double qr = -base.rate(0.0);
  EXPECT_NEAR(plant.derivative(0.0, x, {}, base)[kOmega],
              -g.theta_y1() * qr - g.theta_y2() * std::tanh(qr / s.sign_regularization), 1e-12);
}

TEST(TruthPlant, GimbalAccelerationCouplesIntoTheLensWithTheLeverArm) {
  const PlantParameters nominal;
  TruthPlantSettings s = no_extra_effects(nominal);
  s.plant.gimbal.load_offset = 0.0;
  const TruthPlant plant(s);
  const PlantState x = plant.initial_state(0.0);
  const PlantState dx = plant.derivative(0.0, x, {10.0, 0.0}, {});
  // (8): w' = theta_yu umy at rest; eta'' = -L w' (the lens lags in the rotating frame).
  EXPECT_NEAR(dx[kOmega], nominal.gimbal.theta_yu() * 10.0, 1e-12);
  EXPECT_GT(dx[kOmega], 0.0);
  EXPECT_DOUBLE_EQ(dx[kEtaRate], -nominal.lens.lever_arm * dx[kOmega]);
  // The lens input alone: eta'' = Af uf, no reaction on the gimbal.
  const PlantState lens_only = plant.derivative(0.0, x, {0.0, 2.0}, {});
  EXPECT_DOUBLE_EQ(lens_only[kEtaRate], nominal.lens.input_gain * 2.0);
  EXPECT_EQ(lens_only[kOmega], 0.0);
  EXPECT_DOUBLE_EQ(plant.line_of_sight(PlantState{0.01, 0, 1e-4}), 0.01 + 20.0 * 1e-4);
}

TEST(TruthPlant, AmplifiersSaturate) {
  const TruthPlant plant(no_extra_effects(PlantParameters{}));
  const PlantState x = plant.initial_state(0.0);
  const PlantState at_limit = plant.derivative(0.0, x, {24.0, 10.0}, {});
  const PlantState beyond = plant.derivative(0.0, x, {240.0, 100.0}, {});
  EXPECT_EQ(at_limit, beyond);
  EXPECT_EQ(plant.saturate_umy(-30.0), -24.0);
  EXPECT_EQ(plant.saturate_uf(3.0), 3.0);
}

// The resonance pairs have unit DC gain: with a constant input, once the mode has settled, the
// motor sees the commanded voltage; the coil pole likewise.
TEST(TruthPlant, UnmodeledDynamicsHaveUnitDcGain) {
  TruthPlantSettings s = no_extra_effects(PlantParameters{});
  s.unmodeled = UnmodeledDynamics{};
  const TruthPlant with(s);
  const TruthPlant without(no_extra_effects(PlantParameters{}));
  PlantState x = with.initial_state(0.0);
  const double h = 1e-5;
  // Let the filter states settle (slowest: the 180 Hz pole pair at zeta 0.1, decaying at
  // 113 1/s, so 0.4 s leaves e^-45).
  for (int k = 0; k < 40000; ++k) {
    with.rk4_step(k * h, h, x, {1.0, 0.5}, {});
    x[kTheta] = x[kOmega] = x[kEta] = x[kEtaRate] = 0.0;  // hold the mechanics at rest
  }
  const PlantState a = with.derivative(0.0, x, {1.0, 0.5}, {});
  const PlantState b = without.derivative(0.0, x, {1.0, 0.5}, {});
  EXPECT_NEAR(a[kOmega], b[kOmega], 1e-9 * std::abs(b[kOmega]));
  EXPECT_NEAR(a[kEtaRate], b[kEtaRate], 1e-9 * std::abs(b[kEtaRate]));
}

// Independent cross-check of the truth plant against the design's linear models: the Jacobian
// of derivative() (friction, spring and offsets off, so the plant is linear) evaluated as a
// frequency response equals G_nom(s) F(s) of gimbal_measured_model / lens_measured_model (the
// delay is left out: the truth applies it in the simulation, the linear model as a Pade).
TEST(TruthPlant, LinearizationMatchesTheMeasuredModels) {
  UnmodeledDynamics unmodeled;
  unmodeled.delay = 0.0;
  TruthPlantSettings s = no_extra_effects(PlantParameters{});
  s.plant.gimbal.coulomb = 0.0;
  s.plant.gimbal.load_offset = 0.0;
  s.plant.lens.lever_arm = 0.0;  // the design's lens model has no coupling term
  s.unmodeled = unmodeled;
  const TruthPlant plant(s);
  const Index n = kNumPlantStates;
  Matrix A(n, n), B(n, 2);
  const PlantState x0{};
  const double dx = 1e-6, du = 1e-3;
  for (Index j = 0; j < n; ++j) {
    PlantState plus = x0, minus = x0;
    plus[static_cast<std::size_t>(j)] += dx;
    minus[static_cast<std::size_t>(j)] -= dx;
    const PlantState fp = plant.derivative(0.0, plus, {}, {});
    const PlantState fm = plant.derivative(0.0, minus, {}, {});
    for (Index i = 0; i < n; ++i) A(i, j) = (fp[i] - fm[i]) / (2.0 * dx);
  }
  for (Index j = 0; j < 2; ++j) {
    const PlantInput plus = j == 0 ? PlantInput{du, 0.0} : PlantInput{0.0, du};
    const PlantInput minus = j == 0 ? PlantInput{-du, 0.0} : PlantInput{0.0, -du};
    const PlantState fp = plant.derivative(0.0, x0, plus, {});
    const PlantState fm = plant.derivative(0.0, x0, minus, {});
    for (Index i = 0; i < n; ++i) B(i, j) = (fp[i] - fm[i]) / (2.0 * du);
  }
  Matrix C = Matrix::Zero(2, n);
  C(0, kTheta) = 1.0;
  C(1, kEta) = s.plant.lens.los_gain;
  const lti::StateSpace truth(A, B, C, Matrix::Zero(2, 2));
  const lti::StateSpace gimbal = gimbal_measured_model(s.plant.gimbal, unmodeled);
  const lti::StateSpace lens = lens_measured_model(s.plant.lens, unmodeled);
  lti::FrequencyResponseEvaluator truth_eval(truth), gimbal_eval(gimbal), lens_eval(lens);
  ComplexMatrix Gt, Gg, Gl;
  for (double f : {1.0, 30.0, 130.0, 180.0, 700.0, 900.0, 2000.0}) {
    const Complex jw(0.0, 2.0 * std::numbers::pi * f);
    truth_eval.evaluate(jw, Gt);
    gimbal_eval.evaluate(jw, Gg);
    lens_eval.evaluate(jw, Gl);
    EXPECT_LT(std::abs(Gt(0, 0) - Gg(0, 0)), 1e-7 * std::abs(Gg(0, 0))) << f << " Hz";
    EXPECT_LT(std::abs(Gt(1, 1) - Gl(0, 0)), 1e-7 * std::abs(Gl(0, 0))) << f << " Hz";
    EXPECT_LT(std::abs(Gt(0, 1)), 1e-12 * std::abs(Gg(0, 0)));  // no lens-to-gimbal path
  }
}

TEST(TruthPlant, RejectsNonPhysicalSettings) {
  TruthPlantSettings s = no_extra_effects(PlantParameters{});
  s.plant.gimbal.inertia = -0.05;
  testing::expect_invalid([&] { TruthPlant p(s); },
                          "plant.gimbal.inertia: expected a positive value");
  s = no_extra_effects(PlantParameters{});
  s.unmodeled = UnmodeledDynamics{};
  s.unmodeled->delay = -1e-3;
  testing::expect_invalid([&] { TruthPlant p(s); }, "unmodeled.delay");
  s.unmodeled->delay = 0.0;
  s.unmodeled->gimbal.damping = 0.0;
  testing::expect_invalid([&] { TruthPlant p(s); }, "unmodeled.gimbal.damping");
}

}  // namespace
}  // namespace kestrel::dualstage
