#include "kestrel/lti/gramians.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "test_support.hpp"

namespace kestrel::lti {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

StateSpace random_continuous(Index n, Index m, Index p, std::uint64_t seed) {
  return StateSpace(testing::random_stable_matrix(n, seed, 0.5, 5.0),
                    testing::random_matrix(n, m, seed + 1), testing::random_matrix(p, n, seed + 2),
                    Matrix::Zero(p, m));
}

StateSpace random_discrete(Index n, Index m, Index p, std::uint64_t seed) {
  // Spectral radius 0.85 by scaling a random matrix.
  const Matrix G = testing::random_matrix(n, n, seed);
  const double radius = Eigen::EigenSolver<Matrix>(G, false).eigenvalues().cwiseAbs().maxCoeff();
  return StateSpace(0.85 / radius * G, testing::random_matrix(n, m, seed + 1),
                    testing::random_matrix(p, n, seed + 2), testing::random_matrix(p, m, seed + 3),
                    0.1);
}

TEST(Gramians, FirstOrderClosedForm) {
  // 1/(s + a): Wc = Wo = 1/(2a), Hankel singular value 1/(2a).
  const double a = 1.5;
  const StateSpace sys(Matrix::Constant(1, 1, -a), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                       Matrix::Zero(1, 1));
  for (GramianType type : {GramianType::controllability, GramianType::observability}) {
    const GramianResult g = gramian(sys, type);
    ASSERT_TRUE(g.ok()) << g.message;
    EXPECT_NEAR(g.W(0, 0), 1 / (2 * a), 4 * kEps);
    const GramianFactorResult f = gramian_factor(sys, type);
    ASSERT_TRUE(f.ok()) << f.message;
    EXPECT_NEAR(f.R(0, 0), std::sqrt(1 / (2 * a)), 4 * kEps);
  }
  const HankelSingularValuesResult h = hankel_singular_values(sys);
  ASSERT_TRUE(h.ok()) << h.message;
  EXPECT_NEAR(h.values(0), 1 / (2 * a), 8 * kEps);
  // Discrete 1/(z - a): Wc = Wo = 1/(1 - a^2).
  const StateSpace d(Matrix::Constant(1, 1, 0.6), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                     Matrix::Zero(1, 1), 1.0);
  EXPECT_NEAR(gramian(d, GramianType::controllability).W(0, 0), 1 / 0.64, 8 * kEps);
  EXPECT_NEAR(hankel_singular_values(d).values(0), 1 / 0.64, 16 * kEps);
}

class GramiansRandom : public ::testing::TestWithParam<bool> {};

TEST_P(GramiansRandom, FactorDualityAndHankelIdentities) {
  const bool discrete = GetParam();
  const Index n = 12;
  const StateSpace sys = discrete ? random_discrete(n, 2, 3, 21) : random_continuous(n, 2, 3, 21);
  const GramianResult wc = gramian(sys, GramianType::controllability);
  const GramianResult wo = gramian(sys, GramianType::observability);
  ASSERT_TRUE(wc.ok()) << wc.message;
  ASSERT_TRUE(wo.ok()) << wo.message;
  // Independent backward-stable methods agree to ~ n eps / rcond.
  const double tol_c = 20 * n * kEps / wc.rcond, tol_o = 20 * n * kEps / wo.rcond;
  const GramianFactorResult rc = gramian_factor(sys, GramianType::controllability);
  const GramianFactorResult ro = gramian_factor(sys, GramianType::observability);
  ASSERT_TRUE(rc.ok() && ro.ok());
  EXPECT_LT(testing::relative_difference(rc.R.transpose() * rc.R, wc.W), tol_c);
  EXPECT_LT(testing::relative_difference(ro.R.transpose() * ro.R, wo.W), tol_o);

  // Duality: Wo(A, B, C) = Wc(A', C', B').
  const StateSpace dual(sys.A().transpose(), sys.C().transpose(), sys.B().transpose(),
                        sys.D().transpose(), sys.sample_time());
  EXPECT_LT(testing::relative_difference(gramian(dual, GramianType::controllability).W, wo.W),
            tol_o);

  // Hankel singular values = sqrt(eig(Wc Wo)), and invariant under a change of state basis.
  const HankelSingularValuesResult h = hankel_singular_values(sys);
  ASSERT_TRUE(h.ok()) << h.message;
  Eigen::EigenSolver<Matrix> eig(wc.W * wo.W, false);
  Vector direct = eig.eigenvalues().real().cwiseMax(0.0).cwiseSqrt();
  std::sort(direct.data(), direct.data() + n, std::greater<double>());
  // Eigenvalues of Wc Wo are perturbed absolutely by ~ ||Wc|| ||Wo|| tol; sqrt halves that
  // relative to sigma_1^2, so compare with an absolute tolerance scaled by sigma_1.
  const double sigma1 = h.values(0);
  for (Index i = 0; i < n; ++i)
    EXPECT_NEAR(h.values(i), direct(i), sigma1 * std::sqrt(tol_c + tol_o)) << "i = " << i;

  const Matrix T = Matrix::Identity(n, n) + 0.3 * testing::random_matrix(n, n, 99) / std::sqrt(n);
  const Matrix Ti = T.inverse();
  const StateSpace similar(T * sys.A() * Ti, T * sys.B(), sys.C() * Ti, sys.D(), sys.sample_time());
  const HankelSingularValuesResult hs = hankel_singular_values(similar);
  ASSERT_TRUE(hs.ok()) << hs.message;
  const double cond_t = T.norm() * Ti.norm();
  // sigma_i of Ro Rc' are perturbed by ||Ro|| ||Rc|| x relative factor errors (Weyl).
  const double factor_bound = std::sqrt(wc.W.norm() * wo.W.norm()) * cond_t * (tol_c + tol_o);
  for (Index i = 0; i < n; ++i) EXPECT_NEAR(hs.values(i), h.values(i), factor_bound) << "i = " << i;
}

INSTANTIATE_TEST_SUITE_P(Time, GramiansRandom, ::testing::Bool(),
                         [](const auto& info) { return info.param ? "discrete" : "continuous"; });

TEST(Gramians, UnstableSystemIsReportedNamingThePole) {
  Matrix A = Matrix::Zero(2, 2);
  A.diagonal() << -1.0, 0.5;
  const StateSpace sys(A, Matrix::Ones(2, 1), Matrix::Ones(1, 2), Matrix::Zero(1, 1));
  const GramianResult g = gramian(sys, GramianType::controllability);
  EXPECT_EQ(g.status, Status::unstable);
  EXPECT_NE(g.message.find("unstable: pole 0.5+0i"), std::string::npos) << g.message;
  const GramianFactorResult f = gramian_factor(sys, GramianType::observability);
  EXPECT_EQ(f.status, Status::unstable);
  EXPECT_NE(f.message.find("unstable: pole 0.5+0i"), std::string::npos) << f.message;
  EXPECT_EQ(hankel_singular_values(sys).status, Status::unstable);
  // Discrete: a pole on the unit circle is not stable.
  const StateSpace d(-Matrix::Identity(1, 1), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                     Matrix::Zero(1, 1), 0.5);
  const GramianResult gd = gramian(d, GramianType::controllability);
  EXPECT_EQ(gd.status, Status::unstable);
  EXPECT_NE(gd.message.find("pole -1+0i has |p| >= 1"), std::string::npos) << gd.message;
}

TEST(Gramians, StaticGainHasEmptyGramians) {
  const StateSpace sys = StateSpace::gain(Matrix::Ones(2, 3));
  EXPECT_TRUE(gramian(sys, GramianType::controllability).ok());
  EXPECT_EQ(gramian(sys, GramianType::observability).W.size(), 0);
  EXPECT_EQ(gramian_factor(sys, GramianType::controllability).R.size(), 0);
  const HankelSingularValuesResult h = hankel_singular_values(sys);
  EXPECT_TRUE(h.ok());
  EXPECT_EQ(h.values.size(), 0);
}

TEST(Gramians, BalancedRealizationEqualizesTheGramians) {
  for (const bool discrete : {false, true}) {
    const StateSpace sys = discrete ? random_discrete(5, 2, 3, 41) : random_continuous(5, 2, 3, 41);
    const BalancedRealizationResult b = balanced_realization(sys);
    ASSERT_TRUE(b.ok()) << b.message;
    const HankelSingularValuesResult h = hankel_singular_values(sys);
    EXPECT_LT((b.hankel_singular_values - h.values).norm(), 1e-10 * h.values(0));
    // Both Gramians of the result, solved independently, are diag(sigma).
    const Matrix S = b.hankel_singular_values.asDiagonal();
    EXPECT_LT((gramian(b.system, GramianType::controllability).W - S).norm(), 1e-10 * h.values(0));
    EXPECT_LT((gramian(b.system, GramianType::observability).W - S).norm(), 1e-10 * h.values(0));
    EXPECT_LT(b.gramian_mismatch, 1e-10);
    // A similarity: T T^-1 = I and the transfer function at a test point is unchanged.
    EXPECT_LT((b.T * b.T_inverse - Matrix::Identity(5, 5)).norm(), 1e-10);
    const Complex s = discrete ? std::polar(1.0, 0.7) : Complex(0.3, 1.7);
    const auto transfer = [&](const StateSpace& g) -> ComplexMatrix {
      const ComplexMatrix I = ComplexMatrix::Identity(5, 5);
      return g.C() * (s * I - g.A()).partialPivLu().solve(g.B().cast<Complex>()) + g.D();
    };
    EXPECT_LT((transfer(b.system) - transfer(sys)).norm(), 1e-10 * transfer(sys).norm());
  }
}

TEST(Gramians, BalancedRealizationRefusesNonMinimalAndUnstableModels) {
  // The second state is unobservable: sigma_2 = 0.
  Matrix A = Matrix::Zero(2, 2);
  A.diagonal() << -1.0, -2.0;
  const StateSpace hidden(A, Matrix::Ones(2, 1), (Matrix(1, 2) << 1.0, 0.0).finished(),
                          Matrix::Zero(1, 1));
  const BalancedRealizationResult b = balanced_realization(hidden);
  EXPECT_EQ(b.status, Status::ill_conditioned);
  EXPECT_NE(b.message.find("not minimal"), std::string::npos) << b.message;
  EXPECT_EQ(b.system.A(), hidden.A());  // the input, unchanged
  // Truncation removes it; the response is that of the observable part 1/(s + 1).
  const BalancedRealizationResult t = balanced_realization(hidden, 1e-12);
  ASSERT_TRUE(t.ok()) << t.message;
  EXPECT_EQ(t.truncated, 1);
  ASSERT_EQ(t.system.num_states(), 1);
  EXPECT_NEAR(t.system.A()(0, 0), -1.0, 1e-12);
  EXPECT_NEAR(t.system.C()(0, 0) * t.system.B()(0, 0), 1.0, 1e-12);
  EXPECT_LT(t.truncation_error_bound, 1e-12);
  EXPECT_THROW(balanced_realization(hidden, 1.0), InvalidInput);
  A(1, 1) = 0.5;
  const StateSpace unstable(A, Matrix::Ones(2, 1), Matrix::Ones(1, 2), Matrix::Zero(1, 1));
  EXPECT_EQ(balanced_realization(unstable).status, Status::unstable);
}

}  // namespace
}  // namespace kestrel::lti
