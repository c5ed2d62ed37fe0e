// closed_loop_cost against closed forms: first-order loops whose K S, T_i and T are known.
#include "kestrel/weights/closed_loop_cost.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "kestrel/lti/interconnect.hpp"
#include "test_support.hpp"

namespace kestrel::weights {
namespace {

Vector log_grid(double lo, double hi, Index count) {
  Vector w(count);
  for (Index k = 0; k < count; ++k)
    w(k) = lo * std::pow(hi / lo, static_cast<double>(k) / static_cast<double>(count - 1));
  return w;
}

// b / (s + a), SISO.
lti::StateSpace first_order(double b, double a) {
  return lti::StateSpace(Matrix::Constant(1, 1, -a), Matrix::Constant(1, 1, b), Matrix::Ones(1, 1),
                         Matrix::Zero(1, 1));
}

lti::StateSpace gain(double k) { return lti::StateSpace::gain(Matrix::Constant(1, 1, k)); }

TEST(ClosedLoopCost, AdditiveFormIsKSWithItsHighFrequencyLimit) {
  // G = 1/(s + 1), K = 3: K S = 3 (s + 1)/(s + 4), |K S| rises to its supremum 3 as w -> inf.
  // Constant radius 0.5 and W1 = 0.5: raw = 1.5 |(j w_K + 1)/(j w_K + 4)|, fit = 1.5.
  const Vector w = log_grid(0.01, 10.0, 60);
  const Vector r = Vector::Constant(60, 0.5);
  const ClosedLoopCost c =
      closed_loop_cost(first_order(1, 1), gain(3), gain(0.5), w, r, UncertaintyForm::kAdditive);
  EXPECT_EQ(c.transfer, "K S");
  EXPECT_TRUE(c.closed_loop_stable);
  const double at_top = std::abs(Complex(1, 10) / Complex(4, 10));
  EXPECT_NEAR(c.raw_peak, 1.5 * at_top, 1e-12);
  EXPECT_DOUBLE_EQ(c.raw_peak_frequency, 10.0);
  EXPECT_NEAR(c.fit_grid_peak, 1.5 * at_top, 1e-12);
  EXPECT_NEAR(c.fit_hinf, 1.5, 1e-9);
  EXPECT_NEAR(c.cost_db, -20 * std::log10(at_top), 1e-8);
  EXPECT_EQ(c.message, "ok");
  // The same loop written u = K y with K = -3.
  const ClosedLoopCost p = closed_loop_cost(first_order(1, 1), gain(-3), gain(0.5), w, r,
                                            UncertaintyForm::kAdditive, true);
  EXPECT_NEAR(p.raw_peak, c.raw_peak, 1e-14);
  EXPECT_NEAR(p.fit_hinf, c.fit_hinf, 1e-9);
}

TEST(ClosedLoopCost, MultiplicativeFormsAreTheComplementarySensitivities) {
  // Input: G = 2/(s + 1), K = 1: T_i = 2/(s + 3), peak 2/3 at w = 0. W1 = 1, r = 1.
  const Vector w = log_grid(0.01, 100.0, 50);
  const Vector r = Vector::Ones(50);
  const ClosedLoopCost in = closed_loop_cost(first_order(2, 1), gain(1), gain(1), w, r,
                                             UncertaintyForm::kInputMultiplicative);
  EXPECT_EQ(in.transfer, "K G (I + K G)^-1");
  EXPECT_NEAR(in.raw_peak, 2.0 / std::abs(Complex(3, 0.01)), 1e-12);
  EXPECT_NEAR(in.fit_hinf, 2.0 / 3.0, 1e-9);
  // Output, 2 x 2: G = diag(1/(s + 1), 2/(s + 1)), K = I: T = diag(1/(s + 2), 2/(s + 3)),
  // ||T|| = max(1/2, 2/3); W1 = (s + 10)/(s + 1) / 10 has its largest value 1 at DC.
  const lti::StateSpace G = lti::append(first_order(1, 1), first_order(2, 1));
  const lti::StateSpace K = lti::StateSpace::gain(Matrix::Identity(2, 2));
  const lti::StateSpace W1(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 1),
                           Matrix::Constant(1, 1, 0.9), Matrix::Constant(1, 1, 0.1));
  const ClosedLoopCost out =
      closed_loop_cost(G, K, W1, w, r, UncertaintyForm::kOutputMultiplicative);
  EXPECT_EQ(out.transfer, "G K (I + G K)^-1");
  EXPECT_TRUE(out.closed_loop_stable);
  EXPECT_NEAR(out.raw_peak, 2.0 / std::abs(Complex(3, 0.01)), 1e-12);
  EXPECT_NEAR(out.fit_hinf, 2.0 / 3.0, 1e-8);  // |W1 T_22| peaks at DC: 1 * 2/3
  EXPECT_NEAR(out.fit_peak_frequency, 0.0, 1e-6);
}

TEST(ClosedLoopCost, UnstableLoopAndBadInput) {
  // G = 1/(s + 1), K = -2 (negative feedback): closed-loop pole +1.
  const Vector w = log_grid(0.1, 10.0, 20);
  const Vector r = Vector::Ones(20);
  const ClosedLoopCost c =
      closed_loop_cost(first_order(1, 1), gain(-2), gain(1), w, r, UncertaintyForm::kAdditive);
  EXPECT_FALSE(c.closed_loop_stable);
  EXPECT_EQ(c.fit_hinf, std::numeric_limits<double>::infinity());
  EXPECT_NE(c.message.find("unstable (max Re lambda = 1"), std::string::npos) << c.message;
  // K S = -2 (s + 1)/(s - 1), |K S| = 2 at every w: the raw level is still reported.
  EXPECT_NEAR(c.raw_peak, 2.0, 1e-12);

  const auto message = [&](const lti::StateSpace& G, const lti::StateSpace& K,
                           const lti::StateSpace& W) {
    try {
      closed_loop_cost(G, K, W, w, r, UncertaintyForm::kAdditive);
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("no InvalidInput");
  };
  EXPECT_NE(message(first_order(1, 1), lti::StateSpace::gain(Matrix::Ones(2, 1)), gain(1))
                .find("controller: expected 1 x 1 (inputs = the nominal's outputs), got 2 x 1"),
            std::string::npos);
  EXPECT_NE(message(first_order(1, 1), gain(1), lti::StateSpace::gain(Matrix::Ones(1, 2)))
                .find("W1: expected a SISO weight"),
            std::string::npos);
  EXPECT_NE(message(first_order(1, 1), lti::StateSpace::gain(Matrix::Ones(1, 1), 0.01), gain(1))
                .find("controller: expected a continuous-time system"),
            std::string::npos);
}

}  // namespace
}  // namespace kestrel::weights
