#include "kestrel/lti/discretization.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <unsupported/Eigen/MatrixFunctions>

#include "kestrel/lti/analysis.hpp"
#include "test_support.hpp"
#include "transfer_eval.hpp"

namespace kestrel::lti {
namespace {

using testing::evaluate_transfer;
using testing::random_matrix;
using testing::random_stable_matrix;
using testing::relative_difference;
using Method = DiscretizationMethod;

StateSpace random_continuous(Index n, Index m, Index p, std::uint64_t seed) {
  return StateSpace(random_stable_matrix(n, seed), random_matrix(n, m, seed + 10),
                    random_matrix(p, n, seed + 20), random_matrix(p, m, seed + 30));
}

StateSpace first_order(double a) {
  return StateSpace(Matrix::Constant(1, 1, -a), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                    Matrix::Zero(1, 1));
}

TEST(C2d, ZohOfFirstOrderLagMatchesClosedForm) {
  // 1/(s + a) -> Ad = e^{-a Ts}, Bd = (1 - e^{-a Ts}) / a; expm is accurate to a few ulps here.
  const double a = 2.5, Ts = 0.1;
  const StateSpace d = c2d(first_order(a), Ts, Method::kZoh);
  EXPECT_TRUE(d.is_discrete());
  EXPECT_EQ(d.sample_time(), Ts);
  EXPECT_NEAR(d.A()(0, 0), std::exp(-a * Ts), 1e-15);
  EXPECT_NEAR(d.B()(0, 0), (1.0 - std::exp(-a * Ts)) / a, 1e-15);
  EXPECT_EQ(d.C()(0, 0), 1.0);
  EXPECT_EQ(d.D()(0, 0), 0.0);
}

TEST(C2d, ZohIsStepInvariantOnRandomSystems) {
  // Independent formula for invertible A: Bd = A^-1 (Ad - I) B, Ad = expm(A Ts).
  // A has eigenvalues in [-10, -0.1] with cond(V) ~ 3: cond(A) <~ 1e3, so 1e-10 is
  // several hundred times the expected rounding.
  for (std::uint64_t seed : {1u, 2u, 3u, 4u}) {
    const StateSpace sys = random_continuous(5, 2, 3, 100 * seed);
    const double Ts = 0.05;
    const StateSpace d = c2d(sys, Ts);
    const Matrix Ad = (sys.A() * Ts).exp();
    EXPECT_LT(relative_difference(d.A(), Ad), 1e-12) << "seed " << seed;
    const Matrix Bd = sys.A().partialPivLu().solve((Ad - Matrix::Identity(5, 5)) * sys.B());
    EXPECT_LT(relative_difference(d.B(), Bd), 1e-10) << "seed " << seed;
    EXPECT_EQ(d.C(), sys.C());
    EXPECT_EQ(d.D(), sys.D());
  }
}

TEST(C2d, ZohAndTustinRoundTripThroughD2c) {
  // |Im(lambda) Ts| <= 20 * 0.05 = 1 < pi, so the principal logarithm inverts expm.
  for (std::uint64_t seed : {11u, 12u, 13u, 14u, 15u}) {
    const StateSpace sys = random_continuous(6, 2, 3, 1000 * seed);
    for (Method method : {Method::kZoh, Method::kTustin}) {
      const StateSpace back = d2c(c2d(sys, 0.05, method), method);
      EXPECT_FALSE(back.is_discrete());
      EXPECT_LT(relative_difference(back.A(), sys.A()), 1e-10) << "seed " << seed;
      EXPECT_LT(relative_difference(back.B(), sys.B()), 1e-10) << "seed " << seed;
      EXPECT_LT(relative_difference(back.C(), sys.C()), 1e-10) << "seed " << seed;
      EXPECT_LT(relative_difference(back.D(), sys.D()), 1e-10) << "seed " << seed;
    }
  }
}

TEST(C2d, PrewarpedTustinRoundTripsWithTheSameFrequency) {
  const StateSpace sys = random_continuous(4, 1, 2, 77);
  DiscretizationOptions options;
  options.prewarp_frequency = 12.0;
  const StateSpace back = d2c(c2d(sys, 0.1, Method::kTustin, options), Method::kTustin, options);
  EXPECT_LT(relative_difference(back.A(), sys.A()), 1e-12);
  EXPECT_LT(relative_difference(back.B(), sys.B()), 1e-12);
  EXPECT_LT(relative_difference(back.C(), sys.C()), 1e-12);
  EXPECT_LT(relative_difference(back.D(), sys.D()), 1e-12);
}

TEST(C2d, PrewarpedTustinMatchesTheContinuousResponseAtTheWarpFrequency) {
  const StateSpace sys = random_continuous(5, 2, 2, 31);
  const double Ts = 0.1, w = 0.6 * std::numbers::pi / Ts;
  DiscretizationOptions options;
  options.prewarp_frequency = w;
  const StateSpace d = c2d(sys, Ts, Method::kTustin, options);
  const ComplexMatrix Gc = evaluate_transfer(sys, Complex(0.0, w));
  const ComplexMatrix Gd = evaluate_transfer(d, std::exp(Complex(0.0, w * Ts)));
  // The identity is exact; rounding is amplified only by cond(jwI - A) (eigenvalues away from jw).
  EXPECT_LT(relative_difference(Gd, Gc), 1e-12);
  // Without prewarping the same frequency is visibly warped: the test can fail.
  const StateSpace plain = c2d(sys, Ts, Method::kTustin);
  EXPECT_GT(relative_difference(evaluate_transfer(plain, std::exp(Complex(0.0, w * Ts))), Gc),
            1e-3);
}

TEST(C2d, FohOfIntegratorAndDoubleIntegratorMatchKnownTransferFunctions) {
  const double Ts = 0.2;
  // 1/s -> Ts/2 (z + 1)/(z - 1): Ad = 1, Bd = Ts, Cd = 1, Dd = Ts/2 (exact in binary).
  const StateSpace integrator(Matrix::Zero(1, 1), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                              Matrix::Zero(1, 1));
  const StateSpace d1 = c2d(integrator, Ts, Method::kFoh);
  EXPECT_NEAR(d1.A()(0, 0), 1.0, 1e-15);
  EXPECT_NEAR(d1.B()(0, 0), Ts, 1e-15);
  EXPECT_NEAR(d1.C()(0, 0), 1.0, 1e-15);
  EXPECT_NEAR(d1.D()(0, 0), Ts / 2.0, 1e-15);
  // 1/s^2 -> Ts^2/6 (z^2 + 4 z + 1)/(z - 1)^2 at points away from z = 1.
  Matrix A(2, 2), B(2, 1), C(1, 2);
  A << 0, 1, 0, 0;
  B << 0, 1;
  C << 1, 0;
  const StateSpace d2 = c2d(StateSpace(A, B, C, Matrix::Zero(1, 1)), Ts, Method::kFoh);
  for (Complex z : {Complex(0.3, 0.8), Complex(-0.5, 0.1), Complex(2.0, -1.0)}) {
    const Complex expected = Ts * Ts / 6.0 * (z * z + 4.0 * z + 1.0) / ((z - 1.0) * (z - 1.0));
    EXPECT_LT(std::abs(evaluate_transfer(d2, z)(0, 0) - expected), 1e-14 * std::abs(expected));
  }
}

TEST(C2d, EveryMethodPreservesTheDcGain) {
  // zoh and foh reproduce constant inputs exactly; tustin maps s = 0 to z = 1.
  const StateSpace sys = random_continuous(5, 2, 3, 9);
  const Matrix G0 = dc_gain(sys).gain;
  for (Method method : {Method::kZoh, Method::kFoh, Method::kTustin}) {
    const DcGainResult d = dc_gain(c2d(sys, 0.05, method));
    EXPECT_EQ(d.status, DcGainStatus::kFinite);
    // (I - Ad) ~ Ts A is as well conditioned as A (cond <~ 1e3).
    EXPECT_LT(relative_difference(d.gain, G0), 1e-10);
  }
}

TEST(C2d, StaticGainsAndSignalNamesCarryOver) {
  Matrix D(2, 1);
  D << 1.5, -2.0;
  for (Method method : {Method::kZoh, Method::kFoh, Method::kTustin}) {
    const StateSpace d = c2d(StateSpace::gain(D), 0.01, method);
    EXPECT_TRUE(d.is_static());
    EXPECT_EQ(d.sample_time(), 0.01);
    EXPECT_EQ(d.D(), D);
  }
  const StateSpace c = d2c(StateSpace::gain(D, 0.5));
  EXPECT_FALSE(c.is_discrete());
  EXPECT_EQ(c.D(), D);
  StateSpace named = random_continuous(2, 1, 1, 5);
  named.set_input_names({"force"});
  named.set_output_names({"position"});
  const StateSpace d = c2d(named, 0.1, Method::kFoh);
  EXPECT_EQ(d.input_names(), named.input_names());
  EXPECT_EQ(d.output_names(), named.output_names());
}

TEST(C2d, RejectsBadInput) {
  const StateSpace sys = first_order(1.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(c2d(sys, 0.0), InvalidInput);
  EXPECT_THROW(c2d(sys, -0.1), InvalidInput);
  EXPECT_THROW(c2d(sys, nan), InvalidInput);
  EXPECT_THROW(c2d(sys, std::numeric_limits<double>::infinity()), InvalidInput);
  EXPECT_THROW(c2d(c2d(sys, 0.1), 0.1), InvalidInput);
  DiscretizationOptions options;
  for (double w : {nan, -1.0, std::numbers::pi / 0.1, 100.0}) {
    options.prewarp_frequency = w;
    EXPECT_THROW(c2d(sys, 0.1, Method::kTustin, options), InvalidInput) << "w = " << w;
  }
  options.prewarp_frequency = 1.0;
  EXPECT_THROW(c2d(sys, 0.1, Method::kZoh, options), InvalidInput);
  try {
    c2d(sys, -1.0);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "Ts: expected a positive finite sample time, got -1");
  }
  // A pole at s = 2/Ts maps to z = infinity.
  EXPECT_THROW(c2d(first_order(-20.0), 0.1, Method::kTustin), InvalidInput);
}

TEST(D2c, RejectsContinuousModelsFohAndModelsOutsideTheDomain) {
  EXPECT_THROW(d2c(first_order(1.0)), InvalidInput);
  const StateSpace d(Matrix::Constant(1, 1, 0.5), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                     Matrix::Zero(1, 1), 0.1);
  EXPECT_THROW(d2c(d, Method::kFoh), InvalidInput);
  // Negative real and zero eigenvalues have no real logarithm.
  for (double pole : {-0.5, 0.0}) {
    const StateSpace bad(Matrix::Constant(1, 1, pole), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                         Matrix::Zero(1, 1), 0.1);
    try {
      d2c(bad, Method::kZoh);
      FAIL() << "expected InvalidInput for pole " << pole;
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("negative real axis"), std::string::npos) << e.what();
    }
  }
  // z = -1 maps to s = infinity under tustin; a complex pair near -1 is fine for zoh.
  const StateSpace minus_one(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                             Matrix::Zero(1, 1), 0.1);
  EXPECT_THROW(d2c(minus_one, Method::kTustin), InvalidInput);
  Matrix pair(2, 2);
  pair << -0.9, 0.2, -0.2, -0.9;
  const StateSpace oscillating(pair, Matrix::Ones(2, 1), Matrix::Ones(1, 2), Matrix::Zero(1, 1),
                               0.1);
  const StateSpace back = d2c(oscillating, Method::kZoh);
  EXPECT_LT(relative_difference(c2d(back, 0.1).A(), pair), 1e-13);
  DiscretizationOptions options;
  options.prewarp_frequency = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(d2c(d, Method::kTustin, options), InvalidInput);
}

// ---- Extreme scales (issue 18): stiff poles, huge and tiny a Ts, overflow. ----

using Real = long double;
constexpr double kEps = std::numeric_limits<double>::epsilon();

StateSpace scalar_lag(double a) {  // a / (s + a): DC gain 1 at every scale
  return StateSpace(Matrix::Constant(1, 1, -a), Matrix::Constant(1, 1, a), Matrix::Ones(1, 1),
                    Matrix::Zero(1, 1));
}

// phi2(-x) = (e^-x - 1 + x) / x^2 in long double, by its series where the formula cancels.
Real phi2_of_minus(Real x) {
  if (x > 0.1L) return (std::expm1(-x) + x) / (x * x);
  Real term = 0.5L, sum = 0.0L;  // sum_k (-x)^k / (k+2)!
  for (int k = 0; k < 30; ++k) {
    sum += term;
    term *= -x / Real(k + 3);
  }
  return sum;
}

// |computed - exact| <= rel |exact| + abs, with the numbers in the failure message.
::testing::AssertionResult near_relative(double computed, Real exact, double rel, double abs) {
  const Real error = std::abs(Real(computed) - exact);
  if (error <= Real(rel) * std::abs(exact) + Real(abs)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "computed " << computed << ", exact " << static_cast<double>(exact)
         << ", relative error " << static_cast<double>(error / std::abs(exact));
}

constexpr double kTiny = 1e-300;  // absolute floor: e^{-x} is subnormal or 0 beyond x ~ 708

TEST(C2d, ZohOfAStiffPoleKeepsTheDcGain) {
  // Issue 18: Bd was 0.996 at a = 1e15 and 6.6e-112 at a = 1e20 (squaring the augmented
  // matrix squared the rounding of its identity block 2^50 and 2^66 times).
  for (double a : {1e15, 1e20, 1e100, 1e300}) {
    const StateSpace d = c2d(scalar_lag(a), 1.0, Method::kZoh);
    EXPECT_EQ(d.A()(0, 0), 0.0) << "a = " << a;
    EXPECT_NEAR(d.B()(0, 0), 1.0, 4 * kEps) << "a = " << a;
  }
}

TEST(C2d, ScalarZohFohAndTustinMatchClosedFormsFromTinyToHugeATs) {
  // a / (s + a) with x = a Ts from 1e-16 to 1e300:
  //   zoh:    Ad = e^-x, Bd = 1 - e^-x;
  //   foh:    Ad = e^-x, Bd = (1 - e^-x)^2 / x, Dd = x phi2(-x)  (C = 1);
  //   tustin: y = x/2: Ad = (1 - y)/(1 + y), Bd = sqrt(Ts) a/(1 + y), Cd = sqrt(Ts)/(1 + y),
  //           Dd = y/(1 + y).
  // Each entry is a well-conditioned function of x except e^-x, whose condition number is x:
  // its tolerance grows with x (and it is checked absolutely once it underflows).
  int checked = 0;
  for (int ea = -10; ea <= 300; ea += 5) {
    for (double Ts : {1e-6, 1e-3, 1.0}) {
      const double a = std::pow(10.0, ea);
      const Real x = Real(a) * Real(Ts);
      const Real decay = std::exp(-x), rise = -std::expm1(-x);
      const std::string where = "a = " + std::to_string(a) + ", Ts = " + std::to_string(Ts);
      const double decay_tolerance = 16 * kEps * (1.0 + static_cast<double>(x));

      const StateSpace zoh = c2d(scalar_lag(a), Ts, Method::kZoh);
      EXPECT_TRUE(near_relative(zoh.A()(0, 0), decay, decay_tolerance, kTiny)) << where;
      EXPECT_TRUE(near_relative(zoh.B()(0, 0), rise, 16 * kEps, 0.0)) << where;

      const StateSpace foh = c2d(scalar_lag(a), Ts, Method::kFoh);
      EXPECT_TRUE(near_relative(foh.A()(0, 0), decay, decay_tolerance, kTiny)) << where;
      EXPECT_TRUE(near_relative(foh.B()(0, 0), rise * rise / x, 32 * kEps, 0.0)) << where;
      EXPECT_TRUE(near_relative(foh.D()(0, 0), x * phi2_of_minus(x), 32 * kEps, 0.0)) << where;

      const StateSpace tustin = c2d(scalar_lag(a), Ts, Method::kTustin);
      const Real y = x / 2, root = std::sqrt(Real(Ts));
      EXPECT_TRUE(near_relative(tustin.A()(0, 0), (1 - y) / (1 + y), 8 * kEps, 0.0)) << where;
      EXPECT_TRUE(near_relative(tustin.B()(0, 0), root * Real(a) / (1 + y), 8 * kEps, 0.0))
          << where;
      EXPECT_TRUE(near_relative(tustin.C()(0, 0), root / (1 + y), 8 * kEps, 0.0)) << where;
      EXPECT_TRUE(near_relative(tustin.D()(0, 0), y / (1 + y), 8 * kEps, 0.0)) << where;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 63 * 3);
}

TEST(C2d, ZohOfAStiffTriangularPairMatchesItsClosedForm) {
  // A = [-a 1; 0 -b], B = [0; 1]: e^{At} = [e^-at, (e^-bt - e^-at)/(a - b); 0, e^-bt],
  // Bd = [((1 - e^-bt)/b - (1 - e^-at)/a) / (a - b); (1 - e^-bt)/b]. One pole 1e15 times the
  // other: the slow entries must keep their digits beside the stiff one.
  const double b = 1.0, t = 0.1;
  for (double a : {1e6, 1e15, 1e20, 1e200}) {
    Matrix A(2, 2);
    A << -a, 1.0, 0.0, -b;
    const StateSpace sys(A, (Matrix(2, 1) << 0.0, 1.0).finished(), Matrix::Identity(2, 2),
                         Matrix::Zero(2, 1));
    const StateSpace d = c2d(sys, t, Method::kZoh);
    const Real ea = std::exp(-Real(a) * t), eb = std::exp(-Real(b) * t);
    const Real rise_a = -std::expm1(-Real(a) * t) / Real(a), rise_b = -std::expm1(-Real(b) * t);
    const std::string where = "a = " + std::to_string(a);
    EXPECT_TRUE(near_relative(d.A()(0, 0), ea, 16 * kEps * (1 + a * t), kTiny)) << where;
    EXPECT_TRUE(near_relative(d.A()(0, 1), (eb - ea) / (Real(a) - b), 64 * kEps, 0.0)) << where;
    EXPECT_EQ(d.A()(1, 0), 0.0);
    EXPECT_TRUE(near_relative(d.A()(1, 1), eb, 16 * kEps, 0.0)) << where;
    EXPECT_TRUE(near_relative(d.B()(0, 0), (rise_b / b - rise_a) / (Real(a) - b), 64 * kEps, 0.0))
        << where;
    EXPECT_TRUE(near_relative(d.B()(1, 0), rise_b / b, 16 * kEps, 0.0)) << where;
  }
}

TEST(C2d, ZohOfScaledDiagonalizableFamiliesMatchesLongDouble) {
  // A = V diag(-l1, -l2) V^-1 with a random well-conditioned V (fixed seeds), l1 = s,
  // l2 = r s over s = 1e-8..1e280: Ad = V e^{-l t} V^-1, Bd = V (1 - e^{-l t})/l V^-1 B in
  // long double. Relative Frobenius error <= 1e3 eps cond(V)^2 (1 + max l t): the exponential's
  // conditioning times the similarity's.
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    Matrix V = random_matrix(2, 2, seed);
    V += 2.0 * Matrix::Identity(2, 2);
    const Matrix Vinv = V.inverse();
    const double cond_v = V.norm() * Vinv.norm();
    const double r = std::pow(10.0, random_matrix(1, 1, seed + 1)(0, 0));  // ~1e-2..1e2
    const Matrix B = random_matrix(2, 1, seed + 2);
    for (int es = -8; es <= 280; es += 24) {
      const double s = std::pow(10.0, es), t = 0.01;
      const Real lambda[2] = {Real(s), Real(r) * Real(s)};
      Eigen::Matrix<Real, 2, 2> Ve = V.cast<Real>(), Vi = Ve.inverse(), expo, integral;
      expo.setZero();
      integral.setZero();
      for (int i = 0; i < 2; ++i) {
        expo(i, i) = std::exp(-lambda[i] * t);
        integral(i, i) = -std::expm1(-lambda[i] * t) / lambda[i];
      }
      const Matrix A =
          (Ve * Eigen::Matrix<Real, 2, 2>(Eigen::DiagonalMatrix<Real, 2>(-lambda[0], -lambda[1])) *
           Vi)
              .cast<double>();
      const StateSpace d =
          c2d(StateSpace(A, B, Matrix::Ones(1, 2), Matrix::Zero(1, 1)), t, Method::kZoh);
      const Matrix Ad = (Ve * expo * Vi).cast<double>();
      const Matrix Bd = (Ve * integral * Vi * B.cast<Real>()).cast<double>();
      const double x_max = std::max(1.0, std::max(s, r * s) * t);
      const double tol = 1e3 * kEps * cond_v * cond_v * x_max;
      const std::string where = "seed " + std::to_string(seed) + ", s = " + std::to_string(s);
      EXPECT_LE((d.A() - Ad).norm(), tol * std::max(Ad.norm(), kTiny)) << where;
      EXPECT_LT(relative_difference(d.B(), Bd), 1e3 * kEps * cond_v * cond_v) << where;
    }
  }
}

TEST(C2d, OverflowingResultsAreRejectedNamingTheCause) {
  // e^{1 * 1000} = 2e434 does not fit in a double.
  const StateSpace unstable(Matrix::Ones(1, 1), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                            Matrix::Zero(1, 1));
  for (Method method : {Method::kZoh, Method::kFoh}) {
    try {
      c2d(unstable, 1000.0, method);
      FAIL() << "expected InvalidInput";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("overflows"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("max Re lambda(A) = 1"), std::string::npos) << e.what();
    }
  }
  // tustin: (Ts/2) A = 2e308.
  try {
    c2d(scalar_lag(1e308), 4.0, Method::kTustin);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("(Ts/2) A overflows"), std::string::npos) << e.what();
  }
  // The same step is fine for a stable model: e^{-1000} underflows to 0 harmlessly.
  const StateSpace stable = c2d(scalar_lag(1.0), 1000.0, Method::kZoh);
  EXPECT_EQ(stable.A()(0, 0), 0.0);
  EXPECT_EQ(stable.B()(0, 0), 1.0);
}

TEST(D2c, ExtremeScalesRoundTripOrAreRejectedNamingTheOverflow) {
  // zoh round trip from a slow to a fast pole (Ad = e^-30 ~ 9e-14). Rounding Ad = e^{-a Ts}
  // to a double already perturbs log(Ad) by eps / (a Ts) relative: that bounds the round trip.
  for (double a : {1e-8, 1e-3, 1.0, 30.0}) {
    const StateSpace c = d2c(c2d(scalar_lag(a), 1.0, Method::kZoh), Method::kZoh);
    const double tolerance = 1e-13 + 4 * kEps / std::min(a, 1.0);
    EXPECT_NEAR(c.A()(0, 0) / -a, 1.0, tolerance) << "a = " << a;
    EXPECT_NEAR(c.B()(0, 0) / a, 1.0, tolerance) << "a = " << a;
  }
  // log(0.5) / 1e-310 = -6.9e309: no double holds it.
  const StateSpace tiny_step(Matrix::Constant(1, 1, 0.5), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                             Matrix::Zero(1, 1), 1e-310);
  try {
    d2c(tiny_step, Method::kZoh);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("log(Ad) / Ts overflows"), std::string::npos) << e.what();
  }
  // tustin: k = 2/Ts = 2e310 overflows the same way.
  EXPECT_THROW(d2c(tiny_step, Method::kTustin), InvalidInput);
}

}  // namespace
}  // namespace kestrel::lti
