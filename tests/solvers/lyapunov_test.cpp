#include "kestrel/solvers/lyapunov.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "test_support.hpp"

#ifdef KESTREL_HAVE_SLICOT
#include "kestrel/reference/slicot.hpp"
#endif

namespace kestrel::solvers {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// A Schur-stable matrix from a Hurwitz one by the Cayley transform (I - Ac)^-1 (I + Ac).
Matrix random_schur_stable(Index n, std::uint64_t seed) {
  const Matrix Ac = testing::random_stable_matrix(n, seed, 0.1, 3.0);
  const Matrix I = Matrix::Identity(n, n);
  return (I - Ac).partialPivLu().solve(I + Ac);
}

Matrix random_psd(Index n, Index rank, std::uint64_t seed) {
  const Matrix G = testing::random_matrix(n, rank, seed);
  return G * G.transpose();
}

// Backward-error level of a Bartels-Stewart solve (Higham, ASNA 16.2): c n eps with c = 10.
double residual_tolerance(Index n) { return 10.0 * double(n) * kEps; }

TEST(ContinuousLyapunov, ScalarClosedForm) {
  const Matrix A = Matrix::Constant(1, 1, -2.5), Q = Matrix::Constant(1, 1, 3.0);
  const LyapunovResult r = solve_continuous_lyapunov(A, Q);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NEAR(r.X(0, 0), 3.0 / 5.0, 4 * kEps);       // x = -q / (2a)
  EXPECT_NEAR(r.sep_estimate, 5.0, 8 * kEps * 5.0);  // sep = |2a|
}

TEST(ContinuousLyapunov, DiagonalClosedFormBothForms) {
  Matrix A = Matrix::Zero(2, 2);
  A.diagonal() << -1.0, -3.0;
  Matrix Q(2, 2);
  Q << 2.0, 1.0, 1.0, 4.0;
  for (LyapunovForm form : {LyapunovForm::standard, LyapunovForm::transposed}) {
    const LyapunovResult r = solve_continuous_lyapunov(A, Q, {form});
    ASSERT_TRUE(r.ok()) << r.message;
    for (Index i = 0; i < 2; ++i)
      for (Index j = 0; j < 2; ++j)  // x_ij = -q_ij / (a_i + a_j)
        EXPECT_NEAR(r.X(i, j), -Q(i, j) / (A(i, i) + A(j, j)), 8 * kEps);
  }
}

TEST(DiscreteLyapunov, ScalarAndDiagonalClosedForm) {
  const LyapunovResult s =
      solve_discrete_lyapunov(Matrix::Constant(1, 1, 0.6), Matrix::Constant(1, 1, 2.0));
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_NEAR(s.X(0, 0), 2.0 / (1.0 - 0.36), 8 * kEps * 3.2);  // x = q / (1 - a^2)
  Matrix A = Matrix::Zero(3, 3);
  A.diagonal() << 0.5, -0.9, 0.1;
  const Matrix Q = random_psd(3, 3, 4);
  for (LyapunovForm form : {LyapunovForm::standard, LyapunovForm::transposed}) {
    const LyapunovResult r = solve_discrete_lyapunov(A, Q, {form});
    ASSERT_TRUE(r.ok()) << r.message;
    for (Index i = 0; i < 3; ++i)
      for (Index j = 0; j < 3; ++j)  // x_ij = q_ij / (1 - a_i a_j); 1 / (1 - 0.81) ~ 5
        EXPECT_NEAR(r.X(i, j), Q(i, j) / (1.0 - A(i, i) * A(j, j)), 64 * kEps * Q.norm());
  }
}

struct RandomCase {
  Index n;
  bool discrete;
  LyapunovForm form;
};

class LyapunovRandom : public ::testing::TestWithParam<RandomCase> {};

TEST_P(LyapunovRandom, ResidualAndForwardErrorOnKnownSolution) {
  const auto [n, discrete, form] = GetParam();
  const std::uint64_t seed = 1000 + 7 * n + (discrete ? 1 : 0);
  const Matrix A = discrete ? random_schur_stable(n, seed) : testing::random_stable_matrix(n, seed);
  const Matrix X_true = random_psd(n, n, seed + 3);
  const Matrix At = form == LyapunovForm::standard ? A : Matrix(A.transpose());
  // Q built so that X_true is the exact solution (up to the rounding of Q itself).
  Matrix Q = discrete ? Matrix(X_true - At * X_true * At.transpose())
                      : Matrix(-(At * X_true + X_true * At.transpose()));
  Q = (0.5 * (Q + Q.transpose())).eval();
  const LyapunovResult r =
      discrete ? solve_discrete_lyapunov(A, Q, {form}) : solve_continuous_lyapunov(A, Q, {form});
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LT(r.relative_residual, residual_tolerance(n));
  EXPECT_EQ((r.X - r.X.transpose()).norm(), 0.0);
  // ||X - X_true|| <= ||Omega^-1|| ||R||: R at backward-error level, sep from the estimate
  // (a 1-norm estimate on n^2-vectors, within a factor n of the Frobenius-norm sep).
  const double norm_a = A.norm();
  const double op_norm = discrete ? norm_a * norm_a + 1 : 2 * norm_a;
  const double backward = residual_tolerance(n) * (op_norm * X_true.norm() + Q.norm());
  EXPECT_LT((r.X - X_true).norm(), double(n) * backward / r.sep_estimate) << "rcond " << r.rcond;
}

std::vector<RandomCase> random_cases() {
  std::vector<RandomCase> cases;
  // 65, 129 and 200 take the recursive triangular solve (leaves of order <= 64), with splits
  // next to 2 x 2 blocks of complex pairs.
  for (Index n : {1, 2, 3, 4, 9, 25, 60, 65, 120, 129, 200})
    for (bool discrete : {false, true})
      for (LyapunovForm form : {LyapunovForm::standard, LyapunovForm::transposed})
        cases.push_back({n, discrete, form});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Sizes, LyapunovRandom, ::testing::ValuesIn(random_cases()),
                         [](const ::testing::TestParamInfo<RandomCase>& info) {
                           return std::string(info.param.discrete ? "discrete" : "continuous") +
                                  (info.param.form == LyapunovForm::standard ? "_standard_n"
                                                                             : "_transposed_n") +
                                  std::to_string(info.param.n);
                         });

TEST(DiscreteLyapunov, CayleyTransformMatchesContinuous) {
  // With M = (I - A)^-1 and Ad = M (I + A): Ad X Ad' - X = 2 M (A X + X A') M', so the
  // continuous solution for Q solves the discrete equation for Qd = 2 M Q M'.
  const Index n = 40;
  const Matrix A = testing::random_stable_matrix(n, 77, 0.1, 3.0);
  const Matrix M = (Matrix::Identity(n, n) - A).inverse();
  const Matrix Ad = M * (Matrix::Identity(n, n) + A);
  const Matrix Q = random_psd(n, 3, 78);
  Matrix Qd = 2.0 * M * Q * M.transpose();
  Qd = (0.5 * (Qd + Qd.transpose())).eval();
  const LyapunovResult c = solve_continuous_lyapunov(A, Q);
  const LyapunovResult d = solve_discrete_lyapunov(Ad, Qd);
  ASSERT_TRUE(c.ok()) << c.message;
  ASSERT_TRUE(d.ok()) << d.message;
  // Both within n eps / rcond of the exact X (forming M, Ad, Qd adds cond(I - A) eps).
  const double cond_m = (Matrix::Identity(n, n) - A).norm() * M.norm();
  const double bound = 10 * n * kEps * (1 / c.rcond + 1 / d.rcond + cond_m);
  EXPECT_LT(testing::relative_difference(d.X, c.X), bound);
}

TEST(ContinuousLyapunov, SingularPairIsReported) {
  Matrix A = Matrix::Zero(3, 3);
  A.diagonal() << -2.0, 1.0, -1.0;  // lambda_2 + lambda_3 = 0
  const LyapunovResult r = solve_continuous_lyapunov(A, Matrix::Identity(3, 3));
  EXPECT_EQ(r.status, Status::singular);
  EXPECT_NE(r.message.find("lambda_i + lambda_j"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("1+0i"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("-1+0i"), std::string::npos) << r.message;
  EXPECT_TRUE(r.X.allFinite());
  // An imaginary-axis pair +-i: lambda + conj(lambda) = 0.
  Matrix R(2, 2);
  R << 0.0, 1.0, -1.0, 0.0;
  EXPECT_EQ(solve_continuous_lyapunov(R, Matrix::Identity(2, 2)).status, Status::singular);
}

// Order 100 (past the recursive solve's leaves) with the pair 1, -1 among stable eigenvalues:
// the singular block makes the whole equation fall back to one dtrsyl3, which perturbs it.
TEST(ContinuousLyapunov, SingularPairInALargeEquationIsReported) {
  const Index n = 100;
  Matrix A = testing::random_stable_matrix(n, 4242);
  A.row(n - 1).setZero();
  A.col(n - 1).setZero();
  A(n - 1, n - 1) = 1.0;
  A.row(0).setZero();
  A.col(0).setZero();
  A(0, 0) = -1.0;
  const LyapunovResult r = solve_continuous_lyapunov(A, Matrix::Identity(n, n));
  EXPECT_EQ(r.status, Status::singular) << r.message;
  EXPECT_NE(r.message.find("lambda_i + lambda_j"), std::string::npos) << r.message;
  EXPECT_TRUE(r.X.allFinite());
}

TEST(ContinuousLyapunov, NearlySingularIsIllConditioned) {
  Matrix A = Matrix::Zero(2, 2);
  A.diagonal() << -1.0, 1.0 + 1e-13;
  const LyapunovResult r = solve_continuous_lyapunov(A, Matrix::Identity(2, 2));
  EXPECT_EQ(r.status, Status::ill_conditioned) << r.message;
  EXPECT_LT(r.rcond, 1e-12);
}

TEST(DiscreteLyapunov, ReciprocalPairIsSingular) {
  Matrix A = Matrix::Zero(2, 2);
  A.diagonal() << 2.0, 0.5;  // lambda_1 lambda_2 = 1
  const LyapunovResult r = solve_discrete_lyapunov(A, Matrix::Identity(2, 2));
  EXPECT_EQ(r.status, Status::singular);
  EXPECT_NE(r.message.find("lambda_i lambda_j - 1"), std::string::npos) << r.message;
  // A unit-circle eigenvalue pairs with itself: lambda^2 = 1.
  EXPECT_EQ(solve_discrete_lyapunov(-Matrix::Identity(1, 1), Matrix::Identity(1, 1)).status,
            Status::singular);
}

TEST(Lyapunov, EmptyAndBadInput) {
  EXPECT_TRUE(solve_continuous_lyapunov(Matrix(0, 0), Matrix(0, 0)).ok());
  EXPECT_TRUE(solve_discrete_lyapunov_factor(Matrix(0, 0), Matrix(0, 2)).ok());
  try {
    solve_continuous_lyapunov(-Matrix::Identity(2, 2), Matrix::Identity(3, 3));
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "Q: expected 2 x 2, got 3 x 3");
  }
  Matrix Q = Matrix::Identity(2, 2);
  Q(0, 1) = 1.0;
  EXPECT_THROW(solve_discrete_lyapunov(0.5 * Matrix::Identity(2, 2), Q), InvalidInput);
  Matrix A = -Matrix::Identity(2, 2);
  A(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(solve_continuous_lyapunov(A, Matrix::Identity(2, 2)), InvalidInput);
  EXPECT_THROW(solve_continuous_lyapunov_factor(-Matrix::Identity(2, 2), Matrix::Ones(3, 1)),
               InvalidInput);
  EXPECT_THROW(solve_continuous_lyapunov_factor(-Matrix::Identity(2, 2), Matrix::Ones(2, 1),
                                                LyapunovForm::transposed),
               InvalidInput);
}

TEST(LyapunovSolver, ReusesTheSchurFormForManyRightHandSides) {
  for (bool discrete : {false, true}) {
    const Index n = 50;
    const Matrix A = discrete ? random_schur_stable(n, 61) : testing::random_stable_matrix(n, 61);
    const LyapunovSolver solver(A, discrete);
    EXPECT_EQ(solver.eigenvalues().size(), n);
    const Matrix Q1 = random_psd(n, 2, 62), Q2 = random_psd(n, n, 63);
    for (LyapunovForm form : {LyapunovForm::standard, LyapunovForm::transposed}) {
      const LyapunovResult r1 = solver.solve(Q1, {form}), r2 = solver.solve(Q2, {form});
      const LyapunovResult r12 = solver.solve(Q1 + Q2, {form});
      ASSERT_TRUE(r1.ok() && r2.ok() && r12.ok()) << r1.message;
      // Same arithmetic as the free function: identical bits.
      const LyapunovResult once = discrete ? solve_discrete_lyapunov(A, Q1, {form})
                                           : solve_continuous_lyapunov(A, Q1, {form});
      EXPECT_EQ(r1.X, once.X);
      // Linearity X(Q1 + Q2) = X(Q1) + X(Q2), to the forward error ~ n eps / rcond.
      EXPECT_LT(testing::relative_difference(r1.X + r2.X, r12.X), 20 * n * kEps / r12.rcond);
    }
  }
  EXPECT_THROW(LyapunovSolver(Matrix::Ones(2, 3), false), InvalidInput);
  EXPECT_THROW(LyapunovSolver(-Matrix::Identity(2, 2), false).solve(Matrix::Identity(3, 3)),
               InvalidInput);
}

// ---- Hammarling -------------------------------------------------------------------------

struct FactorCase {
  Index n, m;
  bool discrete;
  LyapunovForm form;
};

class LyapunovFactorRandom : public ::testing::TestWithParam<FactorCase> {};

TEST_P(LyapunovFactorRandom, FactorMatchesBartelsStewartAndCholesky) {
  const auto [n, m, discrete, form] = GetParam();
  const std::uint64_t seed = 5000 + 13 * n + m + (discrete ? 1 : 0);
  const Matrix A = discrete ? random_schur_stable(n, seed) : testing::random_stable_matrix(n, seed);
  const bool standard = form == LyapunovForm::standard;
  const Matrix B =
      standard ? testing::random_matrix(n, m, seed + 1) : testing::random_matrix(m, n, seed + 1);
  const Matrix Q = standard ? Matrix(B * B.transpose()) : Matrix(B.transpose() * B);
  const LyapunovFactorResult f = discrete ? solve_discrete_lyapunov_factor(A, B, form)
                                          : solve_continuous_lyapunov_factor(A, B, form);
  ASSERT_TRUE(f.ok()) << f.message;
  const Matrix& R = f.R;
  EXPECT_EQ(R.triangularView<Eigen::StrictlyLower>().toDenseMatrix().norm(), 0.0);
  EXPECT_GE(R.diagonal().minCoeff(), 0.0);
  EXPECT_LT(f.relative_residual, residual_tolerance(n));

  const LyapunovResult x =
      discrete ? solve_discrete_lyapunov(A, Q, {form}) : solve_continuous_lyapunov(A, Q, {form});
  ASSERT_TRUE(x.ok()) << x.message;
  // Two backward-stable solutions of one equation: both within ~ n eps / rcond of X.
  const Matrix X = R.transpose() * R;
  EXPECT_LT(testing::relative_difference(X, x.X), 20 * n * kEps / x.rcond);
  if (m >= n) {
    // X positive definite: R is its Cholesky factor, unique with a positive diagonal. The
    // factor's relative perturbation is at most ~ cond(X) times that of X (Sun 1991).
    const Eigen::LLT<Matrix> llt(x.X);
    ASSERT_EQ(llt.info(), Eigen::Success);
    const Eigen::JacobiSVD<Matrix> svd(x.X);
    const double cond_x = svd.singularValues()(0) / svd.singularValues()(n - 1);
    EXPECT_LT(testing::relative_difference(R, llt.matrixU()), 20 * n * kEps * cond_x / x.rcond);
  }
}

std::vector<FactorCase> factor_cases() {
  std::vector<FactorCase> cases;
  for (auto [n, m] : std::vector<std::pair<Index, Index>>{
           {1, 1}, {2, 1}, {3, 5}, {8, 2}, {30, 30}, {80, 3}, {200, 4}})
    for (bool discrete : {false, true})
      for (LyapunovForm form : {LyapunovForm::standard, LyapunovForm::transposed})
        cases.push_back({n, m, discrete, form});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Sizes, LyapunovFactorRandom, ::testing::ValuesIn(factor_cases()),
                         [](const ::testing::TestParamInfo<FactorCase>& info) {
                           return std::string(info.param.discrete ? "discrete" : "continuous") +
                                  (info.param.form == LyapunovForm::standard ? "_standard_n"
                                                                             : "_transposed_n") +
                                  std::to_string(info.param.n) + "_m" +
                                  std::to_string(info.param.m);
                         });

TEST(LyapunovFactor, RankDeficientRightHandSideClosedForm) {
  // A = diag(-1, -2, -3), B = e3: X = diag(0, 0, 1/6); the first two Hammarling steps
  // meet rho = 0.
  Matrix A = Matrix::Zero(3, 3);
  A.diagonal() << -1.0, -2.0, -3.0;
  const Matrix B = Vector::Unit(3, 2);
  const LyapunovFactorResult f = solve_continuous_lyapunov_factor(A, B);
  ASSERT_TRUE(f.ok()) << f.message;
  Matrix expected = Matrix::Zero(3, 3);
  expected(2, 2) = 1.0 / 6.0;
  EXPECT_LT((f.R.transpose() * f.R - expected).norm(), 8 * kEps);
  // Discrete: A = diag(0.5, 0.2, -0.8), X = diag(0, 0, 1 / (1 - 0.64)).
  A.diagonal() << 0.5, 0.2, -0.8;
  const LyapunovFactorResult d = solve_discrete_lyapunov_factor(A, B);
  ASSERT_TRUE(d.ok()) << d.message;
  expected(2, 2) = 1.0 / 0.36;
  EXPECT_LT((d.R.transpose() * d.R - expected).norm(), 16 * kEps * expected.norm());
}

// B = 1e160: X = B B' / 2 overflows a double, its factor R = B / sqrt(2) does not. The
// residual is evaluated on scaled R and B, so it certifies instead of coming back NaN.
TEST(LyapunovFactor, FactorOfAnUnrepresentableSolutionIsCertified) {
  Matrix A = Matrix::Zero(2, 2);
  A.diagonal() << -1.0, -4.0;
  const Matrix B = 1e160 * Matrix::Ones(2, 1);
  const LyapunovFactorResult f = solve_continuous_lyapunov_factor(A, B);
  ASSERT_TRUE(f.ok()) << f.message;
  EXPECT_LE(f.relative_residual, 1e-14);
  // X11 = b^2 / 2: R(0, 0) = b / sqrt(2) (R upper triangular, X = R'R).
  EXPECT_NEAR(f.R(0, 0) / 1e160, 1.0 / std::sqrt(2.0), 1e-14);
}

TEST(LyapunovFactor, UnstableAIsReportedNamingTheEigenvalue) {
  Matrix A = Matrix::Zero(2, 2);
  A.diagonal() << -1.0, 0.5;
  const LyapunovFactorResult f = solve_continuous_lyapunov_factor(A, Matrix::Ones(2, 1));
  EXPECT_EQ(f.status, Status::unstable);
  EXPECT_NE(f.message.find("0.5+0i"), std::string::npos) << f.message;
  A.diagonal() << 0.3, -1.5;
  const LyapunovFactorResult d = solve_discrete_lyapunov_factor(A, Matrix::Ones(2, 1));
  EXPECT_EQ(d.status, Status::unstable);
  EXPECT_NE(d.message.find("-1.5+0i"), std::string::npos) << d.message;
}

#ifdef KESTREL_HAVE_SLICOT
TEST(LyapunovOracle, MatchesSlicotSb03md) {
  for (bool discrete : {false, true}) {
    for (LyapunovForm form : {LyapunovForm::standard, LyapunovForm::transposed}) {
      for (int n : {5, 40, 150}) {
        const std::uint64_t seed = 9000 + n + (discrete ? 1 : 0);
        const Matrix A =
            discrete ? random_schur_stable(n, seed) : testing::random_stable_matrix(n, seed);
        const Matrix Q = random_psd(n, 2, seed + 1);
        const LyapunovResult r = discrete ? solve_discrete_lyapunov(A, Q, {form})
                                          : solve_continuous_lyapunov(A, Q, {form});
        ASSERT_TRUE(r.ok()) << r.message;
        // SB03MD with TRANA = 'N' solves A' X + X A = scale C: our transposed form.
        Matrix a = A, u(n, n), c = -Q;
        double scale = 0, sep = 0, ferr = 0;
        Vector wr(n), wi(n);
        std::vector<int> iwork(std::size_t(n * n) + 1);
        const int ldwork = 2 * n * n + 3 * n + 16;
        Vector dwork(ldwork);
        int info = 0;
        const char dico = discrete ? 'D' : 'C';
        const char trana = form == LyapunovForm::transposed ? 'N' : 'T';
        sb03md_(&dico, "X", "N", &trana, &n, a.data(), &n, u.data(), &n, c.data(), &n, &scale, &sep,
                &ferr, wr.data(), wi.data(), iwork.data(), dwork.data(), &ldwork, &info, 1, 1, 1,
                1);
        ASSERT_EQ(info, 0);
        const Matrix X_slicot = c / scale;
        EXPECT_LT(testing::relative_difference(r.X, X_slicot), 20 * n * kEps / r.rcond)
            << (discrete ? "discrete" : "continuous") << " n = " << n;
      }
    }
  }
}
#endif

}  // namespace
}  // namespace kestrel::solvers
