#include "kestrel/solvers/sparse_riccati.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <random>

#include "kestrel/solvers/riccati.hpp"
#include "kestrel/solvers/sparse_pencil.hpp"
#include "test_support.hpp"

namespace kestrel::solvers {
namespace {

using kestrel::testing::random_matrix;
using kestrel::testing::relative_difference;
using ::testing::HasSubstr;

// 1-D heat equation, finite elements on n nodes: stiffness -A = tridiag(-1, 2, -1) * (n+1),
// mass E = tridiag(1, 4, 1) / (6 (n+1)). Symmetric, A negative definite, E positive definite.
SparseRiccatiProblem heat_problem(Index n, Index m, Index p, std::uint64_t seed) {
  SparseRiccatiProblem problem;
  std::vector<Eigen::Triplet<double>> a, e;
  const double h = 1.0 / double(n + 1);
  for (Index i = 0; i < n; ++i) {
    a.emplace_back(i, i, -2.0 / h);
    e.emplace_back(i, i, 4.0 * h / 6.0);
    if (i + 1 < n) {
      a.emplace_back(i, i + 1, 1.0 / h);
      a.emplace_back(i + 1, i, 1.0 / h);
      e.emplace_back(i, i + 1, h / 6.0);
      e.emplace_back(i + 1, i, h / 6.0);
    }
  }
  problem.A.resize(n, n);
  problem.A.setFromTriplets(a.begin(), a.end());
  problem.E.resize(n, n);
  problem.E.setFromTriplets(e.begin(), e.end());
  problem.B = random_matrix(n, m, seed);
  problem.C = random_matrix(p, n, seed + 1);
  return problem;
}

// Nonsymmetric and non-normal: A = -D + (S - S') + T, S random sparse (complex spectrum),
// D diagonal in [1, 10], T a small random upper band; E = I.
SparseRiccatiProblem oscillator_problem(Index n, Index m, Index p, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> decay(1.0, 10.0), value(-5.0, 5.0);
  std::uniform_int_distribution<Index> index(0, n - 1);
  std::vector<Eigen::Triplet<double>> a;
  for (Index i = 0; i < n; ++i) {
    a.emplace_back(i, i, -decay(rng));
    if (i + 2 < n) a.emplace_back(i, i + 2, 0.3 * value(rng));
  }
  for (Index k = 0; k < 3 * n; ++k) {
    const Index i = index(rng), j = index(rng);
    const double v = value(rng);
    a.emplace_back(i, j, v);
    a.emplace_back(j, i, -v);
  }
  SparseRiccatiProblem problem;
  problem.A.resize(n, n);
  problem.A.setFromTriplets(a.begin(), a.end());
  problem.B = random_matrix(n, m, seed + 1);
  problem.C = random_matrix(p, n, seed + 2);
  return problem;
}

// 2-D convection-diffusion on the unit square, N x N interior nodes, centred differences:
// -Laplacian + (c, c) . grad, Dirichlet boundary; nonsymmetric for c != 0, stable.
SparseRiccatiProblem convection_diffusion_problem(Index N, double c, Index m, Index p,
                                                  std::uint64_t seed) {
  const Index n = N * N;
  const double h = 1.0 / double(N + 1), d = 1.0 / (h * h), k = c / (2.0 * h);
  std::vector<Eigen::Triplet<double>> a;
  for (Index i = 0; i < N; ++i)
    for (Index j = 0; j < N; ++j) {
      const Index row = i * N + j;
      a.emplace_back(row, row, -4.0 * d);
      if (i > 0) a.emplace_back(row, row - N, d + k);
      if (i + 1 < N) a.emplace_back(row, row + N, d - k);
      if (j > 0) a.emplace_back(row, row - 1, d + k);
      if (j + 1 < N) a.emplace_back(row, row + 1, d - k);
    }
  SparseRiccatiProblem problem;
  problem.A.resize(n, n);
  problem.A.setFromTriplets(a.begin(), a.end());
  problem.B = random_matrix(n, m, seed);
  problem.C = random_matrix(p, n, seed + 1);
  return problem;
}

RiccatiResult dense_solution(const SparseRiccatiProblem& p) {
  RiccatiProblem d;
  d.A = Matrix(p.A);
  d.B = p.B;
  d.Q = p.C.transpose() * p.C;
  d.R = Matrix::Identity(p.B.cols(), p.B.cols());
  if (p.E.size() != 0) d.E = Matrix(p.E);
  const RiccatiResult r = solve_care(d);
  EXPECT_TRUE(r.ok()) << r.message;
  return r;
}

SparseRiccatiOptions radi(ShiftStrategy shifts = ShiftStrategy::hamiltonian) {
  SparseRiccatiOptions options;
  options.method = SparseRiccatiMethod::radi;
  options.shifts = shifts;
  options.verify_residual = true;
  options.tolerance = 1e-12;
  return options;
}

TEST(SparsePencil, SolvesAgainstDenseLuRealAndComplexShifts) {
  const SparseRiccatiProblem p = oscillator_problem(60, 2, 2, 7);
  const SparseRiccatiProblem h = heat_problem(60, 2, 2, 7);
  const SparsePencil pencil(p.A, h.E);
  const Matrix A(p.A), E(h.E);
  const Matrix Y = random_matrix(60, 3, 11);
  for (const Complex s : {Complex(-0.7, 0.0), Complex(0.3, -2.5)}) {
    const PencilFactorization f = pencil.factor(s);
    ASSERT_TRUE(f.ok()) << f.message();
    EXPECT_EQ(f.is_complex(), s.imag() != 0.0);
    const ComplexMatrix M = A.cast<Complex>() + s * E.cast<Complex>();
    ComplexMatrix X = Y.cast<Complex>();
    f.solve(X);
    EXPECT_LT((M * X - Y.cast<Complex>()).norm() / Y.norm(), 1e-12);
    ComplexMatrix Xa = Y.cast<Complex>();
    f.solve_adjoint(Xa);
    EXPECT_LT((M.adjoint() * Xa - Y.cast<Complex>()).norm() / Y.norm(), 1e-12);
    const double rcond = f.rcond();
    const double exact = 1.0 / (M.cwiseAbs().colwise().sum().maxCoeff() *
                                M.inverse().cwiseAbs().colwise().sum().maxCoeff());
    // The 1-norm estimator bounds the condition number from below, usually within a factor 3.
    EXPECT_GE(rcond, exact * (1 - 1e-10));
    EXPECT_LE(rcond, 10 * exact);
  }
}

TEST(SparsePencil, ReportsASingularShiftedMatrix) {
  // A = diag(1, 2, 3), E = I: A + s E is singular at s = -2.
  SparseMatrix A(3, 3);
  A.insert(0, 0) = 1;
  A.insert(1, 1) = 2;
  A.insert(2, 2) = 3;
  const SparsePencil pencil(A, SparseMatrix());
  const PencilFactorization f = pencil.factor(-2.0);
  EXPECT_FALSE(f.ok());
  EXPECT_THAT(f.message(), HasSubstr("singular"));
  EXPECT_TRUE(pencil.factor(-2.5).ok());
}

TEST(SparseRiccati, RadiMatchesDenseCareWithMassMatrix) {
  const SparseRiccatiProblem p = heat_problem(150, 2, 3, 21);
  const RiccatiResult dense = dense_solution(p);
  for (const ShiftStrategy shifts : {ShiftStrategy::hamiltonian, ShiftStrategy::projection}) {
    const SparseRiccatiResult r = solve_sparse_care(p, radi(shifts));
    ASSERT_TRUE(r.ok()) << to_string(shifts) << ": " << r.message;
    EXPECT_LE(r.relative_residual, 1e-12);
    // The recurrence's residual is the true residual of Z Z' (checked from scratch).
    EXPECT_LE(r.verified_residual, 1e-11);
    EXPECT_LT(relative_difference(r.K, dense.K), 1e-9) << to_string(shifts);
    EXPECT_LT(relative_difference(Matrix(r.Z * r.Z.transpose()), dense.X), 1e-9);
    EXPECT_EQ(r.rank, r.Z.cols());
    EXPECT_EQ(Index(r.shifts.size()), Index(r.iterations));
    EXPECT_EQ(r.method, "radi");
    for (const Complex s : r.shifts) EXPECT_LT(s.real(), 0.0);
    // The closed-loop certificate agrees with the dense solver's.
    EXPECT_GT(r.closed_loop_margin, 0.0);
    EXPECT_NEAR(r.closed_loop_margin, dense.closed_loop_margin, 1e-8 * dense.closed_loop_margin);
  }
}

TEST(SparseRiccati, RadiMatchesDenseCareOnA2dConvectionDiffusionModel) {
  // n = 324, nonsymmetric A, identity E, three inputs, two outputs.
  const SparseRiccatiProblem p = convection_diffusion_problem(18, 20.0, 3, 2, 31);
  const RiccatiResult dense = dense_solution(p);
  SparseRiccatiOptions options = radi();
  options.tolerance = 1e-11;
  const SparseRiccatiResult r = solve_sparse_care(p, options);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LE(r.relative_residual, 1e-11);
  EXPECT_LE(r.verified_residual, 1e-10);
  EXPECT_LT(relative_difference(r.K, dense.K), 1e-8);
  EXPECT_LT(relative_difference(Matrix(r.Z * r.Z.transpose()), dense.X), 1e-8);
  // Low rank indeed: far fewer columns than states.
  EXPECT_LT(r.rank, p.A.rows() / 3);
  // One history entry per real shift or conjugate pair; the last is the reported residual.
  EXPECT_EQ(Index(r.shifts.size()), Index(r.iterations));
  ASSERT_FALSE(r.residual_history.empty());
  EXPECT_LE(r.residual_history.size(), r.shifts.size());
  EXPECT_EQ(r.residual_history.back(), r.relative_residual);
  EXPECT_NEAR(r.closed_loop_margin, dense.closed_loop_margin, 1e-8 * dense.closed_loop_margin);
}

TEST(SparseRiccati, ClosedLoopCertificateAboveTheQzLimitByArnoldi) {
  const SparseRiccatiProblem p = heat_problem(60, 1, 1, 4);
  SparseRiccatiOptions options = radi();
  const SparseRiccatiResult qz = solve_sparse_care(p, options);
  ASSERT_TRUE(qz.ok()) << qz.message;
  EXPECT_EQ(qz.closed_loop_method, "qz");
  options.stability_check_max_n = 59;
  const SparseRiccatiResult arnoldi = solve_sparse_care(p, options);
  ASSERT_TRUE(arnoldi.ok()) << arnoldi.message;
  EXPECT_EQ(arnoldi.closed_loop_method, "arnoldi(6 nearest 0)");
  // The heat equation's closed loop has a real spectrum whose rightmost point is nearest 0.
  EXPECT_NEAR(arnoldi.closed_loop_margin, qz.closed_loop_margin, 1e-9 * qz.closed_loop_margin);
  options.check_closed_loop = false;
  const SparseRiccatiResult unchecked = solve_sparse_care(p, options);
  EXPECT_TRUE(std::isnan(unchecked.closed_loop_margin));
  EXPECT_EQ(unchecked.closed_loop_method, "not checked");
}

TEST(SparseRiccati, ArnoldiCertificateFindsTheClosedLoopEigenvaluesOfANonsymmetricModel) {
  // Nonsymmetric A, identity E: the Arnoldi eigenvalues nearest 0 of (A - B K) against QZ.
  const SparseRiccatiProblem p = convection_diffusion_problem(12, 10.0, 2, 2, 8);
  SparseRiccatiOptions options = radi();
  options.stability_check_max_n = 0;
  options.closed_loop_eigenvalues = 4;
  const SparseRiccatiResult r = solve_sparse_care(p, options);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.closed_loop_method, "arnoldi(4 nearest 0)");
  const Eigen::VectorXcd lambda =
      Eigen::EigenSolver<Matrix>(Matrix(p.A) - p.B * r.K, false).eigenvalues();
  // The eigenvalue nearest 0 and the rightmost one coincide here (checked), and Arnoldi finds it.
  Index nearest = 0, rightmost = 0;
  for (Index i = 0; i < lambda.size(); ++i) {
    if (std::abs(lambda(i)) < std::abs(lambda(nearest))) nearest = i;
    if (lambda(i).real() > lambda(rightmost).real()) rightmost = i;
  }
  ASSERT_NEAR(lambda(nearest).real(), lambda(rightmost).real(), 1e-12);
  EXPECT_NEAR(r.closed_loop_margin, -lambda(rightmost).real(), 1e-9 * std::abs(lambda(rightmost)));
}

SparseRiccatiOptions newton(ShiftStrategy shifts = ShiftStrategy::projection) {
  SparseRiccatiOptions options = radi(shifts);
  options.method = SparseRiccatiMethod::newton_adi;
  return options;
}

TEST(SparseRiccati, NewtonAdiMatchesDenseCareAndRadiWithMassMatrix) {
  const SparseRiccatiProblem p = heat_problem(150, 2, 3, 21);
  const RiccatiResult dense = dense_solution(p);
  const SparseRiccatiResult ra = solve_sparse_care(p, radi());
  ASSERT_TRUE(ra.ok()) << ra.message;
  for (const ShiftStrategy shifts : {ShiftStrategy::projection, ShiftStrategy::heuristic}) {
    const SparseRiccatiResult r = solve_sparse_care(p, newton(shifts));
    ASSERT_TRUE(r.ok()) << to_string(shifts) << ": " << r.message;
    EXPECT_EQ(r.method, "newton-adi");
    EXPECT_LE(r.relative_residual, 1e-12);
    EXPECT_LE(r.verified_residual, 1e-11);
    EXPECT_LT(relative_difference(r.K, dense.K), 1e-9) << to_string(shifts);
    EXPECT_LT(relative_difference(r.K, ra.K), 1e-9) << to_string(shifts);
    EXPECT_LT(relative_difference(Matrix(r.Z * r.Z.transpose()), dense.X), 1e-9);
    // K is B'XE of the returned factor, and the closed loop certificate agrees with dense.
    EXPECT_LT(relative_difference(r.K, Matrix((p.B.transpose() * r.Z) * (r.Z.transpose() * p.E))),
              1e-10);
    EXPECT_NEAR(r.closed_loop_margin, dense.closed_loop_margin, 1e-8 * dense.closed_loop_margin);
    EXPECT_EQ(Index(r.shifts.size()), Index(r.iterations));
    EXPECT_EQ(r.residual_history.size(), std::size_t(r.newton_steps));
    EXPECT_EQ(r.step_sizes.size(), std::size_t(r.newton_steps));
    EXPECT_GE(r.newton_steps, 2);  // one Newton step cannot be exact from K0 = 0
    for (const Complex s : r.shifts) EXPECT_LT(s.real(), 0.0);
  }
}

TEST(SparseRiccati, NewtonAdiMatchesDenseCareOnARandomSparseNonnormalSystem) {
  // Fixed seed; complex closed-loop spectrum, so the ADI takes conjugate pairs.
  const SparseRiccatiProblem p = oscillator_problem(120, 2, 2, 5);
  const RiccatiResult dense = dense_solution(p);
  const SparseRiccatiResult ra = solve_sparse_care(p, radi());
  ASSERT_TRUE(ra.ok()) << ra.message;
  const SparseRiccatiResult r = solve_sparse_care(p, newton());
  ASSERT_TRUE(r.ok()) << r.message;
  bool complex_shift = false;
  for (const Complex s : r.shifts) complex_shift = complex_shift || s.imag() != 0.0;
  EXPECT_TRUE(complex_shift) << "the example is meant to exercise conjugate pairs";
  EXPECT_LE(r.verified_residual, 1e-11);
  EXPECT_LT(relative_difference(r.K, dense.K), 1e-9);
  EXPECT_LT(relative_difference(r.K, ra.K), 1e-9);
  EXPECT_NEAR(r.closed_loop_margin, dense.closed_loop_margin, 1e-8 * dense.closed_loop_margin);
}

TEST(SparseRiccati, NewtonAdiLineSearchResidualIsTheTrueResidual) {
  // A strong input (B large) makes the first Newton step from K0 = 0 overshoot: the residual
  // rises above ||C'C|| and the exact line search takes lambda != 1.
  SparseRiccatiProblem p = heat_problem(80, 2, 2, 13);
  p.B *= 30.0;
  const RiccatiResult dense = dense_solution(p);
  SparseRiccatiOptions options = newton();
  const SparseRiccatiResult r = solve_sparse_care(p, options);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_FALSE(r.step_sizes.empty());
  EXPECT_NE(r.step_sizes.front(), 1.0) << "the example is meant to exercise the line search";
  EXPECT_GT(r.step_sizes.front(), 0.0);
  EXPECT_LE(r.step_sizes.front(), 2.0);
  EXPECT_LT(relative_difference(r.K, dense.K), 1e-9);
  EXPECT_LE(r.verified_residual, 1e-11);
  // Stopped right after the line-search step: the residual the factors carry is the residual
  // of the combined iterate (1 - lambda) X_0 + lambda X_1, recomputed from Z.
  options.max_newton_steps = 1;
  const SparseRiccatiResult first = solve_sparse_care(p, options);
  EXPECT_EQ(first.status, Status::not_converged);
  EXPECT_THAT(first.message, HasSubstr("after 1 Newton steps"));
  EXPECT_EQ(first.step_sizes, std::vector<double>{r.step_sizes.front()});
  EXPECT_LT(first.relative_residual, 1.0);  // decreased from ||C'C|| thanks to the line search
  EXPECT_NEAR(first.verified_residual, first.relative_residual, 1e-8 * first.relative_residual);
  EXPECT_LT(relative_difference(first.K,
                                Matrix((p.B.transpose() * first.Z) * (first.Z.transpose() * p.E))),
            1e-10);
}

TEST(SparseRiccati, NewtonAdiNeedsAStableStartAndAcceptsAStabilizingFeedback) {
  // A + 20 E: the slowest heat modes (about -pi^2 k^2) become unstable.
  SparseRiccatiProblem p = heat_problem(60, 2, 2, 17);
  p.A = SparseMatrix(p.A + 20.0 * p.E);
  const SparseRiccatiResult r = solve_sparse_care(p, newton());
  EXPECT_EQ(r.status, Status::unstable);
  EXPECT_THAT(r.message, HasSubstr("Newton-ADI needs a stable A - B K0 (K0 = 0: A itself): "
                                   "max Re lambda(A - B K0, E) = "));
  EXPECT_THAT(r.message, HasSubstr("give a stabilizing initial_feedback or use radi"));
  // The same check above the QZ limit, by Arnoldi.
  SparseRiccatiOptions large = newton();
  large.stability_check_max_n = 10;
  EXPECT_EQ(solve_sparse_care(p, large).status, Status::unstable);
  // RADI needs no stabilizing start.
  const SparseRiccatiResult ra = solve_sparse_care(p, radi());
  ASSERT_TRUE(ra.ok()) << ra.message;
  // A stabilizing but non-optimal K0: the LQR gain for the weight 4 C'C.
  RiccatiProblem d;
  d.A = Matrix(p.A);
  d.E = Matrix(p.E);
  d.B = p.B;
  d.Q = 4.0 * p.C.transpose() * p.C;
  d.R = Matrix::Identity(2, 2);
  const RiccatiResult k0 = solve_care(d);
  ASSERT_TRUE(k0.ok()) << k0.message;
  SparseRiccatiOptions options = newton();
  options.initial_feedback = k0.K;
  const SparseRiccatiResult nw = solve_sparse_care(p, options);
  ASSERT_TRUE(nw.ok()) << nw.message;
  EXPECT_LT(relative_difference(nw.K, ra.K), 1e-9);
  EXPECT_LT(relative_difference(nw.K, dense_solution(p).K), 1e-9);
  EXPECT_LE(nw.verified_residual, 1e-11);
  EXPECT_GT(nw.closed_loop_margin, 0.0);
  options.initial_feedback = Matrix::Ones(1, 1);
  EXPECT_EQ(solve_sparse_care(p, options).message, "initial_feedback: expected 2 x 60, got 1 x 1");
}

TEST(SparseRiccati, ReportsNonConvergenceWithinTheStepLimit) {
  const SparseRiccatiProblem p = heat_problem(80, 2, 2, 6);
  SparseRiccatiOptions options = radi();
  options.max_iterations = 2;
  const SparseRiccatiResult r = solve_sparse_care(p, options);
  EXPECT_EQ(r.status, Status::not_converged);
  EXPECT_THAT(r.message, HasSubstr("after 2 steps"));
  EXPECT_GT(r.relative_residual, options.tolerance);
  // The residual reported is still the true one of the partial factor.
  EXPECT_NEAR(r.verified_residual, r.relative_residual, 1e-8 * r.relative_residual);
}

TEST(SparseRiccati, RadiMatchesDenseCareWithComplexShifts) {
  const SparseRiccatiProblem p = oscillator_problem(120, 2, 2, 5);
  const RiccatiResult dense = dense_solution(p);
  for (const ShiftStrategy shifts :
       {ShiftStrategy::hamiltonian, ShiftStrategy::projection, ShiftStrategy::heuristic}) {
    const SparseRiccatiResult r = solve_sparse_care(p, radi(shifts));
    ASSERT_TRUE(r.ok()) << to_string(shifts) << ": " << r.message;
    bool complex_shift = false;
    for (const Complex s : r.shifts) complex_shift = complex_shift || s.imag() != 0.0;
    EXPECT_TRUE(complex_shift) << "the example is meant to exercise conjugate pairs";
    EXPECT_LE(r.verified_residual, 1e-11);
    EXPECT_LT(relative_difference(r.K, dense.K), 1e-9) << to_string(shifts);
    // The closed loop A - B K is stable.
    const Matrix Ac = Matrix(p.A) - p.B * r.K;
    EXPECT_LT(Eigen::EigenSolver<Matrix>(Ac, false).eigenvalues().real().maxCoeff(), 0.0);
  }
}

TEST(SparseRiccati, AutomaticUsesDenseBelowTheCrossover) {
  const SparseRiccatiProblem p = heat_problem(40, 1, 1, 3);
  SparseRiccatiOptions options;
  options.dense_crossover = 50;
  options.verify_residual = true;
  const SparseRiccatiResult small = solve_sparse_care(p, options);
  ASSERT_TRUE(small.ok()) << small.message;
  EXPECT_THAT(small.method, HasSubstr("dense"));
  EXPECT_LE(small.relative_residual, 1e-12);
  EXPECT_LE(small.verified_residual, 1e-11);  // Z from the eigenvectors of X
  options.dense_crossover = 10;
  const SparseRiccatiResult large = solve_sparse_care(p, options);
  ASSERT_TRUE(large.ok()) << large.message;
  EXPECT_EQ(large.method, "radi");
  EXPECT_LT(relative_difference(large.K, small.K), 1e-8);
}

TEST(SparseRiccati, LowRankResidualMatchesTheDenseFormula) {
  const SparseRiccatiProblem p = heat_problem(30, 2, 2, 9);
  const Matrix Z = random_matrix(30, 4, 10) * 0.1;
  const Matrix A(p.A), E(p.E), X = Z * Z.transpose();
  const Matrix res = A.transpose() * X * E + E.transpose() * X * A -
                     E.transpose() * X * p.B * p.B.transpose() * X * E + p.C.transpose() * p.C;
  const double expected = res.norm() / (p.C * p.C.transpose()).norm();
  EXPECT_NEAR(low_rank_care_residual(p, Z), expected, 1e-12 * expected);
}

TEST(SparseRiccati, NoOutputGivesTheZeroSolution) {
  SparseRiccatiProblem p = heat_problem(20, 1, 1, 1);
  p.C.resize(0, 20);
  const SparseRiccatiResult r = solve_sparse_care(p, radi());
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.rank, 0);
  EXPECT_EQ(r.K.norm(), 0.0);
}

TEST(SparseRiccati, RejectsBadInputNamingTheArgument) {
  const SparseRiccatiProblem good = heat_problem(10, 1, 1, 1);
  auto message = [](const SparseRiccatiProblem& p) {
    const SparseRiccatiResult r = solve_sparse_care(p, radi());
    EXPECT_EQ(r.status, Status::invalid_input);
    return r.message;
  };
  SparseRiccatiProblem p = good;
  p.A.resize(10, 9);
  EXPECT_THAT(message(p), HasSubstr("A: expected a square matrix"));
  p = good;
  p.E.resize(9, 9);
  EXPECT_THAT(message(p), HasSubstr("E: expected 10 x 10"));
  p = good;
  p.B = Matrix::Ones(9, 1);
  EXPECT_THAT(message(p), HasSubstr("B: expected 10 rows"));
  p = good;
  p.C = Matrix::Ones(1, 11);
  EXPECT_THAT(message(p), HasSubstr("C: expected 10 columns"));
  p = good;
  p.A.coeffRef(3, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(message(p), HasSubstr("A: entry (4, 4) is not finite"));
  p = good;
  p.B(2, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THAT(message(p), HasSubstr("B:"));
  p = good;
  for (Index j = 0; j < 10; ++j) p.E.coeffRef(5, j) = 0.0;  // a zero row: E singular
  p.E.prune(0.0);
  EXPECT_THAT(message(p), HasSubstr("E: singular"));
  SparseRiccatiOptions bad = radi();
  bad.tolerance = 0.0;
  EXPECT_EQ(solve_sparse_care(good, bad).message, "tolerance: expected a value > 0");
  bad = radi();
  bad.max_iterations = 0;
  EXPECT_EQ(solve_sparse_care(good, bad).message, "max_iterations: expected a value >= 1");
  bad = newton();
  bad.max_newton_steps = 0;
  EXPECT_EQ(solve_sparse_care(good, bad).message, "max_newton_steps: expected a value >= 1");
  bad = newton();
  bad.initial_feedback = Matrix::Zero(1, 10);
  bad.initial_feedback(0, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(solve_sparse_care(good, bad).message,
              HasSubstr("initial_feedback: entry (0, 3) is not finite"));
  EXPECT_EQ(sparse_riccati_method_from_string("newton-adi"), SparseRiccatiMethod::newton_adi);
  EXPECT_THROW(sparse_riccati_method_from_string("newton"), InvalidInput);
  EXPECT_EQ(shift_strategy_from_string("heuristic"), ShiftStrategy::heuristic);
}

}  // namespace
}  // namespace kestrel::solvers
