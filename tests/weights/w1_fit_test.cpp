#include "kestrel/weights/w1_fit.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>
#include <string>

#include "kestrel/lti/frequency_response.hpp"
#include "test_support.hpp"

namespace kestrel::weights {
namespace {

constexpr double kPi = std::numbers::pi;
const Complex kJ(0.0, 1.0);

// Independent |W(jw)|: dense LU of (jw I - A), not the library's Hessenberg evaluator.
double magnitude(const lti::StateSpace& W, double w) {
  const Index n = W.num_states();
  if (n == 0) return std::abs(W.D()(0, 0));
  const ComplexMatrix M = kJ * w * ComplexMatrix::Identity(n, n) - W.A().cast<Complex>();
  const ComplexMatrix X = M.partialPivLu().solve(W.B().cast<Complex>());
  return std::abs((W.C().cast<Complex>() * X)(0, 0) + W.D()(0, 0));
}

Vector log_grid(double lo, double hi, Index count) {
  Vector w(count);
  for (Index k = 0; k < count; ++k)
    w(k) = lo * std::pow(hi / lo, static_cast<double>(k) / static_cast<double>(count - 1));
  return w;
}

// Transfer function from real polynomial coefficients (decreasing powers) at s.
Complex polyval(const std::vector<double>& c, Complex s) {
  Complex v = 0.0;
  for (double a : c) v = v * s + a;
  return v;
}

// Largest step 20 log10(r_{k+1} / r_k): the grid envelope e_k = max(r_{k-1}, r_k, r_{k+1}) can
// exceed r_k by at most this much, so an exact fit has max excess <= this (plus solver tolerance).
double max_step_db(const Vector& r) {
  double step = 0.0;
  for (Index k = 0; k + 1 < r.size(); ++k)
    step = std::max(step, std::abs(20.0 * std::log10(r(k + 1) / r(k))));
  return step;
}

// Stability and minimum phase, independently of the result's pole/zero lists.
void expect_stable_minimum_phase(const lti::StateSpace& W) {
  const Index n = W.num_states();
  if (n == 0) return;
  const ComplexVector poles = Eigen::EigenSolver<Matrix>(W.A(), false).eigenvalues();
  for (Index i = 0; i < n; ++i) EXPECT_LT(poles(i).real(), 0.0) << "pole " << poles(i);
  const double d = W.D()(0, 0);
  if (d != 0.0) {
    const ComplexVector zeros =
        Eigen::EigenSolver<Matrix>(W.A() - W.B() * W.C() / d, false).eigenvalues();
    for (Index i = 0; i < n; ++i) EXPECT_LT(zeros(i).real(), 0.0) << "zero " << zeros(i);
  }
}

// |W(jw_k)| >= r_k at every grid point (relative 1e-9: the fit keeps 1e-5 dB = 1.2e-6 relative
// over the envelope, far above the ~1e-13 error of a dense LU of an order <= 6 balanced cascade)
// and the reported max excess is the one measured independently (to 1e-6 dB).
void expect_overbound(const W1FitResult& fit, const Vector& w, const Vector& r) {
  double max_excess = -1e300;
  for (Index k = 0; k < w.size(); ++k) {
    const double m = magnitude(fit.weight, w(k));
    EXPECT_GE(m, r(k) * (1.0 - 1e-9)) << "below the radius at w = " << w(k);
    max_excess = std::max(max_excess, 20.0 * std::log10(m / r(k)));
  }
  EXPECT_NEAR(max_excess, fit.max_excess_db, 1e-6);
}

// Dense check of the step envelope between grid points (an independent, sampled version of the
// certificate): 50 points per interval.
void expect_dense_overbound(const lti::StateSpace& W, const Vector& w, const Vector& r) {
  for (Index k = 0; k + 1 < w.size(); ++k) {
    const double c = std::max(r(k), r(k + 1));
    for (int i = 0; i <= 50; ++i) {
      const double wi = w(k) * std::pow(w(k + 1) / w(k), i / 50.0);
      ASSERT_GE(magnitude(W, wi), c * (1.0 - 1e-9)) << "dip below the envelope at " << wi;
    }
  }
}

// A biproper order-2 weight with a 40 dB rise: 0.01 (s + 1)^2 / (s / 100 + 1)^2.
Complex second_order_weight(double w) {
  const Complex s = kJ * w;
  return 0.01 * (s + 1.0) * (s + 1.0) / ((s / 100.0 + 1.0) * (s / 100.0 + 1.0));
}

Vector magnitudes(const std::function<Complex(double)>& f, const Vector& w) {
  Vector r(w.size());
  for (Index k = 0; k < w.size(); ++k) r(k) = std::abs(f(w(k)));
  return r;
}

// Dual-stage gimbal radius (docs/dualstage-model.md section 4): |G_Gnom| |biquad - 1| with
// G_Gnom = theta_yu / (s (s + theta_y1)), theta_yu = 2, theta_y1 = 1.2, and the
// antiresonance/resonance pair fz = 130 Hz, fp = 180 Hz, zeta = 0.1.
Complex dual_stage_delta(double w) {
  const Complex s = kJ * w;
  const double wz = 2.0 * kPi * 130.0, wp = 2.0 * kPi * 180.0, zeta = 0.1;
  const Complex g = 2.0 / (s * (s + 1.2));
  const Complex biquad = (s * s / (wz * wz) + 2.0 * zeta * s / wz + 1.0) /
                         (s * s / (wp * wp) + 2.0 * zeta * s / wp + 1.0);
  return g * (biquad - 1.0);
}

TEST(W1Fit, RecoversKnownSecondOrderWeight) {
  const Vector w = log_grid(0.01, 1e4, 200);
  const Vector r = magnitudes(second_order_weight, w);
  W1FitOptions options;
  options.order = 2;
  const W1FitResult fit = fit_uncertainty_weight(w, r, options);
  ASSERT_TRUE(fit.certified) << fit.message;
  EXPECT_EQ(fit.status, W1FitStatus::kSuccess);
  EXPECT_EQ(fit.order, 2);
  EXPECT_GE(fit.min_margin_db, 0.0);
  // Exact fit: only the envelope step (0.5 dB here) and optimizer tolerance remain.
  const double step = max_step_db(r);
  EXPECT_LE(fit.max_excess_db, step + 0.05) << fit.message;
  EXPECT_DOUBLE_EQ(fit.gain_raise_db, 0.0);  // grid envelope e_k suffices for a smooth weight
  expect_overbound(fit, w, r);
  expect_dense_overbound(fit.weight, w, r);
  expect_stable_minimum_phase(fit.weight);
  // Poles near -100 (double), zeros near -1 (double): excess <= 0.55 dB leaves some freedom in
  // the corners (a double zero may split into 0.78 and 1.16 with the same max excess), so the
  // pairs are checked by their geometric mean (the section's wn) to 10 percent, and the
  // magnitude itself against the true weight over the band.
  ASSERT_EQ(fit.poles.size(), 2);
  EXPECT_NEAR(std::sqrt(std::abs(fit.poles(0)) * std::abs(fit.poles(1))), 100.0, 10.0);
  EXPECT_NEAR(std::sqrt(std::abs(fit.zeros(0)) * std::abs(fit.zeros(1))), 1.0, 0.1);
  for (Index k = 0; k < w.size(); ++k) {
    const double ratio_db =
        20.0 * std::log10(magnitude(fit.weight, w(k)) / std::abs(second_order_weight(w(k))));
    EXPECT_GE(ratio_db, -1e-6) << w(k);
    EXPECT_LE(ratio_db, step + 0.05) << w(k);
  }
}

TEST(W1Fit, RecoversResonantWeightFromItsMagnitude) {
  // Lightly damped pole pair with a zero pair: 5 (s^2 + 2 0.3 50 s + 2500) / (s^2 + 2 0.05 200 s
  // + 40000), 400 points over 1..1e4 rad/s (100 per decade resolve the 0.05-damped peak).
  const auto weight = [](double w) {
    const Complex s = kJ * w;
    return 5.0 * polyval({1.0, 30.0, 2500.0}, s) / polyval({1.0, 20.0, 40000.0}, s);
  };
  const Vector w = log_grid(1.0, 1e4, 400);
  const Vector r = magnitudes(weight, w);
  W1FitOptions options;
  options.order = 2;
  const W1FitResult fit = fit_uncertainty_weight(w, r, options);
  ASSERT_TRUE(fit.certified) << fit.message;
  EXPECT_LE(fit.max_excess_db, max_step_db(r) + 0.05) << fit.message;
  expect_overbound(fit, w, r);
  expect_dense_overbound(fit.weight, w, r);
  expect_stable_minimum_phase(fit.weight);
}

TEST(W1Fit, RecoversRandomThirdOrderWeights) {
  // Seeded random biproper weights: three real or complex pole/zero sections with corner
  // frequencies log-uniform in [1, 1000] rad/s and damping in [0.2, 1]. Fitted at their own order
  // from 120 points, the max excess must be the envelope step plus optimizer tolerance.
  const Vector w = log_grid(0.1, 1e4, 120);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Matrix u = kestrel::testing::random_matrix(6, 1, seed);  // Gaussian
    const auto corner = [&](Index i) { return std::pow(10.0, 1.5 + std::tanh(u(i)) * 1.5); };
    const double wz = corner(0), zz = 0.2 + 0.8 / (1.0 + u(1) * u(1)), z1 = corner(2);
    const double wp = corner(3), zp = 0.2 + 0.8 / (1.0 + u(4) * u(4)), p1 = corner(5);
    const auto weight = [&](double x) {
      const Complex s = kJ * x;
      return polyval({1.0, 2.0 * zz * wz, wz * wz}, s) * (s + z1) /
             (polyval({1.0, 2.0 * zp * wp, wp * wp}, s) * (s + p1));
    };
    const Vector r = magnitudes(weight, w);
    W1FitOptions options;
    options.order = 3;
    const W1FitResult fit = fit_uncertainty_weight(w, r, options);
    ASSERT_TRUE(fit.certified) << "seed " << seed << ": " << fit.message;
    EXPECT_LE(fit.max_excess_db, max_step_db(r) + 0.1) << "seed " << seed << ": " << fit.message;
    expect_overbound(fit, w, r);
    expect_dense_overbound(fit.weight, w, r);
    expect_stable_minimum_phase(fit.weight);
  }
}

TEST(W1Fit, BoundsBothDirectionsOnRippledRadius) {
  // r = |W_true| times a +-1 dB ripple: 10^(1/20) W_true over-bounds it with excess <= 2 dB,
  // so the optimum is <= 2 dB + the envelope step; it can never be below r at any grid point.
  const Vector w = log_grid(0.01, 1e4, 300);
  Vector r = magnitudes(second_order_weight, w);
  for (Index k = 0; k < w.size(); ++k)
    r(k) *= std::pow(10.0, std::sin(7.0 * std::log(w(k))) / 20.0);
  for (W1Optimizer optimizer : {W1Optimizer::kIpopt, W1Optimizer::kBoth}) {
    W1FitOptions options;
    options.order = 2;
    options.optimizer = optimizer;
    const W1FitResult fit = fit_uncertainty_weight(w, r, options);
    ASSERT_TRUE(fit.certified) << to_string(optimizer) << ": " << fit.message;
    EXPECT_LE(fit.max_excess_db, 2.0 + max_step_db(r) + 0.05) << to_string(optimizer);
    EXPECT_GT(fit.max_excess_db, 0.5) << "cannot beat the ripple's half amplitude";
    expect_overbound(fit, w, r);
    expect_dense_overbound(fit.weight, w, r);
    expect_stable_minimum_phase(fit.weight);
  }
}

TEST(W1Fit, PolishNeverWorseThanStart) {
  const Vector w = log_grid(2.0 * kPi * 0.1, 2.0 * kPi * 5000.0, 300);
  const Vector r = magnitudes(dual_stage_delta, w);
  W1FitOptions options;
  options.order = 3;
  options.optimizer = W1Optimizer::kIpopt;
  const W1FitResult start = fit_uncertainty_weight(w, r, options);
  options.optimizer = W1Optimizer::kBoth;
  const W1FitResult both = fit_uncertainty_weight(w, r, options);
  options.optimizer = W1Optimizer::kNlopt;
  const W1FitResult nlopt = fit_uncertainty_weight(w, r, options);
  for (const W1FitResult* fit : {&start, &both, &nlopt}) {
    ASSERT_TRUE(fit->certified) << fit->message;
    expect_overbound(*fit, w, r);
    expect_stable_minimum_phase(fit->weight);
  }
  // The polish result replaces the start only when its max excess is not larger; the certificate
  // gain raise is then the same or smaller (1e-6 dB: the safety margin's scale).
  EXPECT_LE(both.max_excess_db, start.max_excess_db + 1e-6);
  EXPECT_EQ(both.orders[0].start_status.rfind("Solve", 0), 0u) << both.orders[0].start_status;
}

TEST(W1Fit, DualStageRadiusAutomaticOrder) {
  // 300 log-spaced points 0.1 Hz .. 5 kHz: integrating plant times the resonance pair error.
  const Vector w = log_grid(2.0 * kPi * 0.1, 2.0 * kPi * 5000.0, 300);
  const Vector r = magnitudes(dual_stage_delta, w);
  const W1FitResult fit = fit_uncertainty_weight(w, r);  // target 6 dB, max order 6
  ASSERT_TRUE(fit.certified) << fit.message;
  EXPECT_EQ(fit.status, W1FitStatus::kSuccess) << fit.message;
  EXPECT_LE(fit.max_excess_db, 6.0);
  EXPECT_GE(fit.min_margin_db, 0.0);
  EXPECT_GE(fit.mean_excess_db, 0.0);
  EXPECT_LE(fit.mean_excess_db, fit.max_excess_db);
  EXPECT_GT(fit.area_db_decade, 0.0);
  // |dG| spans ~0.1 Hz..5 kHz with a -40 dB/decade tail: a constant cannot be within 6 dB.
  ASSERT_GE(fit.orders.size(), 2u);
  EXPECT_GT(fit.orders[0].max_excess_db, 6.0);
  EXPECT_EQ(fit.orders.back().order, fit.order);
  for (std::size_t i = 0; i + 1 < fit.orders.size(); ++i) {
    EXPECT_TRUE(!fit.orders[i].certified || fit.orders[i].max_excess_db > 6.0)
        << "order " << fit.orders[i].order << " already met the target";
  }
  expect_overbound(fit, w, r);
  expect_dense_overbound(fit.weight, w, r);
  expect_stable_minimum_phase(fit.weight);
  for (Index i = 0; i < fit.poles.size(); ++i) EXPECT_LT(fit.poles(i).real(), 0.0);
  for (Index i = 0; i < fit.zeros.size(); ++i) EXPECT_LT(fit.zeros(i).real(), 0.0);
  // The public certificate on the realized state space agrees with the fit's own.
  const WeightCertificate cert = certify_weight(fit.weight, w, r);
  EXPECT_TRUE(cert.certified) << cert.message;
  EXPECT_NEAR(cert.min_margin_db, fit.min_margin_db, 1e-6);
  EXPECT_NEAR(cert.max_excess_db, fit.max_excess_db, 1e-6);
}

TEST(W1Fit, AutomaticOrderPicksLowestAdequate) {
  // 40 dB/decade rise over two decades: order 0 is 80 dB off, order 1 (20 dB/decade) cannot
  // follow the slope within 2 dB, order 2 is exact up to the envelope step (1.2 dB: 33 points per
  // decade at 40 dB/decade).
  const Vector w = log_grid(0.01, 1e4, 200);
  const Vector r = magnitudes(second_order_weight, w);
  ASSERT_LT(max_step_db(r), 1.25);
  W1FitOptions options;
  options.target_excess_db = 2.0;
  const W1FitResult fit = fit_uncertainty_weight(w, r, options);
  ASSERT_TRUE(fit.certified) << fit.message;
  EXPECT_EQ(fit.order, 2);
  ASSERT_EQ(fit.orders.size(), 3u);
  EXPECT_GT(fit.orders[0].max_excess_db, 70.0);
  EXPECT_GT(fit.orders[1].max_excess_db, 2.0);
  EXPECT_LE(fit.orders[2].max_excess_db, 2.0);
  for (const W1OrderRow& row : fit.orders) {
    EXPECT_TRUE(row.certified);
    EXPECT_GE(row.min_margin_db, 0.0);
    EXPECT_GE(row.seconds, 0.0);
  }
  // Order-0 weight is the constant max r (times the safety margin): excess = max r / min r.
  const double spread = 20.0 * std::log10(r.maxCoeff() / r.minCoeff());
  EXPECT_NEAR(fit.orders[0].max_excess_db, spread, 1e-3);  // within the 1e-4 ln-r rounding
}

TEST(W1Fit, TargetNotReachedReportsBestOrder) {
  const Vector w = log_grid(0.01, 1e4, 200);
  const Vector r = magnitudes(second_order_weight, w);
  W1FitOptions options;
  options.max_order = 1;
  options.target_excess_db = 2.0;
  const W1FitResult fit = fit_uncertainty_weight(w, r, options);
  EXPECT_EQ(fit.status, W1FitStatus::kTargetNotReached) << fit.message;
  EXPECT_TRUE(fit.certified);
  EXPECT_EQ(fit.order, 1);  // order 1 beats the constant
  EXPECT_EQ(fit.orders.size(), 2u);
  // The report says so (the CLI exits 0 and prints one line with this message).
  const nlohmann::json j = to_json(fit);
  EXPECT_EQ(j["status"].get<std::string>(), "target_not_reached");
  EXPECT_NE(fit.message.find("no order up to 1 reaches max excess <= 2 dB"), std::string::npos)
      << fit.message;
}

TEST(W1Fit, StrictlyProperWeight) {
  // Relative degree 1: W rolls off; the radius of a strictly proper weight 100 / (s + 10).
  const Vector w = log_grid(0.1, 1e3, 150);
  const Vector r = magnitudes([](double x) { return 100.0 / (kJ * x + 10.0); }, w);
  W1FitOptions options;
  options.order = 1;
  options.relative_degree = 1;
  const W1FitResult fit = fit_uncertainty_weight(w, r, options);
  ASSERT_TRUE(fit.certified) << fit.message;
  EXPECT_EQ(fit.weight.D()(0, 0), 0.0);
  EXPECT_EQ(fit.zeros.size(), 0);
  EXPECT_LE(fit.max_excess_db, max_step_db(r) + 0.05);
  ASSERT_EQ(fit.poles.size(), 1);
  EXPECT_NEAR(fit.poles(0).real(), -10.0, 0.5);
  expect_overbound(fit, w, r);
  // certify_weight's Rosenbrock-pencil path (D = 0) reproduces the fit's certificate.
  const WeightCertificate cert = certify_weight(fit.weight, w, r);
  EXPECT_TRUE(cert.certified) << cert.message;
  EXPECT_NEAR(cert.min_margin_db, fit.min_margin_db, 1e-6);
}

TEST(W1Fit, GainRaisedWhenFirstFitFailsCertificate) {
  // With grid constraints against r_k itself (fitmagfrd style), the exact fit of a rising radius
  // lies below the step envelope c_k = r_{k+1} inside every rising interval: the first
  // certificate fails, the gain is raised by the missing margin (about one envelope step), and
  // the second certificate must pass, also against a dense independent check.
  const Vector w = log_grid(0.01, 1e4, 200);
  const Vector r = magnitudes(second_order_weight, w);
  W1FitOptions options;
  options.order = 2;
  options.envelope_constraints = false;
  const W1FitResult fit = fit_uncertainty_weight(w, r, options);
  ASSERT_TRUE(fit.certified) << fit.message;
  EXPECT_GE(fit.min_margin_db, 0.0);
  const double step = max_step_db(r);
  EXPECT_GT(fit.gain_raise_db, 0.5 * step) << fit.message;
  EXPECT_LT(fit.gain_raise_db, step + 0.05) << fit.message;
  EXPECT_NE(fit.message.find("gain raised"), std::string::npos);
  expect_overbound(fit, w, r);
  expect_dense_overbound(fit.weight, w, r);
  expect_stable_minimum_phase(fit.weight);
  EXPECT_TRUE(certify_weight(fit.weight, w, r).certified);
}

// A weight that over-bounds r at every grid point but dips between two of them.
TEST(W1Certificate, CatchesDipBetweenGridPoints) {
  // Notch (s^2 + 2 0.01 10 s + 100) / (s^2 + 2 0.7 10 s + 100): |W(j10)| = 0.014; on a grid of
  // 10 points per decade with 10 rad/s midway between two points, |W| >= 0.16 at the points.
  const Vector w = log_grid(std::pow(10.0, -0.95), std::pow(10.0, 2.95), 40);
  Matrix A(2, 2), B(2, 1), C(1, 2), D(1, 1);
  A << 0.0, 1.0, -100.0, -14.0;  // companion of s^2 + 14 s + 100
  B << 0.0, 1.0;
  C << 0.0, 0.2 - 14.0;  // num - den = (0.2 - 14) s
  D << 1.0;
  const lti::StateSpace W(A, B, C, D);
  Vector r(w.size());
  double grid_min = 1e300;
  for (Index k = 0; k < w.size(); ++k) {
    grid_min = std::min(grid_min, magnitude(W, w(k)));
  }
  r.setConstant(0.5 * grid_min);  // 6 dB under |W| at every grid point
  for (Index k = 0; k < w.size(); ++k) ASSERT_GT(magnitude(W, w(k)), r(k));
  ASSERT_LT(magnitude(W, 10.0), r(0));  // the dip, independently
  const WeightCertificate cert = certify_weight(W, w, r);
  EXPECT_FALSE(cert.certified) << cert.message;
  EXPECT_EQ(cert.failed_intervals, 1);
  EXPECT_GT(cert.failed_frequency, std::pow(10.0, 0.95));
  EXPECT_LT(cert.failed_frequency, std::pow(10.0, 1.05));
  EXPECT_LT(cert.min_margin_db, -10.0);
  EXPECT_NEAR(cert.tightest_frequency, 10.0, 0.05);
  EXPECT_NE(cert.message.find("not certified"), std::string::npos);

  // With the radius under the notch bottom everywhere the same weight is certified.
  r.setConstant(0.9 * magnitude(W, 10.0));
  const WeightCertificate ok = certify_weight(W, w, r);
  EXPECT_TRUE(ok.certified) << ok.message;
  EXPECT_NEAR(ok.min_margin_db, 20.0 * std::log10(1.0 / 0.9), 1e-3);
}

TEST(W1Certificate, CatchesShallowDipAgainstDenseTruth) {
  // A broad, shallow notch (zeta 0.45 over 0.5: -0.9 dB) centred between grid points of a coarse
  // grid (5 per decade). r = the smallest grid magnitude less 0.001 dB: every grid point passes;
  // the dense minimum (2e4 samples) decides what the certificate must say.
  const Vector w = log_grid(std::pow(10.0, -0.9), std::pow(10.0, 2.9), 20);
  Matrix A(2, 2), B(2, 1), C(1, 2), D(1, 1);
  A << 0.0, 1.0, -100.0, -10.0;  // s^2 + 2 0.5 10 s + 100
  B << 0.0, 1.0;
  C << 0.0, 9.0 - 10.0;  // numerator s^2 + 2 0.45 10 s + 100
  D << 1.0;
  const lti::StateSpace W(A, B, C, D);
  double grid_min = 1e300;
  for (Index k = 0; k < w.size(); ++k) grid_min = std::min(grid_min, magnitude(W, w(k)));
  const Vector r = Vector::Constant(w.size(), grid_min * std::pow(10.0, -0.001 / 20.0));
  double dense_min = 1e300;
  for (int i = 0; i <= 20000; ++i)
    dense_min = std::min(dense_min, magnitude(W, w(0) * std::pow(w(w.size() - 1) / w(0), i / 2e4)));
  ASSERT_LT(dense_min, r(0) * (1.0 - 1e-6));  // the truth: a dip of > 1e-6 relative
  const WeightCertificate cert = certify_weight(W, w, r);
  EXPECT_FALSE(cert.certified) << cert.message;
  EXPECT_NEAR(cert.min_margin_db, 20.0 * std::log10(dense_min / r(0)), 1e-4);
  EXPECT_NEAR(cert.tightest_frequency, 10.0, 0.05);
  // Lowering r to the dense minimum less 0.001 dB certifies it.
  const Vector r_ok = Vector::Constant(w.size(), dense_min * std::pow(10.0, -0.001 / 20.0));
  EXPECT_TRUE(certify_weight(W, w, r_ok).certified);
}

TEST(W1Certificate, StaticAndZeroWeights) {
  const Vector w = log_grid(1.0, 100.0, 10);
  const Vector r = Vector::Constant(10, 2.0);
  EXPECT_TRUE(certify_weight(lti::StateSpace::gain(Matrix::Constant(1, 1, 2.5)), w, r).certified);
  EXPECT_FALSE(certify_weight(lti::StateSpace::gain(Matrix::Constant(1, 1, 1.5)), w, r).certified);
  EXPECT_FALSE(certify_weight(lti::StateSpace::gain(Matrix::Zero(1, 1)), w, r).certified);
}

void expect_invalid(const std::function<void()>& call, const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "expected InvalidInput containing '" << fragment << "'";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

// A radius spanning 160 dB, |(s/1e3 + 1)^2 / (s/0.1 + 1)^2| on 0.01 .. 1e5 rad/s. The convex start
// with scaled coefficients converges (the unscaled one stops at its iteration limit with a
// ~160 dB excess: the reason for scaled_start), and polished it recovers the weight exactly.
TEST(W1Fit, ScaledIpoptStartRecoversAWideRangeWeight) {
  const Vector w = log_grid(0.01, 1e5, 150);
  const Vector r = magnitudes(
      [](double x) {
        const Complex s = kJ * x;
        return (s / 1e3 + 1.0) * (s / 1e3 + 1.0) / ((s / 0.1 + 1.0) * (s / 0.1 + 1.0));
      },
      w);
  ASSERT_GT(20 * std::log10(r.maxCoeff() / r.minCoeff()), 155.0);
  W1FitOptions options;
  options.order = 2;
  options.optimizer = W1Optimizer::kIpopt;
  const W1FitResult unscaled = fit_uncertainty_weight(w, r, options);
  EXPECT_EQ(unscaled.orders[0].start_status, "Maximum_Iterations_Exceeded");
  EXPECT_GT(unscaled.max_excess_db, 100.0);
  options.scaled_start = true;
  const W1FitResult start = fit_uncertainty_weight(w, r, options);
  ASSERT_TRUE(start.certified) << start.message;
  EXPECT_EQ(start.orders[0].start_status, "Solve_Succeeded");
  EXPECT_LT(start.max_excess_db, 10.0);
  options.optimizer = W1Optimizer::kBoth;
  const W1FitResult fit = fit_uncertainty_weight(w, r, options);
  ASSERT_TRUE(fit.certified) << fit.message;
  EXPECT_LE(fit.max_excess_db, max_step_db(r) + 0.05) << fit.message;
  expect_overbound(fit, w, r);
  expect_dense_overbound(fit.weight, w, r);
  expect_stable_minimum_phase(fit.weight);
}

TEST(W1Fit, RejectsInvalidInput) {
  const Vector w = log_grid(1.0, 100.0, 10);
  const Vector r = Vector::Constant(10, 1.0);
  Vector bad_w = w;
  bad_w(4) = bad_w(3);
  expect_invalid([&] { fit_uncertainty_weight(bad_w, r); }, "w: expected strictly increasing");
  bad_w = w;
  bad_w(2) = std::nan("");
  expect_invalid([&] { fit_uncertainty_weight(bad_w, r); }, "w: expected finite frequencies > 0");
  bad_w(2) = -1.0;
  expect_invalid([&] { fit_uncertainty_weight(bad_w, r); }, "w[2] = -1");
  Vector bad_r = r;
  bad_r(5) = 0.0;
  expect_invalid([&] { fit_uncertainty_weight(w, bad_r); }, "radius: expected finite values > 0");
  bad_r(5) = -2.0;
  expect_invalid([&] { fit_uncertainty_weight(w, bad_r); }, "radius[5] = -2");
  bad_r(5) = std::nan("");
  expect_invalid([&] { fit_uncertainty_weight(w, bad_r); }, "radius[5] = nan");
  expect_invalid([&] { fit_uncertainty_weight(w, Vector::Ones(9)); }, "radius: expected 10 values");
  expect_invalid([&] { fit_uncertainty_weight(Vector::Ones(1), Vector::Ones(1)); },
                 "w: expected at least 2");
  W1FitOptions options;
  options.order = 7;
  expect_invalid([&] { fit_uncertainty_weight(w, r, options); }, "options.order");
  options.order = 1;
  options.relative_degree = 2;
  expect_invalid([&] { fit_uncertainty_weight(w, r, options); }, "options.relative_degree");
  options = {};
  options.target_excess_db = 0.0;
  expect_invalid([&] { fit_uncertainty_weight(w, r, options); }, "options.target_excess_db");
  options = {};
  options.min_damping = 0.0;
  expect_invalid([&] { fit_uncertainty_weight(w, r, options); }, "options.min_damping");

  const lti::StateSpace mimo = lti::StateSpace::gain(Matrix::Ones(2, 1));
  expect_invalid([&] { certify_weight(mimo, w, r); }, "W: expected a SISO weight");
  const lti::StateSpace discrete = lti::StateSpace::gain(Matrix::Ones(1, 1), 0.01);
  expect_invalid([&] { certify_weight(discrete, w, r); }, "W: expected a continuous-time");
  expect_invalid([&] { certify_weight(lti::StateSpace::gain(Matrix::Ones(1, 1)), w, bad_r); },
                 "radius");
}

TEST(W1Fit, JsonReportHasFormatKeys) {
  const Vector w = log_grid(0.01, 1e4, 100);
  const Vector r = magnitudes(second_order_weight, w);
  W1FitOptions options;
  options.max_order = 2;
  const W1FitResult fit = fit_uncertainty_weight(w, r, options);
  const nlohmann::json j = to_json(fit);
  for (const char* key :
       {"order", "min_margin_db", "max_excess_db", "mean_excess_db", "area_db_decade", "certified",
        "tightest_frequency", "optimizer", "seconds", "orders"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["order"].get<int>(), fit.order);
  EXPECT_EQ(j["optimizer"].get<std::string>(), "both");
  EXPECT_EQ(j["certified"].get<bool>(), true);
  EXPECT_EQ(j["orders"].size(), fit.orders.size());
  EXPECT_DOUBLE_EQ(j["orders"][0]["max_excess_db"].get<double>(), fit.orders[0].max_excess_db);
}

// Three lightly damped antiresonance/resonance pairs (zeta 0.02) on 1/(s (s + 10)), 1 Hz .. 5 kHz:
// a radius with three peaks and three notches, which a low order cannot follow.
Complex three_modes_delta(double w) {
  const Complex s = kJ * w;
  const auto pair = [&](double fz, double fp) {
    const double wz = 2.0 * kPi * fz, wp = 2.0 * kPi * fp, zeta = 0.02;
    return (s * s / (wz * wz) + 2.0 * zeta * s / wz + 1.0) /
           (s * s / (wp * wp) + 2.0 * zeta * s / wp + 1.0);
  };
  return 1.0 / (s * (s + 10.0)) * (pair(40, 55) * pair(250, 320) * pair(1100, 1400) - 1.0);
}

W1FitOptions resonant_search_options() {
  W1FitOptions options;
  options.max_order = 8;
  options.target_excess_db = 0.5;  // below what any order reaches here: every order is tried
  options.optimizer = W1Optimizer::kNlopt;
  return options;
}

TEST(W1Fit, MoreOrderNeverGivesMoreExcess) {
  // Order n + 1 keeps order n's certified weight as a candidate (a cancelling pair added), so
  // the certified max excess is non-increasing in the order; the resonance and notch starts make
  // it fall where a section can follow one more peak or notch.
  const Vector w = log_grid(2.0 * kPi * 1.0, 2.0 * kPi * 5000.0, 150);
  const Vector r = magnitudes(three_modes_delta, w);
  const W1FitResult fit = fit_uncertainty_weight(w, r, resonant_search_options());
  ASSERT_TRUE(fit.certified) << fit.message;
  EXPECT_EQ(fit.status, W1FitStatus::kTargetNotReached);
  ASSERT_EQ(fit.orders.size(), 9u);
  for (std::size_t i = 0; i + 1 < fit.orders.size(); ++i) {
    EXPECT_TRUE(fit.orders[i].certified);
    // (1e-3 dB: the search ranks on the radius rounded up by < 0.0009 dB, the rows are on the
    // measured one.)
    EXPECT_LE(fit.orders[i + 1].max_excess_db, fit.orders[i].max_excess_db + 1e-3)
        << "order " << fit.orders[i + 1].order << " has more excess than order "
        << fit.orders[i].order;
  }
  // Three peaks and notches: order 8 follows them far better than order 2 (which overbounds
  // the peaks with a smooth curve).
  EXPECT_LT(fit.orders[8].max_excess_db, fit.orders[2].max_excess_db - 10.0);
  // The chosen order is within 0.5 dB of the smallest max excess.
  double smallest = HUGE_VAL;
  for (const W1OrderRow& row : fit.orders) smallest = std::min(smallest, row.max_excess_db);
  EXPECT_LE(fit.max_excess_db, smallest + 0.5);
  // Certified between the grid points, checked independently (dense LU, 50 points per interval).
  expect_overbound(fit, w, r);
  expect_dense_overbound(fit.weight, w, r);
  expect_stable_minimum_phase(fit.weight);
}

TEST(W1Fit, ChosenOrderIsReproducibleUnderTinyPerturbations) {
  // The data rounded in its last digits (1e-9 relative, fixed seed): the same order, and the same
  // max excess within the order tolerance.
  const Vector w = log_grid(2.0 * kPi * 1.0, 2.0 * kPi * 5000.0, 150);
  const Vector r = magnitudes(three_modes_delta, w);
  const W1FitResult fit = fit_uncertainty_weight(w, r, resonant_search_options());
  Vector perturbed = r;
  std::uint64_t state = 23;
  for (Index k = 0; k < r.size(); ++k) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    const double u = static_cast<double>(state >> 11) * 0x1.0p-53 * 2.0 - 1.0;
    perturbed(k) *= 1.0 + 1e-9 * u;
  }
  ASSERT_NE((perturbed - r).cwiseAbs().maxCoeff(), 0.0);
  const W1FitResult again = fit_uncertainty_weight(w, perturbed, resonant_search_options());
  EXPECT_EQ(again.order, fit.order);
  EXPECT_NEAR(again.max_excess_db, fit.max_excess_db, 0.5);
  EXPECT_TRUE(again.certified);
}

TEST(W1Fit, ProgressIsReportedPerOrder) {
  const Vector w = log_grid(0.01, 1e4, 100);
  const Vector r = magnitudes(second_order_weight, w);
  W1FitOptions options;
  options.target_excess_db = 2.0;
  std::vector<int> seen;
  options.on_order = [&](const W1OrderRow& row) { seen.push_back(row.order); };
  const W1FitResult fit = fit_uncertainty_weight(w, r, options);
  ASSERT_EQ(seen.size(), fit.orders.size());
  for (std::size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], fit.orders[i].order);
}

}  // namespace
}  // namespace kestrel::weights
