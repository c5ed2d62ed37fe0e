#include "kestrel/lti/time_response.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <unsupported/Eigen/MatrixFunctions>

#include "test_support.hpp"

namespace kestrel::lti {
namespace {

using kestrel::testing::random_matrix;
using kestrel::testing::random_stable_matrix;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Vector grid(double t0, double dt, Index nt) {
  Vector t(nt);
  for (Index k = 0; k < nt; ++k) t(k) = t0 + dt * static_cast<double>(k);
  return t;
}

TEST(Step, FirstOrderMatchesExponential) {
  // tau y' + y = u: y(t) = 1 - e^{-t/tau}.
  const double tau = 0.7;
  const StateSpace sys(Matrix::Constant(1, 1, -1.0 / tau), Matrix::Constant(1, 1, 1.0 / tau),
                       Matrix::Ones(1, 1), Matrix::Zero(1, 1));
  const Vector t = Vector::LinSpaced(501, 0.0, 5.0 * tau);
  const std::vector<TimeResponse> r = step(sys, t);
  ASSERT_EQ(r.size(), 1u);
  ASSERT_EQ(r[0].y.rows(), 501);
  double worst = 0.0;
  for (Index k = 0; k < t.size(); ++k) {
    worst = std::max(worst, std::abs(r[0].y(k, 0) - (1.0 - std::exp(-t(k) / tau))));
  }
  // 500 steps of x <- phi x + gamma, each rounding by ~eps: <= 500 * 2 eps ~ 2e-13.
  EXPECT_LE(worst, 1e-12);
  EXPECT_EQ(r[0].y(0, 0), 0.0);
  // lsim with u = 1 is the same computation.
  const TimeResponse l = lsim(sys, Matrix::Ones(501, 1), t);
  EXPECT_LE((l.y - r[0].y).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Lsim, DoubleIntegratorRampIsExactForZeroOrderHold) {
  // x1' = x2, x2' = u, y = x1; u[k] = k dt held on [t_k, t_k+1). Summing the
  // exact per-interval solutions: x2[k] = dt^2 k (k-1) / 2,
  // x1[k] = dt^3 (k-1) k (2k-1) / 12.
  const StateSpace sys((Matrix(2, 2) << 0, 1, 0, 0).finished(), (Matrix(2, 1) << 0, 1).finished(),
                       (Matrix(1, 2) << 1, 0).finished(), Matrix::Zero(1, 1));
  const double dt = 0.05;
  const Index nt = 201;
  const Vector t = grid(0.0, dt, nt);
  const TimeResponse r = lsim(sys, Matrix(t), t);
  for (Index k = 0; k < nt; ++k) {
    const double kd = static_cast<double>(k);
    const double x1 = dt * dt * dt * (kd - 1.0) * kd * (2.0 * kd - 1.0) / 12.0;
    const double x2 = dt * dt * kd * (kd - 1.0) / 2.0;
    // Each step rounds by ~eps |x|; 200 steps: relative error <~ 1e-13.
    EXPECT_NEAR(r.x(k, 0), x1, 1e-12 * std::max(1.0, std::abs(x1))) << k;
    EXPECT_NEAR(r.x(k, 1), x2, 1e-12 * std::max(1.0, std::abs(x2))) << k;
    EXPECT_EQ(r.y(k, 0), r.x(k, 0));
  }
}

TEST(Lsim, DoubleIntegratorFromInitialStateWithConstantInput) {
  // u = 1 is exact under ZOH: y = x1(0) + x2(0) t + t^2 / 2 on a grid starting at t0 = 3.
  const StateSpace sys((Matrix(2, 2) << 0, 1, 0, 0).finished(), (Matrix(2, 1) << 0, 1).finished(),
                       (Matrix(1, 2) << 1, 0).finished(), Matrix::Zero(1, 1));
  const Vector t = grid(3.0, 0.1, 101);
  const Vector x0 = (Vector(2) << 2.0, -1.5).finished();
  const TimeResponse r = lsim(sys, Matrix::Ones(101, 1), t, x0);
  for (Index k = 0; k < t.size(); ++k) {
    const double tau = t(k) - t(0);
    const double y = 2.0 - 1.5 * tau + 0.5 * tau * tau;
    EXPECT_NEAR(r.y(k, 0), y, 1e-12 * std::max(1.0, std::abs(y))) << k;
  }
}

TEST(Lsim, DiscreteDifferenceEquationMatchesManualRecursion) {
  const double Ts = 0.01;
  const Index n = 4, m = 2, p = 3, nt = 60;
  const Matrix A = Matrix::Identity(n, n) + Ts * random_stable_matrix(n, 40);
  const Matrix B = random_matrix(n, m, 41), C = random_matrix(p, n, 42),
               D = random_matrix(p, m, 43);
  const StateSpace sys(A, B, C, D, Ts);
  const Matrix u = random_matrix(nt, m, 44);
  const Vector x0 = random_matrix(n, 1, 45);
  const Vector t = grid(1.0, Ts, nt);
  const TimeResponse r = lsim(sys, u, t, x0);
  Vector x = x0;
  for (Index k = 0; k < nt; ++k) {
    const Vector uk = u.row(k).transpose();
    const Vector y = C * x + D * uk;
    // Same operations in possibly different summation order: a few eps of |terms|.
    const double scale = C.norm() * x.norm() + D.norm() * uk.norm();
    EXPECT_LE((r.y.row(k).transpose() - y).norm(), 16 * kEps * scale) << k;
    EXPECT_LE((r.x.row(k).transpose() - x).norm(), 16 * kEps * (1.0 + x.norm())) << k;
    x = A * x + B * uk;
  }
}

TEST(Step, DiscreteMatchesGeometricSeries) {
  // x[k] = sum_{j<k} A^j B = (I - A)^-1 (I - A^k) B.
  const double Ts = 0.05;
  const Index n = 3, nt = 40;
  const Matrix A = Matrix::Identity(n, n) + Ts * random_stable_matrix(n, 46);
  const Matrix B = random_matrix(n, 2, 47), C = random_matrix(2, n, 48),
               D = random_matrix(2, 2, 49);
  const StateSpace sys(A, B, C, D, Ts);
  const std::vector<TimeResponse> r = step(sys, grid(0.0, Ts, nt));
  ASSERT_EQ(r.size(), 2u);
  const Eigen::PartialPivLU<Matrix> lu(Matrix::Identity(n, n) - A);
  // cond(I - A) amplifies rounding of the closed form (the recursion itself is benign).
  const double tol = 1e2 * kEps / lu.rcond();
  Matrix Ak = Matrix::Identity(n, n);
  for (Index k = 0; k < nt; ++k) {
    const Matrix X = lu.solve((Matrix::Identity(n, n) - Ak) * B);
    const Matrix Y = C * X + D;
    for (Index j = 0; j < 2; ++j) {
      EXPECT_LE((r[j].y.row(k).transpose() - Y.col(j)).norm(), tol * (1.0 + Y.norm())) << k;
    }
    Ak = A * Ak;
  }
}

TEST(Step, MimoContinuousMatchesAnalyticSolution) {
  // y(t) = C A^-1 (e^{At} - I) B + D, each sample from its own matrix exponential.
  const Index n = 5, m = 2, p = 3;
  const Matrix A = random_stable_matrix(n, 50);
  const StateSpace sys(A, random_matrix(n, m, 51), random_matrix(p, n, 52),
                       random_matrix(p, m, 53));
  const Index nt = 151;
  const Vector t = Vector::LinSpaced(nt, 0.0, 3.0);
  const std::vector<TimeResponse> r = step(sys, t);
  ASSERT_EQ(r.size(), std::size_t(m));
  const Eigen::PartialPivLU<Matrix> lu(A);
  // Closed form: solve with A (cond(A)); recursion: nt steps of eps each.
  const double tol = 1e2 * kEps * (1.0 / lu.rcond() + static_cast<double>(nt));
  for (Index k = 0; k < nt; ++k) {
    const Matrix X = lu.solve(((A * t(k)).exp() - Matrix::Identity(n, n)) * sys.B());
    const Matrix Y = sys.C() * X + sys.D();
    for (Index j = 0; j < m; ++j) {
      EXPECT_LE((r[j].x.row(k).transpose() - X.col(j)).norm(), tol * (1.0 + X.norm())) << k;
      EXPECT_LE((r[j].y.row(k).transpose() - Y.col(j)).norm(), tol * (1.0 + Y.norm())) << k;
    }
  }
  // Each channel of step equals lsim with that unit input.
  Matrix u = Matrix::Zero(nt, m);
  u.col(1).setOnes();
  const TimeResponse l = lsim(sys, u, t);
  EXPECT_LE((l.y - r[1].y).norm(), 1e-14 * r[1].y.norm());
}

TEST(Lsim, FreeResponseIsExpAtTimesX0) {
  // u = 0 on a grid starting at t0 = -1: x(t) = e^{A (t - t0)} x0, each sample independent.
  const Index n = 6;
  const Matrix A = random_stable_matrix(n, 64);
  const StateSpace sys(A, random_matrix(n, 1, 65), random_matrix(2, n, 66),
                       random_matrix(2, 1, 67));
  const Vector x0 = random_matrix(n, 1, 68);
  const Index nt = 81;
  const Vector t = Vector::LinSpaced(nt, -1.0, 1.0);
  const TimeResponse r = lsim(sys, Matrix::Zero(nt, 1), t, x0);
  for (Index k = 0; k < nt; ++k) {
    const Vector x = (A * (t(k) - t(0))).exp() * x0;
    // nt recursion steps, each rounding by ~eps ||Phi|| ||x||.
    EXPECT_LE((r.x.row(k).transpose() - x).norm(), 1e2 * kEps * double(nt) * x0.norm()) << k;
    EXPECT_LE((r.y.row(k).transpose() - sys.C() * x).norm(),
              1e2 * kEps * double(nt) * sys.C().norm() * x0.norm())
        << k;
  }
}

TEST(Impulse, ContinuousIsCExpAtBWithoutDelta) {
  const Index n = 4;
  const Matrix A = random_stable_matrix(n, 54);
  const StateSpace sys(A, random_matrix(n, 2, 55), random_matrix(2, n, 56),
                       random_matrix(2, 2, 57));
  const Index nt = 101;
  const Vector t = Vector::LinSpaced(nt, 0.0, 2.0);
  const std::vector<TimeResponse> r = impulse(sys, t);
  ASSERT_EQ(r.size(), 2u);
  for (Index k = 0; k < nt; ++k) {
    const Matrix X = (A * t(k)).exp() * sys.B();
    const Matrix Y = sys.C() * X;  // the D delta(t) term is omitted by contract
    const double tol = 1e2 * kEps * static_cast<double>(nt) * (1.0 + Y.norm());
    for (Index j = 0; j < 2; ++j) {
      EXPECT_LE((r[j].y.row(k).transpose() - Y.col(j)).norm(), tol) << k;
    }
  }
}

TEST(Impulse, DiscreteIsUnitPulseResponse) {
  const double Ts = 0.1;
  const Index n = 3;
  const Matrix A = Matrix::Identity(n, n) + Ts * random_stable_matrix(n, 58);
  const StateSpace sys(A, random_matrix(n, 2, 59), random_matrix(1, n, 60), random_matrix(1, 2, 61),
                       Ts);
  const Index nt = 30;
  const std::vector<TimeResponse> r = impulse(sys, grid(0.0, Ts, nt));
  // y[0] = D, y[k] = C A^{k-1} B.
  Matrix X = sys.B();
  for (Index j = 0; j < 2; ++j) EXPECT_EQ(r[j].y(0, 0), sys.D()(0, j));
  for (Index k = 1; k < nt; ++k) {
    const Matrix Y = sys.C() * X;
    for (Index j = 0; j < 2; ++j) {
      EXPECT_NEAR(r[j].y(k, 0), Y(0, j), 1e2 * kEps * (1.0 + Y.norm())) << k;
      EXPECT_LE((r[j].x.row(k).transpose() - X.col(j)).norm(), 1e2 * kEps * (1.0 + X.norm()));
    }
    X = A * X;
  }
  // Equals lsim with u[0] = e_1.
  Matrix u = Matrix::Zero(nt, 2);
  u(0, 1) = 1.0;
  EXPECT_LE((lsim(sys, u, grid(0.0, Ts, nt)).y - r[1].y).norm(), 1e-14 * r[1].y.norm());
}

TEST(TimeResponse, StaticGainAndSingleSample) {
  const Matrix D = random_matrix(2, 3, 62);
  const Matrix u = random_matrix(10, 3, 63);
  const TimeResponse r = lsim(StateSpace::gain(D), u, grid(0.0, 0.1, 10));
  EXPECT_EQ(r.x.cols(), 0);
  EXPECT_LE((r.y - u * D.transpose()).norm(), 8 * kEps * r.y.norm());
  const std::vector<TimeResponse> s = step(StateSpace::gain(D, 0.5), grid(0.0, 0.5, 4));
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[2].y.row(3), D.col(2).transpose());
  // One sample: y = C x0 + D u0, no spacing needed.
  const StateSpace sys(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 1),
                       Matrix::Constant(1, 1, 2.0), Matrix::Constant(1, 1, 3.0));
  const TimeResponse one =
      lsim(sys, Matrix::Constant(1, 1, 1.0), Vector::Constant(1, 5.0), Vector::Constant(1, 0.5));
  EXPECT_EQ(one.y(0, 0), 2.0 * 0.5 + 3.0);
}

TEST(TimeResponse, RejectsBadInput) {
  const StateSpace sys(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 2), Matrix::Ones(1, 1),
                       Matrix::Zero(1, 2));
  const Vector t = grid(0.0, 0.1, 20);
  const Matrix u = Matrix::Zero(20, 2);
  Vector uneven = t;
  uneven(7) += 0.03;
  try {
    lsim(sys, u, uneven);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("lsim: t: expected a uniform grid"), std::string::npos)
        << e.what();
  }
  Vector decreasing = t;
  std::swap(decreasing(3), decreasing(4));
  EXPECT_THROW(lsim(sys, u, decreasing), InvalidInput);
  Vector repeated = t;
  repeated(5) = repeated(4);
  EXPECT_THROW(lsim(sys, u, repeated), InvalidInput);
  Vector with_nan = t;
  with_nan(2) = kNaN;
  EXPECT_THROW(lsim(sys, u, with_nan), InvalidInput);
  EXPECT_THROW(lsim(sys, u, Vector()), InvalidInput);
  try {
    lsim(sys, Matrix::Zero(20, 1), t);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "lsim: u: expected 20 x 2, got 20 x 1");
  }
  EXPECT_THROW(lsim(sys, Matrix::Zero(19, 2), t), InvalidInput);
  Matrix u_nan = u;
  u_nan(4, 1) = kNaN;
  EXPECT_THROW(lsim(sys, u_nan, t), InvalidInput);
  EXPECT_THROW(lsim(sys, u, t, Vector::Zero(2)), InvalidInput);
  EXPECT_THROW(lsim(sys, u, t, Vector::Constant(1, kNaN)), InvalidInput);
  // Discrete: the spacing must be the sample time.
  const StateSpace d(Matrix::Constant(1, 1, 0.5), Matrix::Ones(1, 2), Matrix::Ones(1, 1),
                     Matrix::Zero(1, 2), 0.2);
  EXPECT_THROW(lsim(d, u, t), InvalidInput);
  EXPECT_NO_THROW(lsim(d, u, grid(0.0, 0.2, 20)));
  // step and impulse start at t = 0.
  EXPECT_THROW(step(sys, grid(0.1, 0.1, 5)), InvalidInput);
  EXPECT_THROW(impulse(sys, grid(0.1, 0.1, 5)), InvalidInput);
  EXPECT_THROW(step(sys, uneven), InvalidInput);
}

TEST(TimeResponse, AcceptsLinspaceRoundingOnLongGrids) {
  // t = 1e4 + k * 1e-3: spacings carry rounding ~ eps * 1e4 = 2e-12, relative 2e-9 of dt.
  const StateSpace sys(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                       Matrix::Zero(1, 1));
  const Vector t = Vector::LinSpaced(1001, 1e4, 1e4 + 1.0);
  EXPECT_NO_THROW(lsim(sys, Matrix::Ones(1001, 1), t));
}

// ---- Extreme scales (issue 18): never a non-finite sample, never a silent wrong one. ----

std::string message_of_lsim(const StateSpace& sys, const Matrix& u, const Vector& t) {
  try {
    lsim(sys, u, t);
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "no exception";
}

TEST(Lsim, HugeStepOfAStablePoleIsExact) {
  // Issue 18: a 1e308 time step printed -nan. x' = -x + u, u = 1: x(1e308) = 1 - e^{-1e308} = 1.
  const StateSpace sys(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                       Matrix::Zero(1, 1));
  const Vector t = (Vector(2) << 0.0, 1e308).finished();
  const TimeResponse r = lsim(sys, Matrix::Ones(2, 1), t);
  EXPECT_EQ(r.y(0, 0), 0.0);
  EXPECT_NEAR(r.y(1, 0), 1.0, 4 * kEps);
  // A stiff pole on an ordinary grid: y = 1 - e^{-a t} = 1 from the first step on.
  for (double a : {1e15, 1e20, 1e300}) {
    const StateSpace stiff(Matrix::Constant(1, 1, -a), Matrix::Constant(1, 1, a),
                           Matrix::Ones(1, 1), Matrix::Zero(1, 1));
    const std::vector<TimeResponse> s = step(stiff, grid(0.0, 1e-3, 4));
    for (Index k = 1; k < 4; ++k) EXPECT_NEAR(s[0].y(k, 0), 1.0, 4 * kEps) << "a = " << a;
  }
}

TEST(Lsim, OverflowIsRejectedNamingTheSample) {
  // x' = x + u from 0: x(k) = e^k - 1 passes 1.8e308 between k = 709 and 710.
  const StateSpace unstable(Matrix::Ones(1, 1), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                            Matrix::Zero(1, 1));
  const std::string long_run = message_of_lsim(unstable, Matrix::Ones(800, 1), grid(0, 1, 800));
  EXPECT_NE(long_run.find("lsim: the response overflows a double at sample 710 (t = 710)"),
            std::string::npos)
      << long_run;
  // One step of e^{1000}: the one-step map itself overflows.
  const std::string one_step = message_of_lsim(unstable, Matrix::Ones(2, 1), grid(0, 1000, 2));
  EXPECT_NE(one_step.find("lsim: t: expected a step over which e^{A t}"), std::string::npos)
      << one_step;
  EXPECT_THROW(step(unstable, grid(0, 1, 800)), InvalidInput);
  EXPECT_THROW(impulse(unstable, grid(0, 1, 800)), InvalidInput);
  // Discrete: x[k+1] = 2 x[k] + u overflows at k ~ 1024.
  const StateSpace doubling(Matrix::Constant(1, 1, 2.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                            Matrix::Zero(1, 1), 1.0);
  EXPECT_THROW(lsim(doubling, Matrix::Ones(1100, 1), grid(0, 1, 1100)), InvalidInput);
  EXPECT_NO_THROW(lsim(doubling, Matrix::Ones(1000, 1), grid(0, 1, 1000)));
  // A grid whose span t[end] - t[0] is not a double.
  const std::string span =
      message_of_lsim(unstable, Matrix::Ones(2, 1), (Vector(2) << -1e308, 1e308).finished());
  EXPECT_NE(span.find("span"), std::string::npos) << span;
}

}  // namespace
}  // namespace kestrel::lti
