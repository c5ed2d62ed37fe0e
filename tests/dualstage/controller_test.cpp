// The runtime controller: the control law (14)-(16) and (25) against a hand evaluation, the
// weight states, the adaptation law and projection (17)-(19), the sample-time check, and that a
// step allocates nothing.
#include "kestrel/dualstage/controller.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <random>

#include "dualstage_fixture.hpp"

// Counting heap allocations: on glibc (without a sanitizer, which owns malloc) the test binary
// interposes malloc, which every allocation in the process goes through (operator new, Eigen,
// std containers).
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define KESTREL_SANITIZED 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define KESTREL_SANITIZED 1
#endif
#if defined(__GLIBC__) && !defined(KESTREL_SANITIZED)
#define KESTREL_COUNT_MALLOC 1
namespace {
std::atomic<long> g_malloc_calls{0};
}
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
#endif

namespace kestrel::dualstage {
namespace {

using testing::dualstage_design;
using testing::expect_invalid;

ControllerModel controller(Compensation compensation) {
  ControllerOptions options;
  options.compensation = compensation;
  return make_controller(dualstage_design(), options);
}

// A state near the operating point (voltages well inside the limits: 2.7 V and 0.01 V).
const Measurements kMeasured{0.01, 0.2, 0.15, 4e-7, 4e-5};
const Reference kReference{0.01001, 0.201, -0.3};

// x of (12) for kMeasured and kReference, and v = K xe with zero weight states.
Vector error_state() {
  const double ag = dualstage_design().nominal.lens.los_gain;
  Vector x(4);
  x << kReference.yd - kMeasured.theta, kReference.yd_rate - kMeasured.omega,
      kReference.yd - kMeasured.theta - ag * kMeasured.eta,
      kReference.yd_rate - kMeasured.omega - ag * kMeasured.eta_rate;
  return x;
}

TEST(Controller, ControlLawMatchesEquations14To16) {
  const Design& design = dualstage_design();
  const ParameterVector th = nominal_parameter_vector(design.nominal);
  const double ag = design.nominal.lens.los_gain;
  const Vector v = design.K.leftCols(4) * error_state();
  const double sgn = std::tanh(kMeasured.relative_rate / design.adaptation.sign_regularization);
  struct Expected {
    Compensation compensation;
    double umy, uf;
  };
  const Expected cases[] = {
      {Compensation::adaptive,
       (kReference.yd_accel + th[kThetaY1] * kMeasured.relative_rate + th[kThetaY2] * sgn +
        th[kThetaY3] + v(0)) /
           th[kThetaYu],
       (th[kThetaF1] * kMeasured.eta + th[kThetaF2] * kMeasured.eta_rate - th[kThetaF3] +
        v(1) / ag) /
           th[kThetaFu]},
      {Compensation::nominal_linear, (th[kThetaY1] * kMeasured.relative_rate + v(0)) / th[kThetaYu],
       (th[kThetaF1] * kMeasured.eta + th[kThetaF2] * kMeasured.eta_rate + v(1) / ag) /
           th[kThetaFu]},
      {Compensation::none, v(0) / th[kThetaYu], v(1) / (ag * th[kThetaFu])},
  };
  for (const Expected& c : cases) {
    const ControllerModel model = controller(c.compensation);
    ControllerData data = make_controller_data(model);
    const ControlOutput u = controller_step(model, data, kMeasured, kReference);
    ASSERT_LT(std::abs(c.umy), model.umy_limit);  // the check is of the law, not the clip
    ASSERT_LT(std::abs(c.uf), model.uf_limit);
    EXPECT_NEAR(u.umy, c.umy, 1e-12 * std::max(1.0, std::abs(c.umy)));
    EXPECT_NEAR(u.uf, c.uf, 1e-12 * std::max(1.0, std::abs(c.uf)));
  }
}

TEST(Controller, VoltagesAreClippedToTheAmplifierLimits) {
  const ControllerModel model = controller(Compensation::none);
  ControllerData data = make_controller_data(model);
  const ControlOutput u = controller_step(model, data, {}, {1.0, 0.0, 0.0});  // 57 deg error
  EXPECT_EQ(std::abs(u.umy), model.umy_limit);
  EXPECT_TRUE(data.umy_saturated);
}

// The W2 states are two first-order filters on [e; ec]: their ZOH discretization is
// exp(a Ts) and (exp(a Ts) - 1) b / a in closed form; the W1 states are driven by v.
TEST(Controller, WeightStatesFollowTheirZohDiscretization) {
  const Design& design = dualstage_design();
  const ControllerModel model = controller(Compensation::nominal_linear);
  ASSERT_EQ(model.n_w2, 2);
  ControllerData data = make_controller_data(model);
  controller_step(model, data, kMeasured, kReference);
  const Vector x = error_state();
  const double inputs[2] = {x(2), x(0)};  // [e; ec]
  for (Index i = 0; i < 2; ++i) {
    const double a = design.W2.A()(i, i), b = design.W2.B()(i, i);
    EXPECT_NEAR(data.w2(i), (std::exp(a * model.Ts) - 1.0) / a * b * inputs[i],
                1e-12 * std::abs(b * model.Ts * inputs[i]));
  }
  const Vector v = design.K.leftCols(4) * x;
  const Vector expected_w1 = model.BW1 * v;
  EXPECT_LT((data.w1 - expected_w1).norm(), 1e-12 * expected_w1.norm());
  // The next step feeds the weight states back through K.
  const Vector xe_expected = [&] {
    Vector xe(model.n_e);
    xe << x, data.w1, data.w2;
    return xe;
  }();
  controller_step(model, data, kMeasured, kReference);
  EXPECT_LT((data.xe - xe_expected).norm(), 1e-15 * xe_expected.norm());
}

// One adaptation step: theta_y2 <- theta_y2 + Ts Gamma_y2 sgn(qr') sigma_y with
// sigma_y = d1' P xe, d1 = e2 + e4 (the columns of D in (13)).
TEST(Controller, AdaptationStepIsTheGradientLaw) {
  const Design& design = dualstage_design();
  const ControllerModel model = controller(Compensation::adaptive);
  ControllerData data = make_controller_data(model);
  controller_step(model, data, kMeasured, kReference);
  Vector xe = Vector::Zero(model.n_e);
  xe.head(4) = error_state();
  const double sigma_y = (design.P.row(1) + design.P.row(3)).dot(xe);
  const double sgn = std::tanh(kMeasured.relative_rate / design.adaptation.sign_regularization);
  const double expected = design.adaptation.initial[kThetaY2] +
                          model.Ts * design.adaptation.gains[kThetaY2] * sgn * sigma_y;
  EXPECT_NEAR(data.theta_hat[kThetaY2], expected, 1e-12 * std::abs(expected));
  EXPECT_NE(data.theta_hat[kThetaY2], design.adaptation.initial[kThetaY2]);
  for (std::size_t i : {kThetaYu, kThetaY1, kThetaY3, kThetaFu, kThetaF1, kThetaF2, kThetaF3})
    EXPECT_EQ(data.theta_hat[i], design.adaptation.initial[i]) << i;  // Gamma_i = 0
}

// With every gain huge, a random excitation drives the estimates hard into their bounds: the
// projection (19) keeps each one inside [lower, upper] and releases it when the drive reverses.
TEST(Controller, ProjectionKeepsEveryEstimateWithinItsBounds) {
  Design design = dualstage_design();
  for (std::size_t i = 0; i < kNumAdaptedParameters; ++i)  // normalized: scaled by theta_i^2
    design.adaptation.gains[i] =
        1e12 * std::max(1.0, design.adaptation.initial[i] * design.adaptation.initial[i]);
  ControllerOptions options;
  const ControllerModel model = make_controller(design, options);
  ControllerData data = make_controller_data(model);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  ParameterVector at_lower{}, at_upper{};
  for (int k = 0; k < 2000; ++k) {
    const Measurements y{1e-3 * normal(rng), 0.1 * normal(rng), 0.1 * normal(rng),
                         1e-6 * normal(rng), 1e-4 * normal(rng)};
    const Reference r{1e-3 * normal(rng), 0.1 * normal(rng), normal(rng)};
    controller_step(model, data, y, r);
    for (std::size_t i = 0; i < kNumAdaptedParameters; ++i) {
      ASSERT_GE(data.theta_hat[i], design.adaptation.lower[i]) << i << " step " << k;
      ASSERT_LE(data.theta_hat[i], design.adaptation.upper[i]) << i << " step " << k;
      at_lower[i] += data.theta_hat[i] == design.adaptation.lower[i];
      at_upper[i] += data.theta_hat[i] == design.adaptation.upper[i];
    }
  }
  for (std::size_t i = 0; i < kNumAdaptedParameters; ++i) {
    EXPECT_GT(at_lower[i], 0.0) << "estimate " << i << " never reached its lower bound";
    EXPECT_GT(at_upper[i], 0.0) << "estimate " << i << " never reached its upper bound";
  }
}

TEST(Controller, ResetRestoresTheInitialState) {
  const ControllerModel model = controller(Compensation::adaptive);
  ControllerData data = make_controller_data(model);
  const ControlOutput first = controller_step(model, data, kMeasured, kReference);
  controller_step(model, data, kMeasured, kReference);
  reset(model, data);
  const ControlOutput again = controller_step(model, data, kMeasured, kReference);
  EXPECT_EQ(first.umy, again.umy);
  EXPECT_EQ(first.uf, again.uf);
}

TEST(Controller, StepAllocatesNothing) {
#ifndef KESTREL_COUNT_MALLOC
  GTEST_SKIP() << "malloc counting needs glibc without a sanitizer";
#else
  for (Compensation compensation :
       {Compensation::adaptive, Compensation::nominal_linear, Compensation::none}) {
    const ControllerModel model = controller(compensation);
    ControllerData data = make_controller_data(model);
    Measurements y = kMeasured;
    const long before = g_malloc_calls.load();
    for (int k = 0; k < 1000; ++k) {
      y.theta += 1e-6;
      controller_step(model, data, y, kReference);
    }
    const long after = g_malloc_calls.load();
    EXPECT_EQ(after - before, 0) << "controller_step allocated";
  }
  // The counter does count (so the zero above can fail).
  const long before = g_malloc_calls.load();
  const Vector scratch = Vector::Zero(1000);
  EXPECT_GT(g_malloc_calls.load() - before, 0);
  EXPECT_EQ(scratch.size(), 1000);
#endif
}

TEST(Controller, RejectsASamplePeriodTooSlowForTheFastestPole) {
  ControllerOptions options;
  options.control_period = 1.2e-4;  // Ts |lambda| ~ 1.02: still stable
  EXPECT_LT(make_controller(dualstage_design(), options).spectral_radius, 1.0);
  options.control_period = 1.5e-4;  // the sampled loop is unstable
  expect_invalid([&] { make_controller(dualstage_design(), options); },
                 "control_period: 0.00015 s is too slow for the fastest closed-loop pole");
  options.control_period = -1e-4;
  expect_invalid([&] { make_controller(dualstage_design(), options); },
                 "control_period: expected a finite value > 0");
}

TEST(Controller, RejectsInconsistentDesigns) {
  Design design = dualstage_design();
  design.K = Matrix::Zero(2, 3);
  expect_invalid([&] { make_controller(design); }, "K:");
  design = dualstage_design();
  std::swap(design.adaptation.lower[kThetaY2], design.adaptation.upper[kThetaY2]);
  expect_invalid([&] { make_controller(design); }, "theta_y2: inverted bounds");
  design = dualstage_design();
  design.adaptation.lower[kThetaYu] = 0.0;
  design.adaptation.initial[kThetaYu] = 0.0;
  expect_invalid([&] { make_controller(design); }, "theta_yu");
}

}  // namespace
}  // namespace kestrel::dualstage
