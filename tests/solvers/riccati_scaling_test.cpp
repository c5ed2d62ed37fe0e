// Badly scaled Riccati equations: the gain that `auto` returns with status ok is accurate row
// by row, checked against an independent extended-precision Newton solve (long double, the
// residual-correction form, so that the fixed point is set by the residual alone) and against
// the unscaled equation of similarity-scaled families; the certificates (componentwise
// residual, gain bound) see the errors that the normwise residual hides.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "kestrel/benchmarks/riccati_examples.hpp"
#include "kestrel/solvers/riccati.hpp"
#include "test_support.hpp"

namespace kestrel {
namespace {

using solvers::RiccatiMethod;
using solvers::RiccatiOptions;
using solvers::RiccatiProblem;
using solvers::RiccatiResult;
using solvers::solve_care;
using solvers::solve_dare;
using LMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

LMatrix to_long(const Matrix& M) { return M.cast<long double>(); }

// The CARE (discrete = false) or DARE residual in long double; K is the gain of X.
LMatrix long_residual(const RiccatiProblem& p, const LMatrix& X, bool discrete, LMatrix* K) {
  const LMatrix A = to_long(p.A), B = to_long(p.B), Q = to_long(p.Q), R = to_long(p.R);
  if (!discrete) {
    *K = R.partialPivLu().solve(B.transpose() * X);
    return A.transpose() * X + X * A + Q - X * B * *K;
  }
  const LMatrix M = R + B.transpose() * X * B;
  *K = M.partialPivLu().solve(B.transpose() * X * A);
  return A.transpose() * X * A - X - (A.transpose() * X * B) * *K + Q;
}

// Newton's method on the residual in long double from the stabilizing X0: each step solves
// Ac'D + D Ac = -Res (CARE) or Ac'D Ac - D = -Res (DARE) by its Kronecker form and adds D.
// Errors of that solve only slow the iteration; the limit solves the equation to long
// double rounding of its residual (about 1e-19 of its terms).
LMatrix long_double_solution(const RiccatiProblem& p, const Matrix& X0, bool discrete) {
  const Index n = p.A.rows();
  LMatrix X = to_long(X0);
  const LMatrix A = to_long(p.A), B = to_long(p.B);
  const LMatrix I = LMatrix::Identity(n, n);
  for (int step = 0; step < 60; ++step) {
    LMatrix K;
    LMatrix res = long_residual(p, X, discrete, &K);
    res = (0.5L * (res + res.transpose())).eval();
    const LMatrix Ac = A - B * K;
    LMatrix kron(n * n, n * n);
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j < n; ++j)
        for (Index k = 0; k < n; ++k)
          for (Index l = 0; l < n; ++l) {
            // vec(Ac'D + D Ac) or vec(Ac'D Ac - D), column-major vec, D(k, l) -> (i, j).
            long double v = 0.0L;
            if (!discrete) {
              v = (l == j ? Ac(k, i) : 0.0L) + (k == i ? Ac(l, j) : 0.0L);
            } else {
              v = Ac(k, i) * Ac(l, j) - (k == i && l == j ? 1.0L : 0.0L);
            }
            kron(i + n * j, k + n * l) = v;
          }
    const Eigen::Matrix<long double, Eigen::Dynamic, 1> rhs =
        -Eigen::Map<const Eigen::Matrix<long double, Eigen::Dynamic, 1>>(res.data(), n * n);
    const Eigen::Matrix<long double, Eigen::Dynamic, 1> dx = kron.partialPivLu().solve(rhs);
    LMatrix D = Eigen::Map<const LMatrix>(dx.data(), n, n);
    D = (0.5L * (D + D.transpose())).eval();
    X += D;
    bool small = true;
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j < n; ++j)
        if (std::abs(D(i, j)) > 1e-17L * std::sqrt(std::abs(X(i, i) * X(j, j))) +
                                    1e-17L * std::abs(X(i, j)))
          small = false;
    if (small && step > 0) break;
  }
  return X;
}

Matrix long_double_gain(const RiccatiProblem& p, const Matrix& X0, bool discrete) {
  LMatrix K;
  long_residual(p, long_double_solution(p, X0, discrete), discrete, &K);
  return K.cast<double>();
}

// max_i ||K_i - Kref_i|| / ||Kref_i||: each row of K drives one input.
double rowwise_error(const Matrix& K, const Matrix& Kref) {
  double worst = 0.0;
  for (Index i = 0; i < K.rows(); ++i)
    worst = std::max(worst, (K.row(i) - Kref.row(i)).norm() / Kref.row(i).norm());
  return worst;
}

RiccatiResult solve(const RiccatiProblem& p, bool discrete, RiccatiMethod method) {
  RiccatiOptions options;
  options.method = method;
  return discrete ? solve_dare(p, options) : solve_care(p, options);
}

// The reference: the long-double Newton limit started from an independent certified solve
// of the equation (Schur, or the generalized Schur pencil for the DARE).
Matrix reference_gain(const RiccatiProblem& p, bool discrete) {
  const RiccatiResult start =
      solve(p, discrete, discrete ? RiccatiMethod::generalized_schur : RiccatiMethod::schur);
  EXPECT_TRUE(start.closed_loop_margin > 0.0) << start.message;
  return long_double_gain(p, start.X, discrete);
}

RiccatiProblem two_state_care(double a11, double b1) {
  RiccatiProblem p;
  p.A = Matrix(2, 2);
  p.A << a11, 0.0, 0.0, -1.0;
  p.B = Matrix(2, 1);
  p.B << b1, 1.0;
  p.Q = Matrix::Identity(2, 2);
  p.R = Matrix::Identity(1, 1);
  return p;
}

// The report's problem: a state 1e8 less controllable than the other, X11 ~ 4e10 beside
// X22 ~ 0.4. The normwise residual of the doubling's X was 2.5e-17 with K = [200.007,
// 2.2e-5]; the stabilizing gain is [282.846, 0.414].
TEST(RiccatiScaling, ReportedBadlyScaledCareGetsTheStabilizingGain) {
  const RiccatiProblem p = two_state_care(1e-6, 1e-8);
  const Matrix Kref = reference_gain(p, false);
  EXPECT_NEAR(Kref(0, 0), 282.846165, 1e-5);
  EXPECT_NEAR(Kref(0, 1), 0.41421273, 1e-7);
  const RiccatiResult r = solve(p, false, RiccatiMethod::automatic);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_TRUE(r.balanced);
  EXPECT_LE(rowwise_error(r.K, Kref), 1e-8) << r.K;
  EXPECT_LE(r.gain_error_bound, 1e-8);
}

// The same family over the signs and sizes of A11 and b: every one is stabilizable (b != 0),
// so auto must return it with an accurate gain.
TEST(RiccatiScaling, WeaklyControllableStateFamilyIsAccurateRowByRow) {
  int cases = 0;
  for (double a11 : {-1e-6, -1e-9, -1e-12, 0.0, 1e-12, 1e-9, 1e-6, 1e-3})
    for (double b : {1e-4, 1e-6, 1e-8, 1e-10}) {
      const RiccatiProblem p = two_state_care(a11, b);
      const Matrix Kref = reference_gain(p, false);
      const RiccatiResult r = solve(p, false, RiccatiMethod::automatic);
      ASSERT_TRUE(r.ok()) << "a11 " << a11 << " b " << b << ": " << r.message;
      EXPECT_LE(rowwise_error(r.K, Kref), 1e-8)
          << "a11 " << a11 << " b " << b << " K " << r.K << " Kref " << Kref << " via "
          << r.method;
      ++cases;
    }
  EXPECT_EQ(cases, 32);
}

// A well-scaled random problem, then the similarity x -> T x with T over 12 decades (and an
// input scaling S over 6 more): A_s = T A T^-1, B_s = T B S, Q_s = T^-1 Q T^-1, R_s = S R S,
// so K_s = S^-1 K T^-1 exactly. The unscaled solve is the reference.
struct ScaledFamily {
  RiccatiProblem plain, scaled;
  Vector t, s;
};

ScaledFamily scaled_family(Index n, Index m, std::uint64_t seed, bool discrete) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> decade(-6.0, 6.0), input_decade(-3.0, 3.0);
  ScaledFamily f;
  RiccatiProblem& p = f.plain;
  p.A = testing::random_matrix(n, n, seed);
  if (discrete) p.A *= 1.2 / std::max(1.0, p.A.eigenvalues().cwiseAbs().maxCoeff());
  p.B = testing::random_matrix(n, m, seed + 1);
  const Matrix C = testing::random_matrix(m, n, seed + 2);
  p.Q = C.transpose() * C + 1e-2 * Matrix::Identity(n, n);
  p.R = Matrix::Identity(m, m);
  f.t = Vector(n);
  f.s = Vector(m);
  for (Index i = 0; i < n; ++i) f.t(i) = std::pow(10.0, decade(rng));
  for (Index i = 0; i < m; ++i) f.s(i) = std::pow(10.0, input_decade(rng));
  const Vector t_inv = f.t.cwiseInverse();
  f.scaled.A = f.t.asDiagonal() * p.A * t_inv.asDiagonal();
  f.scaled.B = f.t.asDiagonal() * p.B * f.s.asDiagonal();
  f.scaled.Q = t_inv.asDiagonal() * p.Q * t_inv.asDiagonal();
  f.scaled.R = f.s.asDiagonal() * p.R * f.s.asDiagonal();
  return f;
}

void expect_scaled_family_accurate(bool discrete) {
  int checked = 0;
  for (std::uint64_t seed = 1; seed <= 24; ++seed) {
    const Index n = 2 + static_cast<Index>(seed % 5), m = 1 + static_cast<Index>(seed % 2);
    const ScaledFamily f = scaled_family(n, m, 7000 + seed, discrete);
    const Matrix Kref = reference_gain(f.plain, discrete);
    // K_s = S^-1 K T^-1.
    const Matrix Ks_ref = f.s.cwiseInverse().asDiagonal() * Kref * f.t.cwiseInverse().asDiagonal();
    const RiccatiResult r = solve(f.scaled, discrete, RiccatiMethod::automatic);
    ASSERT_TRUE(r.ok()) << "seed " << seed << ": " << r.message;
    EXPECT_LE(rowwise_error(r.K, Ks_ref), 1e-8)
        << "seed " << seed << " n " << n << " via " << r.method << " gain bound "
        << r.gain_error_bound;
    // The certificate's own estimate is no smaller than the error it certifies (to a factor).
    EXPECT_LE(rowwise_error(r.K, Ks_ref), 10.0 * r.gain_error_bound + 1e-14) << "seed " << seed;
    ++checked;
  }
  EXPECT_EQ(checked, 24);
}

TEST(RiccatiScaling, SimilarityScaledCaresOverTwelveDecades) { expect_scaled_family_accurate(false); }
TEST(RiccatiScaling, SimilarityScaledDaresOverTwelveDecades) { expect_scaled_family_accurate(true); }

// Whatever the backend, an ok status comes with a gain bound that covers the gain's actual
// error: the doubling alone on the report's problem is 1.1e-7 off, and says so.
TEST(RiccatiScaling, GainBoundCoversTheErrorOfEveryBackend) {
  const RiccatiProblem p = two_state_care(1e-6, 1e-8);
  const Matrix Kref = reference_gain(p, false);
  for (RiccatiMethod method : {RiccatiMethod::schur, RiccatiMethod::generalized_schur,
                               RiccatiMethod::sda, RiccatiMethod::sign}) {
    const RiccatiResult r = solve(p, false, method);
    if (!r.ok()) continue;
    const double error = rowwise_error(r.K, Kref);
    EXPECT_LE(error, 3.0 * r.gain_error_bound + 1e-14)
        << to_string(method) << ": error " << error << " bound " << r.gain_error_bound;
  }
}

// The componentwise residual sees what the normwise one cannot: the doubling's X on the
// report's problem has a normwise residual near eps but a componentwise one far above it,
// and auto does not accept it (it moves on to the Schur method).
TEST(RiccatiScaling, ComponentwiseResidualRejectsTheDoublingsSmallEntries) {
  const RiccatiProblem p = two_state_care(1e-6, 1e-8);
  const RiccatiResult sda = solve(p, false, RiccatiMethod::sda);
  EXPECT_LE(sda.relative_residual, 1e-15);
  EXPECT_GE(sda.componentwise_residual, 1e-9);
  const RiccatiResult automatic = solve(p, false, RiccatiMethod::automatic);
  EXPECT_NE(automatic.method, "sda");
  EXPECT_LE(automatic.componentwise_residual, 1e-10);
}

// A row of K that vanishes in exact arithmetic (the fourth row of DAREX 1.7 is 1e-14 from
// cancellation) does not make the gain bound report that no digit is reliable.
TEST(RiccatiScaling, VanishingRowOfTheGainIsJudgedByItsTerms) {
  KESTREL_REQUIRE_SHARED(data, "slicot_benchmark_data");
  benchmarks::ExampleOptions options;
  options.data_dir = data;
  const benchmarks::RiccatiExample e = benchmarks::darex(1, 7, options);
  const RiccatiResult r = solve_dare(e.problem);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LT(r.K.row(3).norm(), 1e-12 * r.K.norm());  // the vanishing row
  EXPECT_LT(r.gain_error_bound, 1e-8);
}

// --refine refines whatever backend auto settles on.
TEST(RiccatiScaling, RefineAlwaysRunsNewtonOnTheReturnedSolution) {
  const RiccatiProblem p = two_state_care(1e-6, 1e-8);
  RiccatiOptions options;
  options.refine = true;
  const RiccatiResult refined = solve_care(p, options);
  ASSERT_TRUE(refined.ok()) << refined.message;
  const RiccatiResult plain = solve_care(p);
  EXPECT_LE(std::max(refined.relative_residual, refined.componentwise_residual),
            std::max(plain.relative_residual, plain.componentwise_residual));
}

}  // namespace
}  // namespace kestrel
