#include "kestrel/lti/interconnect.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "test_support.hpp"

#ifdef KESTREL_HAVE_SLICOT
#include "kestrel/reference/slicot.hpp"
#endif

namespace kestrel::lti {
namespace {

using kestrel::testing::random_matrix;
using kestrel::testing::random_stable_matrix;

constexpr double kEps = std::numeric_limits<double>::epsilon();

// Evaluation points: on and off the imaginary axis, away from the spectra of
// random_stable_matrix (real parts in [-10, -0.1]) by at least 0.1.
const std::vector<Complex> kPoints = {
    {0.0, 0.3}, {1.0, 2.0}, {0.05, 7.0}, {2.0, -1.5}, {0.0, 40.0}};

// H(s) = C (sI - A)^-1 B + D by a dense complex LU (an independent evaluator).
ComplexMatrix transfer(const StateSpace& g, Complex s) {
  const Index n = g.num_states();
  ComplexMatrix H = g.D().cast<Complex>();
  if (n == 0) return H;
  const ComplexMatrix R = s * ComplexMatrix::Identity(n, n) - g.A().cast<Complex>();
  H += g.C().cast<Complex>() * R.partialPivLu().solve(g.B().cast<Complex>());
  return H;
}

// 1-norm condition number of sI - A (1 for a static gain).
double resolvent_condition(const StateSpace& g, Complex s) {
  const Index n = g.num_states();
  if (n == 0) return 1.0;
  const ComplexMatrix R = s * ComplexMatrix::Identity(n, n) - g.A().cast<Complex>();
  return 1.0 / R.partialPivLu().rcond();
}

// Relative tolerance for comparing two evaluations of H(s) of a model with
// state matrix A: a backward-stable solve has forward error <~ n eps cond(sI - A);
// the factor 1e3 covers n <= 12, the extra products, and the loop inverses of
// the closed forms (well conditioned by construction in these tests).
double transfer_tolerance(const StateSpace& g, Complex s) {
  return 1e3 * kEps * std::max(1.0, resolvent_condition(g, s));
}

double relative_error(const ComplexMatrix& a, const ComplexMatrix& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

StateSpace random_system(Index n, Index m, Index p, std::uint64_t seed, double Ts = 0.0) {
  Matrix A = random_stable_matrix(n, seed);
  if (Ts > 0.0) A = Matrix::Identity(n, n) + 0.01 * A;  // |eig| < 1, a stable discrete model
  return StateSpace(A, random_matrix(n, m, seed + 10), random_matrix(p, n, seed + 20),
                    random_matrix(p, m, seed + 30), Ts);
}

ComplexMatrix identity(Index n) { return ComplexMatrix::Identity(n, n); }

TEST(Series, EqualsProductOfTransferFunctionsInMatlabOrder) {
  const StateSpace g1 = random_system(3, 2, 3, 1);
  const StateSpace g2 = random_system(4, 3, 2, 2);
  const StateSpace s12 = series(g1, g2);
  EXPECT_EQ(s12.num_states(), 7);
  EXPECT_EQ(s12.num_inputs(), 2);
  EXPECT_EQ(s12.num_outputs(), 2);
  const StateSpace product = g2 * g1;
  EXPECT_EQ(product.A(), s12.A());
  EXPECT_EQ(product.D(), s12.D());
  for (const Complex s : kPoints) {
    const ComplexMatrix expected = transfer(g2, s) * transfer(g1, s);
    EXPECT_LE(relative_error(transfer(s12, s), expected), transfer_tolerance(s12, s)) << s;
  }
}

TEST(Series, OrderMattersForSquareSystems) {
  const StateSpace g1 = random_system(2, 2, 2, 3);
  const StateSpace g2 = random_system(2, 2, 2, 4);
  const Complex s(0.5, 1.0);
  // H1 H2 != H2 H1 for generic matrices: the test above is sensitive to the order.
  EXPECT_GT(relative_error(transfer(g1 * g2, s), transfer(g2 * g1, s)), 1e-3);
  EXPECT_LE(relative_error(transfer(g1 * g2, s), transfer(g1, s) * transfer(g2, s)),
            transfer_tolerance(g1 * g2, s));
}

TEST(Parallel, SumDifferenceAndNegation) {
  const StateSpace g1 = random_system(3, 2, 2, 5);
  const StateSpace g2 = random_system(2, 2, 2, 6);
  for (const Complex s : kPoints) {
    const ComplexMatrix h1 = transfer(g1, s), h2 = transfer(g2, s);
    const StateSpace sum = parallel(g1, g2), difference = g1 - g2;
    EXPECT_LE(relative_error(transfer(sum, s), h1 + h2), transfer_tolerance(sum, s));
    EXPECT_LE(relative_error(transfer(g1 + g2, s), h1 + h2), transfer_tolerance(sum, s));
    EXPECT_LE(relative_error(transfer(difference, s), h1 - h2), transfer_tolerance(difference, s));
    EXPECT_LE(relative_error(transfer(-g1, s), -h1), transfer_tolerance(g1, s));
  }
  // G - G = 0 as a transfer function (the realization keeps both copies of the states).
  const ComplexMatrix zero = transfer(g1 - g1, kPoints[1]);
  EXPECT_LE(zero.norm(), transfer_tolerance(g1 - g1, kPoints[1]) * transfer(g1, kPoints[1]).norm());
}

class FeedbackSign : public ::testing::TestWithParam<int> {};

TEST_P(FeedbackSign, MatchesClosedFormWithFeedthrough) {
  const int sign = GetParam();
  const StateSpace g = random_system(4, 2, 3, 7);
  // Small Dk keeps I - sign Dg Dk well conditioned; the loop itself is generic.
  const StateSpace k0 = random_system(2, 3, 2, 8);
  const StateSpace k(k0.A(), k0.B(), k0.C(), 0.3 * k0.D());
  const StateSpace closed = feedback(g, k, sign);
  EXPECT_EQ(closed.num_states(), 6);
  EXPECT_EQ(closed.num_inputs(), 2);
  EXPECT_EQ(closed.num_outputs(), 3);
  for (const Complex s : kPoints) {
    const ComplexMatrix G = transfer(g, s), K = transfer(k, s);
    const ComplexMatrix expected =
        G * (identity(2) - double(sign) * K * G).partialPivLu().solve(identity(2));
    // Push-through form as a second closed form: (I - sign G K)^-1 G.
    const ComplexMatrix pushed = (identity(3) - double(sign) * G * K).partialPivLu().solve(G);
    const double tol = transfer_tolerance(closed, s);
    EXPECT_LE(relative_error(transfer(closed, s), expected), tol) << s;
    EXPECT_LE(relative_error(pushed, expected), tol) << s;
  }
}

INSTANTIATE_TEST_SUITE_P(Signs, FeedbackSign, ::testing::Values(-1, 1));

TEST(Feedback, FirstOrderLoopMovesThePoleToMinusOneMinusK) {
  // G = 1/(s + 1), u = r - k y: closed loop 1/(s + 1 + k).
  const StateSpace g(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                     Matrix::Zero(1, 1));
  const StateSpace closed = feedback(g, StateSpace::gain(Matrix::Constant(1, 1, 4.0)));
  ASSERT_EQ(closed.num_states(), 1);
  EXPECT_DOUBLE_EQ(closed.A()(0, 0), -5.0);
  EXPECT_DOUBLE_EQ(closed.B()(0, 0) * closed.C()(0, 0), 1.0);
  EXPECT_EQ(closed.D()(0, 0), 0.0);
}

TEST(Feedback, DetectsIllPosedAlgebraicLoop) {
  const StateSpace one = StateSpace::gain(Matrix::Ones(1, 1));
  try {
    feedback(one, one, +1);  // I - (+1) * 1 * 1 = 0
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(
        std::string(e.what()).find("ill-posed algebraic loop: I - sign*D1*D2 is singular (rcond"),
        std::string::npos)
        << e.what();
  }
  // Singular to working precision but not exactly: L = 1 - (1 - 1e-14) is off
  // singular by a relative 1e-14 of D1 D2 (the plain rcond of a 1 x 1 L would be 1).
  const StateSpace g = random_system(2, 1, 1, 9);
  const StateSpace gd(g.A(), g.B(), g.C(), Matrix::Ones(1, 1));
  EXPECT_THROW(feedback(gd, StateSpace::gain(Matrix::Constant(1, 1, 1.0 - 1e-14)), +1),
               InvalidInput);
  // A sensitive but well-posed loop (margin 1e-6) is accepted and still exact enough:
  // closed-loop D = Dg / (1 - Dg Dk) = 1e6 to ~eps / 1e-6 relative.
  const StateSpace sensitive =
      feedback(gd, StateSpace::gain(Matrix::Constant(1, 1, 1.0 - 1e-6)), +1);
  EXPECT_NEAR(sensitive.D()(0, 0), 1.0 / (1.0 - (1.0 - 1e-6)), 1e-9 * 1e6);
  // The same loop with negative feedback is well posed (I + 1 = 2).
  EXPECT_NO_THROW(feedback(gd, one, -1));
  // A MIMO loop that is singular in one direction only.
  Matrix Dg(2, 2), Dk(2, 2);
  Dg << 1, 0, 0, 0.5;
  Dk << 1, 0, 0, 0.5;
  EXPECT_THROW(feedback(StateSpace::gain(Dg), StateSpace::gain(Dk), +1), InvalidInput);
}

TEST(Feedback, RejectsBadSignSizesAndSampleTimes) {
  const StateSpace g = random_system(2, 2, 3, 10);
  EXPECT_THROW(feedback(g, random_system(1, 3, 2, 11), 0), InvalidInput);
  EXPECT_THROW(feedback(g, random_system(1, 2, 2, 11)), InvalidInput);  // k has 2 inputs, not 3
  EXPECT_THROW(feedback(g, random_system(1, 3, 1, 11)), InvalidInput);  // k has 1 output, not 2
  EXPECT_THROW(feedback(g, random_system(1, 3, 2, 11, 0.1)), InvalidInput);
}

TEST(LftLower, MatchesRedhefferFormula) {
  // P: inputs [w (2); u (2)], outputs [z (2); y (3)], all D blocks nonzero.
  const Index nw = 2, ncon = 2, nz = 2, nmeas = 3;
  const StateSpace P0 = random_system(5, nw + ncon, nz + nmeas, 12);
  Matrix D = P0.D();
  D.bottomRightCorner(nmeas, ncon) *= 0.3;  // keeps I - D22 DK well conditioned
  const StateSpace P(P0.A(), P0.B(), P0.C(), D);
  const StateSpace K = random_system(3, nmeas, ncon, 13);
  const StateSpace closed = lft_lower(P, K, nmeas, ncon);
  EXPECT_EQ(closed.num_states(), 8);
  EXPECT_EQ(closed.num_inputs(), nw);
  EXPECT_EQ(closed.num_outputs(), nz);
  for (const Complex s : kPoints) {
    const ComplexMatrix H = transfer(P, s), Kh = transfer(K, s);
    const ComplexMatrix P11 = H.topLeftCorner(nz, nw), P12 = H.topRightCorner(nz, ncon);
    const ComplexMatrix P21 = H.bottomLeftCorner(nmeas, nw);
    const ComplexMatrix P22 = H.bottomRightCorner(nmeas, ncon);
    const ComplexMatrix expected =
        P11 + P12 * Kh * (identity(nmeas) - P22 * Kh).partialPivLu().solve(P21);
    EXPECT_LE(relative_error(transfer(closed, s), expected), transfer_tolerance(closed, s)) << s;
  }
}

TEST(LftLower, FeedbackIsTheLftOfTheAugmentedPlant) {
  // P = [G, -G; G, -G] closes u = r - v, v = K y: F_l(P, K) = feedback(G, K).
  const StateSpace g = random_system(3, 2, 2, 14);
  const StateSpace k = random_system(2, 2, 2, 15);
  const StateSpace P = vertcat(horzcat(g, -g), horzcat(g, -g));
  const StateSpace via_lft = lft_lower(P, k, 2, 2);
  const StateSpace direct = feedback(g, k);
  for (const Complex s : kPoints) {
    EXPECT_LE(relative_error(transfer(via_lft, s), transfer(direct, s)),
              transfer_tolerance(via_lft, s));
  }
}

TEST(LftLower, DetectsIllPosednessAndBadPartition) {
  Matrix D = Matrix::Zero(2, 2);
  D(1, 1) = 2.0;  // D22 = 2, DK = 0.5: I - D22 DK = 0
  const StateSpace P(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 2), Matrix::Ones(2, 1), D);
  const StateSpace K = StateSpace::gain(Matrix::Constant(1, 1, 0.5));
  try {
    lft_lower(P, K, 1, 1);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("ill-posed algebraic loop: I - D22*DK is singular"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(lft_lower(P, K, 3, 1), InvalidInput);
  EXPECT_THROW(lft_lower(P, K, 1, -1), InvalidInput);
  EXPECT_THROW(lft_lower(P, StateSpace::gain(Matrix::Ones(2, 1)), 1, 1), InvalidInput);
  EXPECT_THROW(lft_lower(P, StateSpace::gain(Matrix::Ones(1, 1), 0.5), 1, 1), InvalidInput);
}

TEST(LftUpper, MatchesRedhefferFormula) {
  // P: inputs [w_delta (2); w (3)], outputs [z_delta (2); z (1)].
  const Index nwd = 2, nw = 3, nzd = 2, nz = 1;
  const StateSpace P0 = random_system(4, nwd + nw, nzd + nz, 16);
  Matrix D = P0.D();
  D.topLeftCorner(nzd, nwd) *= 0.3;
  const StateSpace P(P0.A(), P0.B(), P0.C(), D);
  const StateSpace Delta = random_system(2, nzd, nwd, 17);
  const StateSpace closed = lft_upper(P, Delta, nzd, nwd);
  EXPECT_EQ(closed.num_states(), 6);
  EXPECT_EQ(closed.num_inputs(), nw);
  EXPECT_EQ(closed.num_outputs(), nz);
  for (const Complex s : kPoints) {
    const ComplexMatrix H = transfer(P, s), Dh = transfer(Delta, s);
    const ComplexMatrix P11 = H.topLeftCorner(nzd, nwd), P12 = H.topRightCorner(nzd, nw);
    const ComplexMatrix P21 = H.bottomLeftCorner(nz, nwd), P22 = H.bottomRightCorner(nz, nw);
    const ComplexMatrix expected =
        P22 + P21 * Dh * (identity(nzd) - P11 * Dh).partialPivLu().solve(P12);
    EXPECT_LE(relative_error(transfer(closed, s), expected), transfer_tolerance(closed, s)) << s;
  }
  // Ill-posed: D11 DDelta = I.
  const StateSpace Pi(P.A(), P.B(), P.C(),
                      (Matrix(3, 5) << 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0).finished());
  EXPECT_THROW(lft_upper(Pi, StateSpace::gain(Matrix::Identity(2, 2)), 2, 2), InvalidInput);
  EXPECT_THROW(lft_upper(P, Delta, 2, 3), InvalidInput);  // Delta has 2 outputs, not 3
}

TEST(Inverse, ProductWithInverseIsIdentity) {
  const StateSpace g0 = random_system(4, 3, 3, 18);
  // D = I + small: well conditioned, so the inverse's poles (eig(A - B D^-1 C)) are generic.
  const StateSpace g(g0.A(), g0.B(), g0.C(), Matrix::Identity(3, 3) + 0.2 * g0.D());
  const StateSpace gi = inverse(g);
  for (const Complex s : kPoints) {
    const double tol = transfer_tolerance(g, s) + transfer_tolerance(gi, s);
    EXPECT_LE(relative_error(transfer(g * gi, s), identity(3)), tol) << s;
    EXPECT_LE(relative_error(transfer(gi * g, s), identity(3)), tol) << s;
    EXPECT_LE(relative_error(transfer(gi, s), transfer(g, s).inverse()), tol) << s;
  }
  // Names swap: the inverse maps g's outputs to g's inputs.
  EXPECT_EQ(gi.input_names(), g.output_names());
}

TEST(Inverse, RejectsSingularOrNonSquareFeedthrough) {
  const StateSpace g0 = random_system(2, 2, 2, 19);
  Matrix D(2, 2);
  D << 1, 2, 2, 4;  // rank 1
  try {
    inverse(StateSpace(g0.A(), g0.B(), g0.C(), D));
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("inverse: D is singular (rcond"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(inverse(random_system(2, 2, 3, 20)), InvalidInput);
}

TEST(Transpose, GivesTransposedTransferFunction) {
  const StateSpace g = random_system(4, 2, 3, 21);
  const StateSpace gt = transpose(g);
  EXPECT_EQ(gt.num_inputs(), 3);
  EXPECT_EQ(gt.num_outputs(), 2);
  for (const Complex s : kPoints) {
    EXPECT_LE(relative_error(transfer(gt, s), transfer(g, s).transpose()),
              transfer_tolerance(g, s));
  }
  EXPECT_EQ(transpose(transpose(g)).A(), g.A());
}

TEST(SimilarityTransform, PreservesTransferFunctionAndMapsStates) {
  const StateSpace g = random_system(5, 2, 3, 22);
  // T = I + moderate perturbation: cond(T) ~ 10, so the transform loses ~1 digit.
  const Matrix T = Matrix::Identity(5, 5) + 0.3 * random_matrix(5, 5, 23);
  const StateSpace gz = similarity_transform(g, T);
  // x = T z: T A_z = A T and T B_z = B, C_z = C T.
  const double cond_T = T.norm() * T.inverse().norm();
  EXPECT_LE((T * gz.A() - g.A() * T).norm(), 10 * kEps * cond_T * g.A().norm() * T.norm());
  EXPECT_LE((T * gz.B() - g.B()).norm(), 10 * kEps * cond_T * g.B().norm());
  EXPECT_EQ(gz.C(), g.C() * T);
  for (const Complex s : kPoints) {
    EXPECT_LE(relative_error(transfer(gz, s), transfer(g, s)), cond_T * transfer_tolerance(g, s));
  }
  EXPECT_THROW(similarity_transform(g, Matrix::Identity(4, 4)), InvalidInput);
  EXPECT_THROW(similarity_transform(g, Matrix::Zero(5, 5)), InvalidInput);
}

TEST(Balance, ReducesNormWithPowerOfTwoScalingAndPreservesTransfer) {
  const StateSpace g0 = random_system(6, 2, 2, 24);
  // Spoil the scaling by a diagonal similarity spanning 12 orders of magnitude.
  Vector spoil(6);
  spoil << 1e-6, 1e-3, 1.0, 1e2, 1e4, 1e6;
  const StateSpace g = similarity_transform(g0, spoil.asDiagonal().toDenseMatrix());
  const BalanceResult balanced = balance(g);
  ASSERT_EQ(balanced.scaling.size(), 6);
  EXPECT_GT(balanced.sweeps, 0);
  // Power-of-2 scaling: the balanced entries are the exact scaled originals.
  for (Index i = 0; i < 6; ++i) {
    int exponent = 0;
    EXPECT_EQ(std::frexp(balanced.scaling(i), &exponent), 0.5) << balanced.scaling(i);
    for (Index j = 0; j < 6; ++j) {
      EXPECT_EQ(balanced.system.A()(i, j), g.A()(i, j) * balanced.scaling(j) / balanced.scaling(i));
    }
    EXPECT_EQ(balanced.system.B().row(i), g.B().row(i) / balanced.scaling(i));
    EXPECT_EQ(balanced.system.C().col(i), g.C().col(i) * balanced.scaling(i));
  }
  EXPECT_EQ(balanced.system.D(), g.D());
  // The spoiled norm is ~1e6 times the original's; balancing must undo most of it.
  EXPECT_GT(balanced.norm_before, 1e4 * balanced.norm_after);
  // ...and land within the factor-2 grid of the unspoiled model's norm (up to the
  // 4x a power-of-2 equilibrium can differ from any other per state).
  EXPECT_LT(balanced.norm_after, 4.0 * balance(g0).norm_before);
  // Exact scaling: H(s) changes only by the rounding of the evaluation itself.
  for (const Complex s : kPoints) {
    EXPECT_LE(relative_error(transfer(balanced.system, s), transfer(g0, s)),
              transfer_tolerance(balanced.system, s));
  }
  // The iteration stopped because no factor helped: balancing again changes nothing.
  const BalanceResult again = balance(balanced.system);
  EXPECT_EQ(again.scaling, Vector::Ones(6));
  EXPECT_EQ(again.sweeps, 1);
}

// Sum over states of the off-diagonal 1-norms of row i and column i of [A B; C 0]
// (the quantity balance() reduces), computed independently.
double balancing_measure(const Matrix& A, const Matrix& B, const Matrix& C) {
  double total = 0.0;
  for (Index i = 0; i < A.rows(); ++i) {
    total += A.col(i).lpNorm<1>() + A.row(i).lpNorm<1>() - 2.0 * std::abs(A(i, i)) +
             B.row(i).lpNorm<1>() + C.col(i).lpNorm<1>();
  }
  return total;
}

#ifdef KESTREL_HAVE_SLICOT
TEST(Balance, ReachesTheReductionOfSlicotTb01id) {
  for (std::uint64_t seed : {70u, 71u, 72u, 73u}) {
    const Index n = 8, m = 3, p = 2;
    const StateSpace g0 = random_system(n, m, p, seed);
    Vector spoil(n);
    for (Index i = 0; i < n; ++i) spoil(i) = std::pow(10.0, double(i) - 4.0);
    const StateSpace g = similarity_transform(g0, spoil.asDiagonal().toDenseMatrix());
    const BalanceResult ours = balance(g);
    EXPECT_DOUBLE_EQ(ours.norm_before, balancing_measure(g.A(), g.B(), g.C()));
    EXPECT_DOUBLE_EQ(ours.norm_after,
                     balancing_measure(ours.system.A(), ours.system.B(), ours.system.C()));
    Matrix A = g.A(), B = g.B(), C = g.C();
    Vector scale(n);
    const int ni = int(n), mi = int(m), pi = int(p);
    double maxred = 0.0;  // default 10 (only used for zero rows/columns)
    int info = -1;
    tb01id_("A", &ni, &mi, &pi, &maxred, A.data(), &ni, B.data(), &ni, C.data(), &pi, scale.data(),
            &info, 1);
    ASSERT_EQ(info, 0);
    const double reference = balancing_measure(A, B, C);
    // Both are power-of-2 Parlett-Reinsch equilibria; they may differ per state by
    // the factor-2 grid, so ours must be within 2x of the reference.
    EXPECT_LE(ours.norm_after, 2.0 * reference) << "seed " << seed;
    EXPECT_GT(ours.norm_before, 1e3 * reference) << "seed " << seed;
  }
}
#endif

TEST(Balance, HandlesStaticGainsAndDecoupledStates) {
  const BalanceResult gain = balance(StateSpace::gain(Matrix::Ones(2, 3)));
  EXPECT_EQ(gain.scaling.size(), 0);
  EXPECT_EQ(gain.system.D(), Matrix::Ones(2, 3));
  // State 1 has no coupling out (zero column of [A; C] off the diagonal): left alone.
  Matrix A(2, 2);
  A << -1, 1e8, 0, -2;
  const StateSpace g(A, (Matrix(2, 1) << 0, 1).finished(), (Matrix(1, 2) << 0, 1).finished(),
                     Matrix::Zero(1, 1));
  const BalanceResult b = balance(g);
  EXPECT_EQ(b.scaling(0), 1.0);
  EXPECT_LE(b.norm_after, b.norm_before);
  for (const Complex s : kPoints) {
    EXPECT_LE(relative_error(transfer(b.system, s), transfer(g, s)), transfer_tolerance(g, s));
  }
}

// Every entry of the balanced system is the exact power-of-2 rescaling of the original, and
// no nonzero entry became zero (underflow) or infinite (overflow).
void expect_exact_scaling(const StateSpace& g, const BalanceResult& b) {
  for (Index i = 0; i < g.num_states(); ++i) {
    for (Index j = 0; j < g.num_states(); ++j) {
      const double expected =
          i == j ? g.A()(i, i)
                 : std::ldexp(g.A()(i, j), std::ilogb(b.scaling(j)) - std::ilogb(b.scaling(i)));
      EXPECT_EQ(b.system.A()(i, j), expected) << "A(" << i << ", " << j << ")";
    }
    for (Index j = 0; j < g.num_inputs(); ++j) {
      EXPECT_EQ(b.system.B()(i, j), std::ldexp(g.B()(i, j), -std::ilogb(b.scaling(i))));
    }
    for (Index j = 0; j < g.num_outputs(); ++j) {
      EXPECT_EQ(b.system.C()(j, i), std::ldexp(g.C()(j, i), std::ilogb(b.scaling(i))));
    }
  }
}

TEST(Balance, KeepsADiagonalThreeHundredDecadesBelowTheOther) {
  // Issue 18: h2_norm of A = diag(-1e300, -1), B = [1e150; 1] balances the time-scaled
  // A = diag(-1, -1e-300), B = [1; 1e-150]; A(2, 2) came back as -0 (column times f, then row
  // divided by f, underflowed), and h2_norm saw an unstable pole at 0.
  Matrix A(2, 2), B(2, 1), C(1, 2);
  A << -1.0, 0.0, 0.0, -1e-300;
  B << 1.0, 1e-150;
  C << 1.0, 1.0;
  const StateSpace g(A, B, C, Matrix::Zero(1, 1));
  const BalanceResult b = balance(g);
  EXPECT_EQ(b.system.A()(0, 0), -1.0);
  EXPECT_EQ(b.system.A()(1, 1), -1e-300);
  expect_exact_scaling(g, b);
}

TEST(Balance, SeesOffDiagonalEntriesBesideAHugeDiagonal) {
  // The off-diagonal norm was ||column||_1 - |A_ii|: beside A_00 = -1e300 the column's 1e20
  // cancelled to 0, the state counted as decoupled and was never scaled.
  Matrix A(2, 2), B(2, 1), C(1, 2);
  A << -1e300, 1.0, 1e20, -1.0;
  B << 1.0, 1.0;
  C << 1.0, 1.0;
  const StateSpace g(A, B, C, Matrix::Zero(1, 1));
  const BalanceResult b = balance(g);
  // State 0: column 1e20 + 1, row 1 + 1; state 1: column 1 + 1, row 1e20 + 1.
  EXPECT_DOUBLE_EQ(b.norm_before, 2.0 * (1e20 + 1.0) + 4.0);
  EXPECT_LT(b.norm_after, 1e-8 * b.norm_before);
  EXPECT_EQ(b.system.A()(0, 0), -1e300);
  expect_exact_scaling(g, b);
}

TEST(Balance, ExtremeSimilaritySpoilsAreUndoneExactly) {
  // Diagonal similarities with entries from 1e-150 to 1e150 (fixed seeds) push the entries of
  // [A B; C 0] toward both ends of the double range; balancing must stay exact (no entry
  // leaves [2 SFMIN / eps, eps / (2 SFMIN)]) and still undo most of the spoil.
  const double small = 2.0 * std::numeric_limits<double>::min() / kEps;
  for (std::uint64_t seed : {81u, 82u, 83u}) {
    const Index n = 5;
    const StateSpace g0 = random_system(n, 2, 2, seed);
    Vector spoil(n);
    for (Index i = 0; i < n; ++i) spoil(i) = std::pow(10.0, -150.0 + 75.0 * double(i));
    // x = T z by hand (similarity_transform refuses a T with rcond 1e-300).
    const StateSpace g(spoil.cwiseInverse().asDiagonal() * g0.A() * spoil.asDiagonal(),
                       spoil.cwiseInverse().asDiagonal() * g0.B(), g0.C() * spoil.asDiagonal(),
                       g0.D());
    const BalanceResult b = balance(g);
    expect_exact_scaling(g, b);
    for (const Matrix* M : {&b.system.A(), &b.system.B(), &b.system.C()}) {
      for (Index k = 0; k < M->size(); ++k) {
        const double x = std::abs(M->data()[k]);
        if (x != 0.0) {
          EXPECT_GE(x, small) << "seed " << seed;
          EXPECT_LE(x, 1.0 / small) << "seed " << seed;
        }
      }
    }
    EXPECT_LT(b.norm_after, 1e-100 * b.norm_before) << "seed " << seed;
    for (const Complex s : kPoints) {
      EXPECT_LE(relative_error(transfer(b.system, s), transfer(g0, s)),
                1e3 * transfer_tolerance(g0, s))
          << "seed " << seed;
    }
  }
}

TEST(Concatenation, AppendHorzcatVertcatBlockStructure) {
  const StateSpace g1 = random_system(2, 2, 3, 25);
  const StateSpace g2 = random_system(3, 1, 3, 26);
  const StateSpace g3 = random_system(1, 2, 1, 27);
  const StateSpace a = append(g1, g2), h = horzcat(g1, g2), v = vertcat(g1, g3);
  EXPECT_EQ(a.input_names(), (std::vector<std::string>{"u1", "u2", "u3"}));
  EXPECT_EQ(v.output_names(), (std::vector<std::string>{"y1", "y2", "y3", "y4"}));
  for (const Complex s : kPoints) {
    const ComplexMatrix h1 = transfer(g1, s), h2 = transfer(g2, s), h3 = transfer(g3, s);
    ComplexMatrix diag = ComplexMatrix::Zero(6, 3);
    diag.topLeftCorner(3, 2) = h1;
    diag.bottomRightCorner(3, 1) = h2;
    EXPECT_LE(relative_error(transfer(a, s), diag), transfer_tolerance(a, s));
    EXPECT_LE(relative_error(transfer(h, s), (ComplexMatrix(3, 3) << h1, h2).finished()),
              transfer_tolerance(h, s));
    EXPECT_LE(relative_error(transfer(v, s), (ComplexMatrix(4, 2) << h1, h3).finished()),
              transfer_tolerance(v, s));
  }
  EXPECT_THROW(horzcat(g1, g3), InvalidInput);  // 3 vs 1 outputs
  EXPECT_THROW(vertcat(g1, g2), InvalidInput);  // 2 vs 1 inputs
}

TEST(Names, CustomNamesAreCarriedAndSelectedByName) {
  const StateSpace p0 = random_system(3, 2, 2, 28);
  const StateSpace plant(p0.A(), p0.B(), p0.C(), p0.D(), 0.0, {"force", "torque"},
                         {"position", "angle"});
  const StateSpace sensor = StateSpace::gain(Matrix::Identity(2, 2));
  EXPECT_EQ((sensor * plant).input_names(), plant.input_names());
  EXPECT_EQ((plant * sensor).output_names(), plant.output_names());
  const StateSpace both = append(plant, sensor);
  EXPECT_EQ(both.input_names(), (std::vector<std::string>{"force", "torque", "u1", "u2"}));
  const StateSpace sub = select_by_name(plant, {"angle"}, {"torque", "force"});
  EXPECT_EQ(sub.output_names(), (std::vector<std::string>{"angle"}));
  EXPECT_EQ(sub.input_names(), (std::vector<std::string>{"torque", "force"}));
  for (const Complex s : kPoints) {
    const ComplexMatrix H = transfer(plant, s);
    const ComplexMatrix expected = (ComplexMatrix(1, 2) << H(1, 1), H(1, 0)).finished();
    EXPECT_LE(relative_error(transfer(sub, s), expected), transfer_tolerance(plant, s));
  }
  EXPECT_THROW(select_by_name(plant, {"speed"}, {}), InvalidInput);
  // A name that occurs twice is ambiguous.
  const StateSpace dup(p0.A(), p0.B(), p0.C(), p0.D(), 0.0, {"a", "a"}, {"b", "c"});
  EXPECT_THROW(select_by_name(dup, {"b"}, {"a"}), InvalidInput);
}

TEST(Select, ByIndexWithRepeatsAndRangeChecks) {
  const StateSpace g = random_system(3, 3, 2, 29);
  const StateSpace sub = select(g, {1, 1, 0}, {2});
  EXPECT_EQ(sub.num_states(), 3);
  for (const Complex s : kPoints) {
    const ComplexMatrix H = transfer(g, s);
    const ComplexMatrix expected = (ComplexMatrix(3, 1) << H(1, 2), H(1, 2), H(0, 2)).finished();
    EXPECT_LE(relative_error(transfer(sub, s), expected), transfer_tolerance(g, s));
  }
  EXPECT_THROW(select(g, {2}, {0}), InvalidInput);
  EXPECT_THROW(select(g, {0}, {-1}), InvalidInput);
  const StateSpace none = select(g, {}, {0, 1});
  EXPECT_EQ(none.num_outputs(), 0);
  EXPECT_EQ(none.num_inputs(), 2);
}

TEST(StaticGains, EveryOperationMatchesMatrixAlgebra) {
  const Matrix G = random_matrix(2, 2, 30), K = 0.2 * random_matrix(2, 2, 31);
  const StateSpace g = StateSpace::gain(G), k = StateSpace::gain(K);
  const Matrix I = Matrix::Identity(2, 2);
  const double tol = 1e2 * kEps * (1.0 / G.partialPivLu().rcond());
  EXPECT_TRUE((g * k).is_static());
  EXPECT_LE(kestrel::testing::relative_difference((g * k).D(), G * K), tol);
  EXPECT_LE(kestrel::testing::relative_difference((g + k).D(), G + K), tol);
  EXPECT_LE(kestrel::testing::relative_difference(feedback(g, k).D(), G * (I + K * G).inverse()),
            tol);
  EXPECT_LE(kestrel::testing::relative_difference(inverse(g).D(), G.inverse()), tol);
  EXPECT_EQ(transpose(g).D(), G.transpose());
  EXPECT_EQ(append(g, k).D().bottomRightCorner(2, 2), K);
  EXPECT_EQ(similarity_transform(g, Matrix(0, 0)).D(), G);
  EXPECT_EQ(select(g, {1}, {0}).D()(0, 0), G(1, 0));
  // Static LFT: P = [P11 P12; P21 P22] closed by K.
  const Matrix P = random_matrix(4, 4, 32) * 0.3;
  const StateSpace closed = lft_lower(StateSpace::gain(P), k, 2, 2);
  const Matrix expected =
      P.topLeftCorner(2, 2) + P.topRightCorner(2, 2) * K *
                                  (I - P.bottomRightCorner(2, 2) * K).inverse() *
                                  P.bottomLeftCorner(2, 2);
  EXPECT_LE(kestrel::testing::relative_difference(closed.D(), expected), 1e3 * kEps);
  EXPECT_TRUE(closed.is_static());
}

TEST(SampleTimes, MismatchesAreRejectedAndDiscreteAlgebraWorks) {
  const StateSpace c = random_system(2, 2, 2, 33);
  const StateSpace d = random_system(2, 2, 2, 34, 0.1);
  const StateSpace d2 = random_system(2, 2, 2, 35, 0.2);
  EXPECT_THROW(series(c, d), InvalidInput);
  EXPECT_THROW(parallel(d, d2), InvalidInput);
  EXPECT_THROW(feedback(c, d), InvalidInput);
  EXPECT_THROW(append(c, d), InvalidInput);
  EXPECT_THROW(horzcat(c, d), InvalidInput);
  EXPECT_THROW(vertcat(c, d), InvalidInput);
  EXPECT_THROW(lft_lower(c, StateSpace::gain(Matrix::Ones(1, 1), 0.1), 1, 1), InvalidInput);
  EXPECT_THROW(lft_upper(c, StateSpace::gain(Matrix::Ones(1, 1), 0.1), 1, 1), InvalidInput);
  try {
    series(c, d);
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "series: sample times differ (0 vs 0.1)");
  }
  // Discrete models: the same algebra holds for H(z) = C (zI - A)^-1 B + D.
  const StateSpace dd = random_system(3, 2, 2, 36, 0.1);
  const StateSpace closed = feedback(d, dd);
  EXPECT_EQ(closed.sample_time(), 0.1);
  for (const Complex z : {Complex(std::cos(0.3), std::sin(0.3)), Complex(-0.5, 0.9)}) {
    const ComplexMatrix G = transfer(d, z), K = transfer(dd, z);
    const ComplexMatrix expected = G * (identity(2) + K * G).inverse();
    EXPECT_LE(relative_error(transfer(closed, z), expected), transfer_tolerance(closed, z));
    EXPECT_LE(relative_error(transfer(dd * d, z), K * G), transfer_tolerance(dd * d, z));
  }
}

TEST(Dimensions, MismatchesNameTheOperationAndSizes) {
  const StateSpace g1 = random_system(2, 2, 3, 37);
  try {
    series(g1, random_system(2, 2, 1, 38));
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "series: expected inputs of g2 = 3 (outputs of g1), got 2");
  }
  try {
    feedback(g1, random_system(1, 2, 2, 38));
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "feedback: expected inputs of k = 3 (outputs of g), got 2");
  }
  EXPECT_THROW(parallel(g1, random_system(2, 1, 3, 39)), InvalidInput);
  EXPECT_THROW(parallel(g1, random_system(2, 2, 2, 39)), InvalidInput);
}

}  // namespace
}  // namespace kestrel::lti
