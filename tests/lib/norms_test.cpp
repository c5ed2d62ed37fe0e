#include "kestrel/lti/norms.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "kestrel/lti/gramians.hpp"
#include "test_support.hpp"

namespace kestrel::lti {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kPi = std::numbers::pi;

// G(s) = C (sI - A)^-1 B + D by a dense LU solve (independent of any Hessenberg method).
ComplexMatrix evaluate(const StateSpace& sys, Complex s) {
  const Index n = sys.num_states();
  const ComplexMatrix M = s * ComplexMatrix::Identity(n, n) - sys.A().cast<Complex>();
  return sys.C().cast<Complex>() * M.partialPivLu().solve(sys.B().cast<Complex>()) +
         sys.D().cast<Complex>();
}

// Gauss-Legendre nodes and weights on [-1, 1] (Newton on P_N, Golub-Welsch-free).
void gauss_legendre(int N, std::vector<double>& x, std::vector<double>& w) {
  x.resize(N);
  w.resize(N);
  for (int i = 0; i < N; ++i) {
    double z = std::cos(kPi * (i + 0.75) / (N + 0.5)), dp = 0;
    for (int iter = 0; iter < 100; ++iter) {
      double p0 = 1, p1 = z;
      for (int k = 2; k <= N; ++k) {
        const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = N * (z * p1 - p0) / (z * z - 1);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    x[i] = z;
    w[i] = 2 / ((1 - z * z) * dp * dp);
  }
}

// ||G||_2^2 = (1/pi) int_0^inf ||G(jw)||_F^2 dw with w = tan(theta), composite 16-point
// Gauss-Legendre on `panels` panels of [0, pi/2]. The integrand is smooth on the closed
// interval (it tends to ||C B||_F^2 at theta = pi/2 when D = 0).
double continuous_h2_squared_by_quadrature(const StateSpace& sys, int panels) {
  std::vector<double> x, w;
  gauss_legendre(16, x, w);
  const double h = (kPi / 2) / panels;
  double sum = 0;
  for (int p = 0; p < panels; ++p) {
    for (std::size_t k = 0; k < x.size(); ++k) {
      const double theta = h * (p + 0.5 * (x[k] + 1));
      const double omega = std::tan(theta), sec = 1 / std::cos(theta);
      sum += 0.5 * h * w[k] * evaluate(sys, Complex(0, omega)).squaredNorm() * sec * sec;
    }
  }
  return sum / kPi;
}

// ||G||_2^2 = (1/2pi) int_0^2pi ||G(e^{j theta})||_F^2 dtheta: the trapezoidal rule is
// spectrally accurate for this periodic analytic integrand (error ~ rho(A)^N).
double discrete_h2_squared_by_quadrature(const StateSpace& sys, int N) {
  double sum = 0;
  for (int k = 0; k < N; ++k) sum += evaluate(sys, std::polar(1.0, 2 * kPi * k / N)).squaredNorm();
  return sum / N;
}

TEST(H2Norm, FirstOrderClosedForms) {
  for (double a : {0.5, 2.0, 10.0}) {  // 1/(s + a): 1/sqrt(2a)
    const StateSpace sys(Matrix::Constant(1, 1, -a), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                         Matrix::Zero(1, 1));
    const NormResult r = h2_norm(sys);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_NEAR(r.value, 1 / std::sqrt(2 * a), 8 * kEps / std::sqrt(2 * a));
  }
  for (double a : {0.3, -0.7, 0.95}) {  // 1/(z - a): 1/sqrt(1 - a^2)
    const StateSpace sys(Matrix::Constant(1, 1, a), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                         Matrix::Zero(1, 1), 0.01);
    const NormResult r = h2_norm(sys);
    ASSERT_TRUE(r.ok()) << r.message;
    // 1/(1 - a^2) amplifies the rounding of a^2 by 1/(1 - a^2) (~10 for a = 0.95).
    const double exact = 1 / std::sqrt(1 - a * a);
    EXPECT_NEAR(r.value, exact, 8 * kEps * exact / (1 - a * a));
  }
  // 2 + 1/(z - 0.5): impulse response 2, 1, 0.5, 0.25, ...: ||g||^2 = 4 + 4/3.
  const StateSpace d(Matrix::Constant(1, 1, 0.5), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                     Matrix::Constant(1, 1, 2.0), 1.0);
  EXPECT_NEAR(h2_norm(d).value, std::sqrt(4 + 4.0 / 3.0), 16 * kEps);
}

TEST(H2Norm, StaticGainsAndFeedthrough) {
  Matrix D(2, 2);
  D << 1, 2, 3, 4;
  EXPECT_NEAR(h2_norm(StateSpace::gain(D, 0.1)).value, std::sqrt(30.0), 4 * kEps * 5.5);
  EXPECT_EQ(h2_norm(StateSpace::gain(Matrix::Zero(2, 3))).value, 0.0);
  const NormResult inf = h2_norm(StateSpace::gain(D));
  EXPECT_TRUE(inf.ok());
  EXPECT_EQ(inf.value, std::numeric_limits<double>::infinity());
  EXPECT_NE(inf.message.find("D != 0"), std::string::npos) << inf.message;
  const StateSpace sys(-Matrix::Identity(2, 2), Matrix::Ones(2, 1), Matrix::Ones(1, 2),
                       Matrix::Constant(1, 1, 1e-3));
  EXPECT_EQ(h2_norm(sys).value, std::numeric_limits<double>::infinity());
}

TEST(H2Norm, UnstableIsInfiniteNamingThePole) {
  Matrix A(2, 2);
  A << 0.5, 1.0, 0.0, -2.0;
  const StateSpace sys(A, Matrix::Ones(2, 1), Matrix::Ones(1, 2), Matrix::Zero(1, 1));
  const NormResult r = h2_norm(sys);
  EXPECT_EQ(r.status, Status::unstable);
  EXPECT_EQ(r.value, std::numeric_limits<double>::infinity());
  EXPECT_NE(r.message.find("unstable: pole 0.5+0i"), std::string::npos) << r.message;
  const StateSpace d(Matrix::Constant(1, 1, 1.2), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                     Matrix::Zero(1, 1), 1.0);
  EXPECT_EQ(h2_norm(d).status, Status::unstable);
}

TEST(H2Norm, ContinuousMatchesFrequencyDomainQuadrature) {
  const Index n = 6;
  const StateSpace sys(testing::random_stable_matrix(n, 31, 0.5, 5.0),
                       testing::random_matrix(n, 2, 32), testing::random_matrix(3, n, 33),
                       Matrix::Zero(3, 2));
  const NormResult r = h2_norm(sys);
  ASSERT_TRUE(r.ok()) << r.message;
  const double coarse = continuous_h2_squared_by_quadrature(sys, 1024);
  const double fine = continuous_h2_squared_by_quadrature(sys, 2048);
  // The quadrature's own error is estimated by halving the panels; the solver's by
  // n eps / rcond of the Lyapunov equation.
  const double quad_error = std::abs(fine - coarse) / fine;
  EXPECT_LT(quad_error, 1e-12);
  const double rcond = gramian(sys, GramianType::controllability).rcond;
  EXPECT_NEAR(r.value * r.value, fine,
              fine * (10 * quad_error + 1e3 * kEps + 20 * n * kEps / rcond));
}

TEST(H2Norm, DiscreteMatchesFrequencyDomainQuadrature) {
  const Index n = 7;
  const Matrix G = testing::random_matrix(n, n, 41);
  const double radius = Eigen::EigenSolver<Matrix>(G, false).eigenvalues().cwiseAbs().maxCoeff();
  const StateSpace sys(0.85 / radius * G, testing::random_matrix(n, 3, 42),
                       testing::random_matrix(2, n, 43), testing::random_matrix(2, 3, 44), 0.05);
  const NormResult r = h2_norm(sys);
  ASSERT_TRUE(r.ok()) << r.message;
  const double coarse = discrete_h2_squared_by_quadrature(sys, 512);
  const double fine = discrete_h2_squared_by_quadrature(sys, 1024);
  const double quad_error = std::abs(fine - coarse) / fine;
  EXPECT_LT(quad_error, 1e-12);
  const double rcond = gramian(sys, GramianType::controllability).rcond;
  EXPECT_NEAR(r.value * r.value, fine,
              fine * (10 * quad_error + 1e3 * kEps + 20 * n * kEps / rcond));
}

TEST(H2Norm, BilinearTransformCrossCheck) {
  // Gd(z) = Gc((z - 1)/(z + 1)) (Tustin, T = 2): theta -> w = tan(theta/2) turns the discrete
  // H2 integral into (1/2pi) int ||Gc(jw)||^2 2/(1 + w^2) dw, the continuous H2 norm of
  // Gc(s) sqrt(2)/(s + 1).
  const Index n = 9, m = 2, p = 2;
  const Matrix A = testing::random_stable_matrix(n, 51, 0.2, 4.0);
  const Matrix B = testing::random_matrix(n, m, 52), C = testing::random_matrix(p, n, 53);
  const Matrix M = (Matrix::Identity(n, n) - A).inverse();
  const StateSpace gd(M * (Matrix::Identity(n, n) + A), std::sqrt(2.0) * M * B,
                      std::sqrt(2.0) * C * M, C * M * B, 1.0);
  const StateSpace gc(A, B, C, Matrix::Zero(p, m));
  // The realization is right: compare the responses at one point.
  const Complex z = std::polar(1.0, 0.7);
  EXPECT_LT(testing::relative_difference(evaluate(gd, z), evaluate(gc, (z - 1.0) / (z + 1.0))),
            1e-12);
  // Gc(s) sqrt(2)/(s + 1) I_m: filter states first, x_f' = -x_f + u feeds B sqrt(2) x_f.
  Matrix Aw = Matrix::Zero(n + m, n + m);
  Aw.topLeftCorner(n, n) = A;
  Aw.topRightCorner(n, m) = std::sqrt(2.0) * B;
  Aw.bottomRightCorner(m, m) = -Matrix::Identity(m, m);
  Matrix Bw = Matrix::Zero(n + m, m);
  Bw.bottomRows(m) = Matrix::Identity(m, m);
  Matrix Cw = Matrix::Zero(p, n + m);
  Cw.leftCols(n) = C;
  const StateSpace weighted(Aw, Bw, Cw, Matrix::Zero(p, m));
  const NormResult rd = h2_norm(gd), rc = h2_norm(weighted);
  ASSERT_TRUE(rd.ok()) << rd.message;
  ASSERT_TRUE(rc.ok()) << rc.message;
  const double rcond_d = gramian(gd, GramianType::controllability).rcond;
  const double rcond_c = gramian(weighted, GramianType::controllability).rcond;
  const double cond_m = (Matrix::Identity(n, n) - A).norm() * M.norm();
  EXPECT_NEAR(rd.value, rc.value,
              rc.value * 20 * (n + m) * kEps * (1 / rcond_d + 1 / rcond_c + cond_m));
}

// ---- Extreme scales (issue 18) ----

std::string h2_error(const StateSpace& sys) {
  try {
    h2_norm(sys);
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "no exception";
}

StateSpace scalar(double a, double b, double c, double Ts = 0.0) {
  return StateSpace(Matrix::Constant(1, 1, a), Matrix::Constant(1, 1, b), Matrix::Constant(1, 1, c),
                    Matrix::Zero(1, 1), Ts);
}

TEST(H2Norm, OverflowingNormIsAClearErrorNotZero) {
  // Issue 18: A = -1e308, B = C = 1e308 gave h2 = 0 and a NaN residual. The norm is
  // sqrt(b^2 c^2 / (2a)) = 1e462 / sqrt(2): no double holds it.
  const std::string message = h2_error(scalar(-1e308, 1e308, 1e308));
  EXPECT_NE(message.find("sys: the H2 norm 7.07e461 overflows a double"), std::string::npos)
      << message;
  // 1e-400 / sqrt(2) is below the normal range.
  const std::string tiny = h2_error(scalar(-1.0, 1e-200, 1e-200));
  EXPECT_NE(tiny.find("underflows"), std::string::npos) << tiny;
}

TEST(H2Norm, ScalarClosedFormHoldsAcrossTheDoubleRange) {
  // b c / (s + a): ||G||_2 = |b c| / sqrt(2a), evaluated in long double; the discrete
  // b c / (z - a) has |b c| / sqrt(1 - a^2). Entries from 1e-300 to 1e300.
  using Real = long double;
  int checked = 0;
  for (int ea = -300; ea <= 300; ea += 30) {
    for (int eb = -300; eb <= 300; eb += 60) {
      for (int ec : {-150, 0, 150}) {
        const double a = std::pow(10.0, ea), b = std::pow(10.0, eb), c = std::pow(10.0, ec);
        const Real exact = Real(b) * Real(c) / std::sqrt(2 * Real(a));
        const StateSpace sys = scalar(-a, b, c);
        // Outside the double range the error must name it; inside, the value is exact to rounding.
        if (exact > Real(1e300) || exact < Real(1e-300)) {
          if (exact > 2e308L || exact < 2e-308L) {
            EXPECT_NE(h2_error(sys), "no exception") << a << " " << b;
          }
          continue;
        }
        const NormResult r = h2_norm(sys);
        ASSERT_TRUE(r.ok()) << r.message;
        EXPECT_NEAR(r.value / double(exact), 1.0, 8 * kEps) << a << " " << b << " " << c;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 200);
  for (double b : {1e-300, 1e-100, 1e100, 1e300}) {
    const NormResult r = h2_norm(scalar(0.6, b, 1.0, 0.1));
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_NEAR(r.value / (b / 0.8), 1.0, 8 * kEps) << b;
  }
}

TEST(H2Norm, PolesThreeHundredDecadesApartBothCount) {
  // G = b1/(s + a1) + b2/(s + a2): ||G||_2^2 = b1^2/(2 a1) + 2 b1 b2/(a1 + a2) + b2^2/(2 a2).
  // With a1 = 1e300, b1 = 1e150 both modes give 1/2. (Balancing this system underflowed the
  // slow pole to 0 and made it "unstable".)
  using Real = long double;
  for (double b1 : {1e150, 1e100, 1e200}) {
    const double a1 = 1e300, a2 = 1.0, b2 = 1.0;
    Matrix A(2, 2), B(2, 1), C(1, 2);
    A << -a1, 0.0, 0.0, -a2;
    B << b1, b2;
    C << 1.0, 1.0;
    const NormResult r = h2_norm(StateSpace(A, B, C, Matrix::Zero(1, 1)));
    ASSERT_TRUE(r.ok()) << r.message;
    const Real exact =
        std::sqrt(Real(b1) * b1 / (2 * Real(a1)) + 2 * Real(b1) * b2 / (Real(a1) + a2) +
                  Real(b2) * b2 / (2 * Real(a2)));
    EXPECT_NEAR(r.value / double(exact), 1.0, 16 * kEps) << "b1 = " << b1;
  }
}

TEST(H2Norm, ScaledRandomFamiliesObeyTheScalingLaws) {
  // ||G||_2 of (alpha A, beta B, gamma C) = |beta gamma| / sqrt(alpha) ||G(A, B, C)||_2, and a
  // diagonal similarity D A D^-1, D B, C D^-1 over 12 decades leaves it unchanged. The base
  // norm is the quadrature-checked one of the test above; alpha, beta, gamma are powers of 10
  // (not of 2), so no scaling inside h2_norm is exact by construction.
  const Index n = 5;
  for (std::uint64_t seed : {61u, 62u, 63u}) {
    const StateSpace base(testing::random_stable_matrix(n, seed, 0.5, 5.0),
                          testing::random_matrix(n, 2, seed + 1),
                          testing::random_matrix(2, n, seed + 2), Matrix::Zero(2, 2));
    const NormResult reference = h2_norm(base);
    ASSERT_TRUE(reference.ok()) << reference.message;
    const double quadrature = std::sqrt(continuous_h2_squared_by_quadrature(base, 1024));
    const double rcond = gramian(base, GramianType::controllability).rcond;
    const double tolerance = 1e3 * kEps + 20 * n * kEps / rcond;
    EXPECT_NEAR(reference.value / quadrature, 1.0, tolerance);
    for (double alpha : {1e-250, 1e-40, 1e40, 1e250}) {
      for (double beta : {1e-150, 1e150}) {
        const double gamma = 1.0 / (beta * 1e10);
        const StateSpace scaled(alpha * base.A(), beta * base.B(), gamma * base.C(), base.D());
        const NormResult r = h2_norm(scaled);
        ASSERT_TRUE(r.ok()) << r.message;
        const double expected = reference.value * beta * gamma / std::sqrt(alpha);
        EXPECT_NEAR(r.value / expected, 1.0, tolerance)
            << "seed " << seed << ", alpha " << alpha << ", beta " << beta;
      }
    }
    Vector d(n);
    for (Index i = 0; i < n; ++i) d(i) = std::pow(10.0, -6.0 + 12.0 * double(i) / double(n - 1));
    const StateSpace similar(d.asDiagonal() * base.A() * d.cwiseInverse().asDiagonal(),
                             d.asDiagonal() * base.B(), base.C() * d.cwiseInverse().asDiagonal(),
                             base.D());
    const NormResult r = h2_norm(similar);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_NEAR(r.value / reference.value, 1.0, tolerance) << "seed " << seed;
  }
}

}  // namespace
}  // namespace kestrel::lti
