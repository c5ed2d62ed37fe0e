// The curves of the W1 plot (w1_plot_data) and the excess diagnostics of the certificate:
// the lower bound on the max excess that a jagged radius forces on every weight.
#include "kestrel/weights/w1_plot_data.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>

#include "kestrel/weights/w1_fit.hpp"
#include "test_support.hpp"

namespace kestrel::weights {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
const Complex kJ(0.0, 1.0);

Vector log_grid(double lo, double hi, Index count) {
  Vector w(count);
  for (Index k = 0; k < count; ++k)
    w(k) = lo * std::pow(hi / lo, static_cast<double>(k) / static_cast<double>(count - 1));
  return w;
}

double db(double x) { return 20.0 * std::log10(x); }

// Independent |W(jw)| by a dense LU of (jw I - A).
double magnitude(const lti::StateSpace& W, double w) {
  const Index n = W.num_states();
  if (n == 0) return std::abs(W.D()(0, 0));
  const ComplexMatrix M = kJ * w * ComplexMatrix::Identity(n, n) - W.A().cast<Complex>();
  return std::abs((W.C().cast<Complex>() * M.partialPivLu().solve(W.B().cast<Complex>()))(0, 0) +
                  W.D()(0, 0));
}

// A resonant radius, 0.02 (s^2 + 2 0.05 10 s + 100) / (s^2 + 2 0.05 30 s + 900) with a rise.
Vector resonant_radius(const Vector& w) {
  Vector r(w.size());
  for (Index k = 0; k < w.size(); ++k) {
    const Complex s = kJ * w(k);
    r(k) = std::abs(2.0 * (s + 1.0) * (s * s + 1.0 * s + 100.0) /
                    ((s + 10.0) * (s * s + 3.0 * s + 900.0)));
  }
  return r;
}

TEST(W1PlotData, CurvesAreTheRadiusItsStepEnvelopeAndTheWeightBetweenGridPoints) {
  const Vector w = log_grid(0.1, 1000.0, 80);
  const Vector r = resonant_radius(w);
  W1FitOptions options;
  options.order = 3;
  const W1FitResult fit = fit_uncertainty_weight(w, r, options);
  ASSERT_TRUE(fit.certified) << fit.message;
  const int per = 6;
  const W1PlotData data = w1_plot_data(fit.weight, w, r, fit.tightest_frequency, per);

  ASSERT_EQ(data.radius.freq_hz.size(), 80u);
  ASSERT_EQ(data.envelope.freq_hz.size(), 2u * 79u);
  ASSERT_EQ(data.weight.freq_hz.size(), static_cast<std::size_t>(79 * per + 1));
  for (Index k = 0; k < 80; ++k) {
    EXPECT_DOUBLE_EQ(data.radius.freq_hz[k], w(k) / kTwoPi);
    EXPECT_DOUBLE_EQ(data.radius.magnitude_db[k], db(r(k)));
  }
  for (Index k = 0; k < 79; ++k) {
    const double c = db(std::max(r(k), r(k + 1)));
    EXPECT_DOUBLE_EQ(data.envelope.freq_hz[2 * k], w(k) / kTwoPi);
    EXPECT_DOUBLE_EQ(data.envelope.freq_hz[2 * k + 1], w(k + 1) / kTwoPi);
    EXPECT_EQ(data.envelope.magnitude_db[2 * k], c);
    EXPECT_EQ(data.envelope.magnitude_db[2 * k + 1], c);
    // The weight's points of interval k lie in it, above the envelope (the certificate, sampled)
    // and equal to the independently evaluated |W|; its first point is the grid point w_k.
    EXPECT_NEAR(data.weight.freq_hz[k * per], w(k) / kTwoPi, 1e-12 * w(k));
    for (int j = 0; j <= per; ++j) {
      const std::size_t at = static_cast<std::size_t>(k * per + j);
      const double f = data.weight.freq_hz[at];
      EXPECT_GE(f, w(k) / kTwoPi * (1 - 1e-14));
      EXPECT_LE(f, w(k + 1) / kTwoPi * (1 + 1e-14));
      EXPECT_GE(data.weight.magnitude_db[at], c - 1e-9) << "interval " << k << " point " << j;
      EXPECT_NEAR(data.weight.magnitude_db[at], db(magnitude(fit.weight, kTwoPi * f)), 1e-9);
    }
  }
  EXPECT_DOUBLE_EQ(data.weight.freq_hz.back(), w(79) / kTwoPi);
  // The tightest point sits min_margin_db above the envelope of its interval (the higher of the
  // two when it is a grid point).
  EXPECT_DOUBLE_EQ(data.tightest_hz, fit.tightest_frequency / kTwoPi);
  double level = 0.0;
  for (Index k = 0; k + 1 < w.size(); ++k)
    if (w(k) <= fit.tightest_frequency && fit.tightest_frequency <= w(k + 1))
      level = std::max(level, std::max(r(k), r(k + 1)));
  EXPECT_NEAR(data.tightest_db - db(level), fit.min_margin_db, 1e-6);
  EXPECT_NEAR(data.tightest_db, db(magnitude(fit.weight, fit.tightest_frequency)), 1e-9);
}

TEST(W1PlotData, RejectsBadInput) {
  const Vector w = log_grid(1.0, 10.0, 5);
  const Vector r = Vector::Ones(5);
  const lti::StateSpace W = lti::StateSpace::gain(Matrix::Ones(1, 1));
  const auto message = [&](const std::function<void()>& call) {
    try {
      call();
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("no InvalidInput");
  };
  EXPECT_NE(message([&] {
              w1_plot_data(W, w, r, 20.0);
            }).find("tightest_frequency: expected a value in [w_1, w_K]"),
            std::string::npos);
  EXPECT_NE(message([&] {
              w1_plot_data(W, w, r, 2.0, 0);
            }).find("points_per_interval: expected >= 1, got 0"),
            std::string::npos);
  EXPECT_NE(message([&] {
              w1_plot_data(lti::StateSpace::gain(Matrix::Ones(2, 1)), w, r, 2.0);
            }).find("W: expected a continuous SISO weight"),
            std::string::npos);
  Vector bad = r;
  bad(3) = -1.0;
  EXPECT_NE(message([&] { w1_plot_data(W, w, bad, 2.0); }).find("radius[3] = -1"),
            std::string::npos);
}

// A flat radius with one dip of 20 dB: every certified weight has |W| >= 1 on both intervals
// around the dip, so its excess there is >= 20 dB; the constant weight 1 attains the bound, and
// its excess over the least admissible level max(r_{k-1}, r_k, r_{k+1}) is 0 dB.
TEST(W1Certificate, JaggedRadiusForcesAnExcessLowerBound) {
  const Vector w = log_grid(1.0, 100.0, 41);
  Vector r = Vector::Ones(41);
  r(17) = 0.1;
  r(30) = 0.5;  // a smaller dip: 6.02 dB
  const WeightCertificate unit = certify_weight(lti::StateSpace::gain(Matrix::Ones(1, 1)), w, r);
  ASSERT_TRUE(unit.certified) << unit.message;
  EXPECT_NEAR(unit.excess_lower_bound_db, 20.0, 1e-12);
  EXPECT_NEAR(unit.max_excess_db, 20.0, 1e-12);
  EXPECT_DOUBLE_EQ(unit.max_excess_frequency, w(17));
  EXPECT_NEAR(unit.max_envelope_excess_db, 0.0, 1e-12);
  // The fit cannot beat the bound at any order and reports why the 6 dB target is out of reach.
  W1FitOptions options;
  options.max_order = 2;
  const W1FitResult fit = fit_uncertainty_weight(w, r, options);
  ASSERT_TRUE(fit.certified) << fit.message;
  EXPECT_EQ(fit.status, W1FitStatus::kTargetNotReached);
  EXPECT_NEAR(fit.excess_lower_bound_db, 20.0, 1e-12);
  for (const W1OrderRow& row : fit.orders) EXPECT_GE(row.max_excess_db, 20.0 - 1e-9);
  EXPECT_NE(fit.message.find("no weight of any order can"), std::string::npos) << fit.message;
  EXPECT_EQ(to_json(fit)["excess_lower_bound_db"].get<double>(), fit.excess_lower_bound_db);
}

}  // namespace
}  // namespace kestrel::weights
