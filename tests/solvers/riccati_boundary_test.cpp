// Eigenvalues on or near the stability boundary: the Schur methods decide "on the imaginary
// axis / unit circle" by each eigenvalue's own error bound (dtrsna for the Hamiltonian, dtgsna
// for the pencils), not by a fixed relative tolerance. An uncontrollable mode on the boundary
// is named; a well-conditioned mode 1e-9 (CARE) or 3e-11 (DARE) inside it is solved, where the
// old fixed 1e-10 rules called it on the boundary.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "kestrel/solvers/riccati.hpp"
#include "test_support.hpp"

namespace kestrel::solvers {
namespace {

using ::testing::HasSubstr;

RiccatiOptions with_method(RiccatiMethod method) {
  RiccatiOptions o;
  o.method = method;
  return o;
}

// A = blkdiag(A1, a) with a 2 x 2 block A1 that B = e3 cannot reach, scalar R = 1.
RiccatiProblem with_uncontrollable_block(const Matrix& A1, double a, const Matrix& Q) {
  RiccatiProblem p;
  p.A = Matrix::Zero(3, 3);
  p.A.topLeftCorner(2, 2) = A1;
  p.A(2, 2) = a;
  p.B = Matrix::Zero(3, 1);
  p.B(2, 0) = 1.0;
  p.Q = Q;
  p.R = Matrix::Identity(1, 1);
  return p;
}

Matrix rotation(double c, double s) { return (Matrix(2, 2) << c, s, -s, c).finished(); }

// CARE: the oscillator +-2i is uncontrollable and observable through Q = I, so the Hamiltonian
// has a Jordan pair at +-2i (eigenvalue condition ~0): on the axis, named.
TEST(RiccatiBoundary, CareUncontrollableModeOnTheAxisIsNamed) {
  const RiccatiProblem p =
      with_uncontrollable_block(rotation(0.0, 2.0), -1.0, Matrix::Identity(3, 3));
  for (const RiccatiMethod method : {RiccatiMethod::schur, RiccatiMethod::generalized_schur}) {
    SCOPED_TRACE(std::string(to_string(method)));
    const RiccatiResult r = solve_care(p, with_method(method));
    EXPECT_EQ(r.status, Status::eigenvalues_on_axis) << r.message;
    EXPECT_THAT(r.message, HasSubstr("lies on the imaginary axis to working precision"));
    EXPECT_THAT(r.message, HasSubstr("2i"));  // the eigenvalue +-2i
  }
  EXPECT_FALSE(solve_care(p).ok());
}

// DARE: the rotation 0.6 +- 0.8i (|lambda| = 1) is uncontrollable and observable.
TEST(RiccatiBoundary, DareUncontrollableModeOnTheCircleIsNamed) {
  const RiccatiProblem p =
      with_uncontrollable_block(rotation(0.6, 0.8), 0.5, Matrix::Identity(3, 3));
  for (const RiccatiMethod method : {RiccatiMethod::schur, RiccatiMethod::generalized_schur}) {
    SCOPED_TRACE(std::string(to_string(method)));
    const RiccatiResult r = solve_dare(p, with_method(method));
    EXPECT_EQ(r.status, Status::eigenvalues_on_axis) << r.message;
    EXPECT_THAT(r.message, HasSubstr("lies on the unit circle to working precision"));
    EXPECT_THAT(r.message, HasSubstr("0.6"));
    EXPECT_THAT(r.message, HasSubstr("0.8i"));
  }
  EXPECT_FALSE(solve_dare(p).ok());
}

// CARE: the stable, unobserved block -1e-9 +- 100i (normal: eigenvalue
// condition 1) is decoupled from the controllable scalar part (a = 1, b = q = r = 1): X = diag(0,
// 0, 1 + sqrt 2), closed-loop margin 1e-9. The old gschur rule |Re alpha| <= 1e-10 (beta +
// |alpha|) on the scaled pencil reported "-1e-09+100i lies on the imaginary axis".
TEST(RiccatiBoundary, CareWellConditionedEigenvalueNearTheAxisIsSolved) {
  const double delta = 1e-9;
  Matrix Q = Matrix::Zero(3, 3);
  Q(2, 2) = 1.0;
  const RiccatiProblem p =
      with_uncontrollable_block((Matrix(2, 2) << -delta, 100.0, -100.0, -delta).finished(), 1.0, Q);
  Matrix exact = Matrix::Zero(3, 3);
  exact(2, 2) = 1.0 + std::sqrt(2.0);
  for (const RiccatiMethod method :
       {RiccatiMethod::schur, RiccatiMethod::generalized_schur, RiccatiMethod::automatic}) {
    SCOPED_TRACE(std::string(to_string(method)));
    const RiccatiResult r = solve_care(p, with_method(method));
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_LE(testing::relative_difference(r.X, exact), 1e-12);
    EXPECT_NEAR(r.closed_loop_margin, delta, 1e-6 * delta);
    EXPECT_LE(testing::relative_difference(r.X, exact), 10.0 * r.forward_error_bound);
  }
}

// DARE: the same structure with the rotation scaled to |lambda| = 1 - 3e-11 (a = 2):
// X = diag(0, 0, 2 + sqrt 5). The old rule ||alpha| - beta| <= 1e-10 max(|alpha|, beta) put it
// on the circle in both Schur methods.
TEST(RiccatiBoundary, DareWellConditionedEigenvalueNearTheCircleIsSolved) {
  const double gap = 3e-11;
  Matrix Q = Matrix::Zero(3, 3);
  Q(2, 2) = 1.0;
  const RiccatiProblem p = with_uncontrollable_block((1.0 - gap) * rotation(0.6, 0.8), 2.0, Q);
  Matrix exact = Matrix::Zero(3, 3);
  exact(2, 2) = 2.0 + std::sqrt(5.0);
  for (const RiccatiMethod method :
       {RiccatiMethod::schur, RiccatiMethod::generalized_schur, RiccatiMethod::automatic}) {
    SCOPED_TRACE(std::string(to_string(method)));
    const RiccatiResult r = solve_dare(p, with_method(method));
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_LE(testing::relative_difference(r.X, exact), 1e-12);
    EXPECT_NEAR(r.closed_loop_margin, gap, 1e-4 * gap);
  }
}

}  // namespace
}  // namespace kestrel::solvers
