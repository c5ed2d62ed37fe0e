#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/hinf_norm.hpp"
#include "kestrel/lti/hinf_synthesis.hpp"
#include "test_support.hpp"

namespace kestrel::lti {
namespace {

using kestrel::testing::random_matrix;
using kestrel::testing::random_stable_matrix;

// x' = a x + b1 w + b2 u, z = [c x; d u].
StateFeedbackPlant scalar_plant(double a, double b1, double b2, double c, double d) {
  StateFeedbackPlant plant;
  plant.A = Matrix::Constant(1, 1, a);
  plant.B1 = Matrix::Constant(1, 1, b1);
  plant.B2 = Matrix::Constant(1, 1, b2);
  plant.C1 = Matrix(2, 1);
  plant.C1 << c, 0.0;
  plant.D12 = Matrix(2, 1);
  plant.D12 << 0.0, d;
  return plant;
}

// n states, z = [C; 0] x + [0; I] u: the classical regular problem.
StateFeedbackPlant random_plant(Index n, Index nw, Index nu, std::uint64_t seed) {
  StateFeedbackPlant plant;
  plant.A = random_matrix(n, n, seed);  // generally unstable
  plant.B1 = random_matrix(n, nw, seed + 1);
  plant.B2 = random_matrix(n, nu, seed + 2);
  const Index ny = 2;
  plant.C1 = Matrix::Zero(ny + nu, n);
  plant.C1.topRows(ny) = random_matrix(ny, n, seed + 3);
  plant.D12 = Matrix::Zero(ny + nu, nu);
  plant.D12.bottomRows(nu).setIdentity();
  return plant;
}

double closed_loop_norm(const StateFeedbackPlant& plant, const Matrix& K) {
  const Matrix D11 = plant.D11.size() ? plant.D11 : Matrix::Zero(plant.C1.rows(), plant.B1.cols());
  const StateSpace loop(plant.A + plant.B2 * K, plant.B1, plant.C1 + plant.D12 * K, D11);
  const HinfNormResult norm = hinf_norm(loop);
  EXPECT_EQ(norm.status, HinfNormStatus::ok) << norm.message;
  return norm.norm;
}

TEST(HinfStateFeedback, StableScalarPlantHasClosedFormOptimum) {
  // gamma_opt^2 = min_k b1^2 (c^2 + d^2 k^2) / (a + b2 k)^2 = b1^2 c^2 d^2 / (a^2 d^2 + b2^2 c^2).
  const double a = -2.0, b1 = 1.5, b2 = 0.7, c = 3.0, d = 0.4;
  const double exact = b1 * c * d / std::sqrt(a * a * d * d + b2 * b2 * c * c);
  const StateFeedbackResult result = hinf_state_feedback(scalar_plant(a, b1, b2, c, d));
  ASSERT_TRUE(result.ok()) << result.message;
  EXPECT_NEAR(result.gamma_opt / exact, 1.0, 2e-6);
  EXPECT_GE(result.gamma_opt, exact * (1.0 - 1e-12));  // the feasible end of the bracket
  EXPECT_LT(result.closed_loop_max_real_pole, 0.0);
  EXPECT_LE(result.closed_loop_hinf, result.gamma * (1.0 + 1e-8));
  // The optimal static gain is k* = b2 c^2 / (d^2 a); the design approaches it.
  EXPECT_NEAR(result.K(0, 0), b2 * c * c / (d * d * a), 1e-2 * std::abs(b2 * c * c / (d * d * a)));
  for (const AssumptionCheck& check : result.assumptions) EXPECT_TRUE(check.holds) << check.name;
}

TEST(HinfStateFeedback, UnstableScalarPlantApproachesTheHighGainLimit) {
  // For a > 0 the infimum b1 d / b2 is reached only as k -> -inf (X blows up).
  const double a = 1.0, b1 = 1.0, b2 = 2.0, c = 1.0, d = 0.5;
  const StateFeedbackResult result = hinf_state_feedback(scalar_plant(a, b1, b2, c, d));
  ASSERT_TRUE(result.ok()) << result.message;
  EXPECT_NEAR(result.gamma_opt / (b1 * d / b2), 1.0, 2e-6);
  // Just below the infimum the test fails on X (negative), not on rounding.
  const GammaTest below = hinf_state_feedback_test(scalar_plant(a, b1, b2, c, d),
                                                   0.999 * b1 * d / b2, {}, nullptr, nullptr);
  EXPECT_FALSE(below.feasible);
  EXPECT_EQ(below.failed_test, "x_not_psd") << below.detail;
}

TEST(HinfStateFeedback, RandomPlantsMeetTheBoundAndAreTightAtTheOptimum) {
  for (std::uint64_t seed = 10; seed < 16; ++seed) {
    const StateFeedbackPlant plant = random_plant(6, 2, 2, seed);
    HinfSynthesisOptions options;
    options.suboptimality = 0.05;
    const StateFeedbackResult result = hinf_state_feedback(plant, options);
    ASSERT_TRUE(result.ok()) << "seed " << seed << ": " << result.message;
    EXPECT_NEAR(result.gamma / result.gamma_opt, 1.05, 1e-12);
    // Independent check of the gain on the original data.
    EXPECT_LE(closed_loop_norm(plant, result.K), result.gamma * (1.0 + 1e-8));
    EXPECT_TRUE(is_stable(StateSpace(plant.A + plant.B2 * result.K, plant.B1, plant.C1,
                                     Matrix::Zero(plant.C1.rows(), 2))));
    // gamma_opt is tight: a little below it no state feedback exists, and the closed-loop norm
    // of any feasible gain is >= gamma_opt, in particular the one at 1.05 gamma_opt.
    Matrix K;
    const GammaTest below =
        hinf_state_feedback_test(plant, result.gamma_opt * (1.0 - 1e-4), {}, &K, nullptr);
    EXPECT_FALSE(below.feasible) << "seed " << seed;
    EXPECT_GE(closed_loop_norm(plant, result.K), result.gamma_opt * (1.0 - 1e-6));
    EXPECT_GT(result.riccati.closed_loop_margin, 0.0);
    EXPECT_LT(result.riccati.relative_residual, 1e-10);
  }
}

TEST(HinfStateFeedback, CrossTermEliminationGivesTheSameOptimum) {
  // z = C1 x + D12 u with D12'C1 != 0. u = u' - (D12'D12)^-1 D12'C1 x turns it into the plant
  // (A - B2 R^-1 D12'C1, (I - D12 D12^+) C1) without cross term: same gamma_opt.
  StateFeedbackPlant plant;
  plant.A = random_matrix(5, 5, 41);
  plant.B1 = random_matrix(5, 2, 42);
  plant.B2 = random_matrix(5, 2, 43);
  plant.C1 = random_matrix(4, 5, 44);
  plant.D12 = random_matrix(4, 2, 45);
  const Matrix R = plant.D12.transpose() * plant.D12;
  StateFeedbackPlant shifted = plant;
  shifted.A = plant.A - plant.B2 * R.ldlt().solve(plant.D12.transpose() * plant.C1);
  shifted.C1 = plant.C1 - plant.D12 * R.ldlt().solve(plant.D12.transpose() * plant.C1);
  const StateFeedbackResult direct = hinf_state_feedback(plant);
  const StateFeedbackResult reference = hinf_state_feedback(shifted);
  ASSERT_TRUE(direct.ok()) << direct.message;
  ASSERT_TRUE(reference.ok()) << reference.message;
  EXPECT_NEAR(direct.gamma_opt / reference.gamma_opt, 1.0, 3e-6);
}

TEST(HinfStateFeedback, InputScalingDoesNotChangeTheOptimumOrTheLoop) {
  // R = D12'D12 ~ 1e-14 (the dual-stage plant's situation): the same problem in other units.
  const StateFeedbackPlant plant = random_plant(5, 1, 2, 77);
  StateFeedbackPlant scaled = plant;
  const double s = 1e-7;
  scaled.D12 *= s;
  scaled.B2 *= s;
  HinfSynthesisOptions options;
  options.suboptimality = 0.5;
  const StateFeedbackResult a = hinf_state_feedback(plant, options);
  const StateFeedbackResult b = hinf_state_feedback(scaled, options);
  ASSERT_TRUE(a.ok()) << a.message;
  ASSERT_TRUE(b.ok()) << b.message;
  EXPECT_NEAR(b.gamma_opt / a.gamma_opt, 1.0, 3e-6);
  EXPECT_LT((b.K * s - a.K).norm(), 1e-6 * a.K.norm());
}

TEST(HinfStateFeedback, FeedthroughBoundIsTheLowerEnd) {
  // z = [x + 0.8 w; u]: no gain removes the direct term, gamma_opt > 0.8.
  StateFeedbackPlant plant = scalar_plant(-1.0, 1.0, 1.0, 1.0, 1.0);
  plant.D11 = Matrix(2, 1);
  plant.D11 << 0.8, 0.0;
  const StateFeedbackResult result = hinf_state_feedback(plant);
  ASSERT_TRUE(result.ok()) << result.message;
  EXPECT_GT(result.gamma_opt, 0.8);
  EXPECT_LE(result.closed_loop_hinf, result.gamma * (1.0 + 1e-8));
  const GammaTest at_bound = hinf_state_feedback_test(plant, 0.8, {}, nullptr, nullptr);
  EXPECT_EQ(at_bound.failed_test, "feedthrough_bound");
}

TEST(HinfStateFeedback, NamesTheFailedAssumption) {
  {  // D12 rank deficient: the second control is not penalized.
    StateFeedbackPlant plant = random_plant(3, 1, 2, 5);
    plant.D12.col(1).setZero();
    const StateFeedbackResult result = hinf_state_feedback(plant);
    EXPECT_EQ(result.status, HinfSynthesisStatus::assumption_failed);
    EXPECT_NE(result.message.find("D12 full column rank"), std::string::npos) << result.message;
    EXPECT_TRUE(result.log.empty());
  }
  {  // An unstable mode the control cannot reach.
    StateFeedbackPlant plant = scalar_plant(-1.0, 1.0, 1.0, 1.0, 1.0);
    plant.A = Matrix::Zero(2, 2);
    plant.A << -1.0, 0.0, 0.0, 0.5;
    plant.B1 = Matrix::Ones(2, 1);
    plant.B2 = Matrix(2, 1);
    plant.B2 << 1.0, 0.0;
    plant.C1 = Matrix(2, 2);
    plant.C1 << 1.0, 1.0, 0.0, 0.0;
    const StateFeedbackResult result = hinf_state_feedback(plant);
    EXPECT_EQ(result.status, HinfSynthesisStatus::assumption_failed);
    EXPECT_NE(result.message.find("(A, B2) stabilizable"), std::string::npos) << result.message;
    EXPECT_NE(result.message.find("0.5"), std::string::npos) << result.message;
  }
  {  // An oscillator z cannot see: zeros at +-j of [A - sI, B2; C1, D12].
    StateFeedbackPlant plant;
    plant.A = Matrix(2, 2);
    plant.A << 0.0, 1.0, -1.0, 0.0;
    plant.B1 = Matrix::Ones(2, 1);
    plant.B2 = Matrix(2, 1);
    plant.B2 << 0.0, 1.0;
    plant.C1 = Matrix::Zero(2, 2);
    plant.D12 = Matrix(2, 1);
    plant.D12 << 0.0, 1.0;
    const StateFeedbackResult result = hinf_state_feedback(plant);
    EXPECT_EQ(result.status, HinfSynthesisStatus::assumption_failed);
    EXPECT_NE(result.message.find("(w = 1 rad/s)"), std::string::npos) << result.message;
  }
}

TEST(HinfStateFeedback, GammaMaxBelowTheOptimumIsInfeasibleAtOnce) {
  const StateFeedbackPlant plant = scalar_plant(-2.0, 1.5, 0.7, 3.0, 0.4);
  HinfSynthesisOptions options;
  options.gamma_max = 0.1;  // gamma_opt = 0.36
  const StateFeedbackResult result = hinf_state_feedback(plant, options);
  EXPECT_EQ(result.status, HinfSynthesisStatus::infeasible);
  EXPECT_EQ(result.log.size(), 1u);
  EXPECT_NE(result.message.find("gamma_max = 0.1 is not achievable"), std::string::npos)
      << result.message;
}

TEST(HinfStateFeedback, FixedGammaDesignsWithoutBisection) {
  const StateFeedbackPlant plant = scalar_plant(-2.0, 1.5, 0.7, 3.0, 0.4);
  HinfSynthesisOptions options;
  options.fixed_gamma = 1.0;
  const StateFeedbackResult result = hinf_state_feedback(plant, options);
  ASSERT_TRUE(result.ok()) << result.message;
  EXPECT_EQ(result.log.size(), 1u);
  EXPECT_TRUE(std::isnan(result.gamma_opt));
  EXPECT_LE(result.closed_loop_hinf, 1.0);
}

TEST(HinfStateFeedback, RejectsBadInput) {
  StateFeedbackPlant plant = scalar_plant(-2.0, 1.5, 0.7, 3.0, 0.4);
  plant.A(0, 0) = std::numeric_limits<double>::quiet_NaN();
  StateFeedbackResult result = hinf_state_feedback(plant);
  EXPECT_EQ(result.status, HinfSynthesisStatus::invalid_input);
  EXPECT_NE(result.message.find("A"), std::string::npos) << result.message;

  plant = scalar_plant(-2.0, 1.5, 0.7, 3.0, 0.4);
  plant.D12 = Matrix::Ones(3, 1);
  result = hinf_state_feedback(plant);
  EXPECT_EQ(result.status, HinfSynthesisStatus::invalid_input);
  EXPECT_NE(result.message.find("D12"), std::string::npos) << result.message;

  HinfSynthesisOptions options;
  options.relative_tolerance = 0.0;
  result = hinf_state_feedback(scalar_plant(-2.0, 1.5, 0.7, 3.0, 0.4), options);
  EXPECT_EQ(result.status, HinfSynthesisStatus::invalid_input);
  EXPECT_NE(result.message.find("relative_tolerance"), std::string::npos) << result.message;
}

}  // namespace
}  // namespace kestrel::lti
