#include "kestrel/lti/frequency_response.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "kestrel/lti/frequency_response_data.hpp"
#include "test_support.hpp"

namespace kestrel::lti {
namespace {

using kestrel::testing::random_matrix;
using kestrel::testing::random_stable_matrix;
using kestrel::testing::relative_difference;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kPi = std::numbers::pi;

// Independent reference: a dense LU solve of (sI - A) X = B per point.
ComplexMatrix dense_response(const StateSpace& sys, Complex s) {
  const Index n = sys.num_states();
  const ComplexMatrix M = s * ComplexMatrix::Identity(n, n) - sys.A().cast<Complex>();
  const ComplexMatrix X = M.partialPivLu().solve(sys.B().cast<Complex>());
  return sys.C().cast<Complex>() * X + sys.D().cast<Complex>();
}

// Exact rcond_inf(sI - H) from the explicit inverse.
double exact_rcond(const Matrix& H, Complex s) {
  const Index n = H.rows();
  const ComplexMatrix M = s * ComplexMatrix::Identity(n, n) - H.cast<Complex>();
  const auto norm_inf = [](const ComplexMatrix& X) {
    return X.cwiseAbs().rowwise().sum().maxCoeff();
  };
  return 1.0 / (norm_inf(M) * norm_inf(M.inverse()));
}

void expect_invalid(const std::function<void()>& call, const std::string& message) {
  try {
    call();
    ADD_FAILURE() << "expected InvalidInput: " << message;
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()), message);
  }
}

struct RandomCase {
  Index n, m, p;
};

class HessenbergVersusDense : public ::testing::TestWithParam<RandomCase> {};

// Both methods are backward stable: their results differ by at most ~ c n eps cond(sI - A)
// relative to ||C|| ||X|| + ||D||. The random A has poles with |Re| >= 0.1 and a modest
// eigenvector condition, so on the jw axis cond(jwI - A) stays below ~1e4 and the bound is
// far under 1e-10; we assert both the conditioning bound and the 1e-10 target.
TEST_P(HessenbergVersusDense, AgreesOnRandomStableSystems) {
  const auto [n, m, p] = GetParam();
  const std::uint64_t seed = 1000 + static_cast<std::uint64_t>(n * 7 + m * 3 + p);
  const StateSpace sys(random_stable_matrix(n, seed), random_matrix(n, m, seed + 2),
                       random_matrix(p, n, seed + 3), random_matrix(p, m, seed + 4));
  const Vector w = log_frequency_grid(1e-2, 1e3, 41);
  for (const bool balance : {true, false}) {
    FrequencyResponseOptions options;
    options.balance = balance;
    const FrequencyResponse response = frequency_response(sys, w, options);
    ASSERT_EQ(response.num_frequencies(), w.size());
    for (Index k = 0; k < w.size(); ++k) {
      const ComplexMatrix reference = dense_response(sys, Complex(0.0, w(k)));
      const double difference = relative_difference(response.at(k), reference);
      const double rcond = response.rcond()(k);
      ASSERT_GT(rcond, 0.0);
      EXPECT_FALSE(response.near_pole()[static_cast<std::size_t>(k)]);
      EXPECT_LE(difference, 1e-10) << "n = " << n << ", w = " << w(k) << ", rcond = " << rcond;
      EXPECT_LE(difference, 50.0 * static_cast<double>(n) * kEps / rcond)
          << "n = " << n << ", w = " << w(k);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, HessenbergVersusDense,
                         ::testing::Values(RandomCase{1, 1, 1}, RandomCase{2, 1, 1},
                                           RandomCase{3, 2, 2}, RandomCase{5, 1, 3},
                                           RandomCase{10, 2, 2}, RandomCase{30, 3, 1},
                                           RandomCase{64, 2, 2}, RandomCase{120, 1, 1},
                                           RandomCase{200, 2, 2}));

// The one-solve estimate y = U^-1 d, b = E^-1 d gives ||M^-1||_inf >= ||y|| / ||b|| exactly, so
// the reported rcond is never below the true rcond_inf(sI - H) of the balanced Hessenberg
// matrix. Such LINPACK-style estimates have no worst-case upper guarantee (Higham 2002,
// sec. 15.3); on random matrices they stay within a factor ~n, and we assert 2n + 10 on fixed
// seeds, on and off the axis and close to a pole (where the flag matters).
TEST(FrequencyResponseEvaluator, RcondEstimateBracketsTheExactValue) {
  for (const Index n : {1, 4, 12, 25, 60}) {
    for (std::uint64_t trial = 0; trial < 4; ++trial) {
      const std::uint64_t seed = 77 + 10 * trial + static_cast<std::uint64_t>(n);
      const StateSpace sys(random_stable_matrix(n, seed), random_matrix(n, 1, seed + 5),
                           random_matrix(1, n, seed + 6), Matrix::Zero(1, 1));
      FrequencyResponseEvaluator evaluator(sys);
      const Complex pole = Eigen::EigenSolver<Matrix>(sys.A()).eigenvalues()(n / 2);
      ComplexMatrix G;
      for (const Complex s : {Complex(0.0, 0.3), Complex(0.0, 7.0), Complex(1.5, -2.0),
                              pole + Complex(0.0, 1e-4), pole + Complex(1e-8, 0.0)}) {
        const double estimate = evaluator.evaluate(s, G);
        const double exact = exact_rcond(evaluator.hessenberg(), s);
        EXPECT_GE(estimate, exact * (1.0 - 1e-8)) << "n = " << n << ", s = " << s;
        EXPECT_LE(estimate, (2.0 * static_cast<double>(n) + 10.0) * exact)
            << "n = " << n << ", s = " << s;
      }
    }
  }
}

// dgebal permutes isolated eigenvalues out and scales rows by powers of 2: a permuted, badly
// scaled block-triangular A exercises both paths, and the answer must not change.
TEST(FrequencyResponse, BalancingWithPermutationsAndScalingPreservesTheResponse) {
  const Index n = 9;
  Matrix A = random_matrix(n, n, 31).triangularView<Eigen::Upper>();
  A.block(3, 3, 3, 3) = random_matrix(3, 3, 32);  // a coupled block; the rest are isolated
  for (Index i = 0; i < n; ++i) A(i, i) = -1.0 - static_cast<double>(i);
  Eigen::PermutationMatrix<Eigen::Dynamic> P(n);
  P.indices() << 4, 8, 0, 6, 2, 7, 1, 5, 3;
  Vector scales(n);
  for (Index i = 0; i < n; ++i) scales(i) = std::pow(10.0, static_cast<double>(i % 5) - 2.0);
  const Matrix S = scales.asDiagonal();
  const Matrix As = S.inverse() * (P * A * P.transpose()) * S;
  const StateSpace sys(As, random_matrix(n, 2, 33), random_matrix(2, n, 34),
                       random_matrix(2, 2, 35));
  FrequencyResponseEvaluator evaluator(sys);
  // The balanced Hessenberg H is orthogonally similar to T^-1 A T: same spectrum.
  const Eigen::VectorXcd lambda_h =
      Eigen::EigenSolver<Matrix>(evaluator.hessenberg()).eigenvalues();
  const Eigen::VectorXcd lambda_a = Eigen::EigenSolver<Matrix>(As).eigenvalues();
  EXPECT_NEAR(lambda_h.real().sum(), lambda_a.real().sum(), 1e-10 * As.norm());
  const Vector w = log_frequency_grid(1e-2, 1e3, 30);
  const FrequencyResponse response = frequency_response(sys, w);
  for (Index k = 0; k < w.size(); ++k) {
    EXPECT_LE(relative_difference(response.at(k), dense_response(sys, Complex(0.0, w(k)))), 1e-10)
        << "w = " << w(k);
  }
}

TEST(FrequencyResponse, FirstAndSecondOrderClosedForms) {
  const double a = 2.5;
  const StateSpace first(Matrix::Constant(1, 1, -a), Matrix::Ones(1, 1), Matrix::Constant(1, 1, a),
                         Matrix::Zero(1, 1));  // a / (s + a)
  const Vector w = log_frequency_grid(1e-3, 1e3, 25);
  const FrequencyResponse r1 = frequency_response(first, w);
  for (Index k = 0; k < w.size(); ++k) {
    const Complex exact = a / Complex(a, w(k));
    EXPECT_LE(std::abs(r1.at(k)(0, 0) - exact), 4.0 * kEps * std::abs(exact));
  }
  // wn^2 / (s^2 + 2 zeta wn s + wn^2) in companion form.
  const double wn = 3.0, zeta = 0.05;
  Matrix A(2, 2);
  A << 0.0, 1.0, -wn * wn, -2.0 * zeta * wn;
  Matrix B(2, 1), C(1, 2);
  B << 0.0, 1.0;
  C << wn * wn, 0.0;
  const StateSpace second(A, B, C, Matrix::Zero(1, 1));
  Vector w2(5);
  w2 << 0.0, 0.5, wn, 10.0, 1e4;
  const FrequencyResponse r2 = frequency_response(second, w2);
  for (Index k = 0; k < w2.size(); ++k) {
    const Complex s(0.0, w2(k));
    const Complex exact = wn * wn / (s * s + 2.0 * zeta * wn * s + wn * wn);
    // cond(jwI - A) <= ~1e3 here (resonance with zeta = 0.05, companion scaling).
    EXPECT_LE(std::abs(r2.at(k)(0, 0) - exact), 1e-12 * std::abs(exact)) << "w = " << w2(k);
  }
  EXPECT_NEAR(std::abs(r2.at(2)(0, 0)), 1.0 / (2.0 * zeta), 1e-11);  // peak at wn: 1 / (2 zeta)
}

TEST(FrequencyResponse, IntegratorAtZeroIsFlaggedAndFinite) {
  const StateSpace integrator(Matrix::Zero(1, 1), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                              Matrix::Zero(1, 1));
  Vector w(2);
  w << 0.0, 2.0;
  const FrequencyResponse r = frequency_response(integrator, w);
  EXPECT_TRUE(r.near_pole()[0]);
  EXPECT_EQ(r.rcond()(0), 0.0);
  EXPECT_TRUE(std::isfinite(std::abs(r.at(0)(0, 0))));
  EXPECT_GE(std::abs(r.at(0)(0, 0)), 1.0 / kEps);  // the pivot floor eps * max(||M||, 1)
  EXPECT_FALSE(r.near_pole()[1]);
  EXPECT_LE(std::abs(r.at(1)(0, 0) - Complex(0.0, -0.5)), 2.0 * kEps);

  // 1 / (s (s + 1)): at w = 1e-14 cond(jwI - A) ~ 2e14 > 1 / near_pole_rcond.
  Matrix A(2, 2);
  A << 0.0, 1.0, 0.0, -1.0;
  Matrix B(2, 1), C(1, 2);
  B << 0.0, 1.0;
  C << 1.0, 0.0;
  const StateSpace type1(A, B, C, Matrix::Zero(1, 1));
  Vector w2(3);
  w2 << 1e-14, 1e-3, 1.0;
  const FrequencyResponse r2 = frequency_response(type1, w2);
  EXPECT_TRUE(r2.near_pole()[0]);
  EXPECT_LT(r2.rcond()(0), 1e-12);
  EXPECT_FALSE(r2.near_pole()[1]);
  EXPECT_FALSE(r2.near_pole()[2]);
  const Complex s(0.0, 1e-3);
  EXPECT_LE(std::abs(r2.at(1)(0, 0) - 1.0 / (s * (s + 1.0))),
            1e-12 * std::abs(1.0 / (s * (s + 1.0))));
}

TEST(FrequencyResponse, DiscreteSystemsOnTheUnitCircle) {
  const double Ts = 0.01, a = 0.9, b = 0.3;
  const StateSpace first(Matrix::Constant(1, 1, a), Matrix::Ones(1, 1), Matrix::Constant(1, 1, b),
                         Matrix::Zero(1, 1), Ts);  // b / (z - a)
  Vector w(4);
  w << 0.0, 1.0, 100.0, kPi / Ts;
  const FrequencyResponse r = frequency_response(first, w);
  for (Index k = 0; k < w.size(); ++k) {
    const Complex z = std::exp(Complex(0.0, w(k) * Ts));
    EXPECT_LE(std::abs(r.at(k)(0, 0) - b / (z - a)), 8.0 * kEps * std::abs(b / (z - a)));
  }
  EXPECT_NEAR(r.at(0)(0, 0).real(), b / (1.0 - a), 1e-14);   // DC gain
  EXPECT_NEAR(r.at(3)(0, 0).real(), b / (-1.0 - a), 1e-14);  // Nyquist, z = -1
  EXPECT_NEAR(r.at(3)(0, 0).imag(), 0.0, 1e-14);

  // A random stable discrete MIMO system (spectral radius 0.95) against the dense solve.
  const Index n = 15;
  Matrix Ad = random_matrix(n, n, 90);
  Ad *= 0.95 / Eigen::EigenSolver<Matrix>(Ad).eigenvalues().cwiseAbs().maxCoeff();
  const StateSpace sys(Ad, random_matrix(n, 2, 91), random_matrix(3, n, 92),
                       random_matrix(3, 2, 93), 0.1);
  const Vector wd = log_frequency_grid(1e-2, kPi / 0.1, 40);
  const FrequencyResponse rd = frequency_response(sys, wd);
  for (Index k = 0; k < wd.size(); ++k) {
    const Complex z = std::exp(Complex(0.0, wd(k) * 0.1));
    const double bound = 50.0 * n * kEps / rd.rcond()(k);
    EXPECT_LE(relative_difference(rd.at(k), dense_response(sys, z)), std::max(bound, 1e-13));
  }
}

TEST(FrequencyResponse, MimoWithFeedthroughAndArithmetic) {
  const Index n = 6;
  const StateSpace sys(random_stable_matrix(n, 21), random_matrix(n, 2, 22),
                       random_matrix(3, n, 23), random_matrix(3, 2, 24), 0.0, {"force", "torque"},
                       {"x", "y", "z"});
  const Vector w = log_frequency_grid(0.1, 100.0, 20);
  const FrequencyResponse r = frequency_response(sys, w);
  EXPECT_EQ(r.num_outputs(), 3);
  EXPECT_EQ(r.num_inputs(), 2);
  EXPECT_EQ(r.channels().input_names, (std::vector<std::string>{"force", "torque"}));
  for (Index k = 0; k < w.size(); ++k)
    EXPECT_LE(relative_difference(r.at(k), dense_response(sys, Complex(0.0, w(k)))), 1e-12);

  // H(jw) - D -> 0 like 1/w: the D term is really added.
  const FrequencyResponse far = frequency_response(sys, Vector::Constant(1, 1e9));
  EXPECT_LE((far.at(0) - sys.D().cast<Complex>()).norm(), 1e-7 * sys.D().norm());

  // Subtracting the model from its own response leaves exactly zero (same arithmetic).
  const FrequencyResponse zero = r - sys;
  EXPECT_EQ(zero.max_abs_over_channels().maxCoeff(), 0.0);
  const FrequencyResponse twice = r + sys;
  const FrequencyResponse diff = twice - r;
  for (Index k = 0; k < w.size(); ++k) {
    EXPECT_LE(relative_difference(diff.at(k), r.at(k)), 4.0 * kEps);
    EXPECT_NEAR(twice.max_abs_over_channels()(k), 2.0 * r.at(k).cwiseAbs().maxCoeff(),
                8.0 * kEps * r.at(k).cwiseAbs().maxCoeff());
    EXPECT_LE((r.magnitude()[static_cast<std::size_t>(k)] - r.at(k).cwiseAbs()).norm(), 0.0);
  }
}

TEST(FrequencyResponse, StaticGainReturnsDEverywhere) {
  Matrix D(2, 3);
  D << 1, -2, 3, 0.5, 0, -7;
  for (const double Ts : {0.0, 0.05}) {
    const Vector w = log_frequency_grid(1e-3, 10.0, 7);
    const FrequencyResponse r = frequency_response(StateSpace::gain(D, Ts), w);
    for (Index k = 0; k < w.size(); ++k) {
      EXPECT_EQ(r.at(k), D.cast<Complex>());
      EXPECT_EQ(r.rcond()(k), 1.0);
      EXPECT_FALSE(r.near_pole()[static_cast<std::size_t>(k)]);
    }
  }
}

// 1 / (s + 1)^3 has phase -3 atan(w): it crosses -180 degrees at w = sqrt(3), where arg()
// jumps from -180 to +180; the unwrapped phase must follow -3 atan(w) down to -270.
TEST(FrequencyResponse, BodePhaseUnwrapsAcrossMinus180) {
  Matrix A(3, 3);
  A << -1, 1, 0, 0, -1, 1, 0, 0, -1;
  Matrix B(3, 1), C(1, 3);
  B << 0, 0, 1;
  C << 1, 0, 0;
  const StateSpace sys(A, B, C, Matrix::Zero(1, 1));
  const Vector w = log_frequency_grid(1e-2, 1e3, 200);
  const BodeData data = bode(frequency_response(sys, w));
  for (Index k = 0; k < w.size(); ++k) {
    const double expected_phase = -3.0 * std::atan(w(k)) * 180.0 / kPi;
    const double expected_db = -60.0 * std::log10(std::hypot(1.0, w(k)));
    EXPECT_NEAR(data.phase_deg[static_cast<std::size_t>(k)](0, 0), expected_phase, 1e-9);
    EXPECT_NEAR(data.magnitude_db[static_cast<std::size_t>(k)](0, 0), expected_db, 1e-9);
  }
  EXPECT_LT(data.phase_deg.back()(0, 0), -260.0);
}

TEST(FrequencyResponse, SingularValuesAreDescendingRootsOfTheGram) {
  const StateSpace sys(random_stable_matrix(5, 41), random_matrix(5, 3, 42),
                       random_matrix(4, 5, 43), random_matrix(4, 3, 44));
  const FrequencyResponse r = frequency_response(sys, log_frequency_grid(0.1, 10.0, 9));
  const Matrix sigma = singular_values(r);
  ASSERT_EQ(sigma.rows(), 3);
  ASSERT_EQ(sigma.cols(), 9);
  for (Index k = 0; k < sigma.cols(); ++k) {
    const ComplexMatrix gram = r.at(k).adjoint() * r.at(k);
    Vector lambda = Eigen::SelfAdjointEigenSolver<ComplexMatrix>(gram).eigenvalues().reverse();
    for (Index i = 0; i < 3; ++i) {
      if (i > 0) {
        EXPECT_GE(sigma(i - 1, k), sigma(i, k));
      }
      // Eigenvalues of the Gram are accurate to ~eps sigma_max^2 in absolute terms.
      EXPECT_NEAR(sigma(i, k) * sigma(i, k), lambda(i), 50.0 * kEps * lambda(0));
    }
  }
}

TEST(FrequencyGrids, LogGridEndpointsAndConstantRatio) {
  const Vector w = log_frequency_grid(0.2, 2000.0, 9);
  EXPECT_EQ(w(0), 0.2);
  EXPECT_EQ(w(8), 2000.0);
  for (Index k = 1; k < w.size(); ++k) EXPECT_NEAR(w(k) / w(k - 1), std::pow(10.0, 0.5), 1e-13);
  expect_invalid([] { log_frequency_grid(0.0, 1.0, 5); },
                 "w_min: expected a finite value > 0, got 0");
  expect_invalid([] { log_frequency_grid(2.0, 1.0, 5); },
                 "w_max: expected a finite value > w_min = 2, got 1");
  expect_invalid([] { log_frequency_grid(1.0, 2.0, 1); }, "count: expected at least 2, got 1");
}

TEST(FrequencyGrids, DefaultGridSpansPolesAndStopsAtNyquist) {
  Matrix A(2, 2);
  A << -0.5, 0.0, 0.0, -300.0;
  const StateSpace sys(A, Matrix::Ones(2, 1), Matrix::Ones(1, 2), Matrix::Zero(1, 1));
  const Vector w = default_frequency_grid(sys, 50);
  EXPECT_DOUBLE_EQ(w(0), 1e-2);  // decade below 0.5 is 0.1, one more margin: 0.01
  EXPECT_DOUBLE_EQ(w(49), 1e4);  // decade above 300 is 1e3, one more: 1e4
  const StateSpace discrete(Matrix::Constant(1, 1, 0.5), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                            Matrix::Zero(1, 1), 0.01);
  const Vector wd = default_frequency_grid(discrete, 20);
  EXPECT_EQ(wd(19), kPi / 0.01);
  EXPECT_LT(wd(0), std::abs(std::log(0.5)) / 0.01);
  const Vector ws = default_frequency_grid(StateSpace::gain(Matrix::Ones(1, 1)), 3);
  EXPECT_EQ(ws(0), 1e-2);
  EXPECT_EQ(ws(2), 1e2);
  expect_invalid([&] { default_frequency_grid(sys, 1); }, "count: expected at least 2, got 1");
}

TEST(FrequencyResponseData, ConstructorValidatesAndNamesTheProblem) {
  const auto one = [](double value) { return ComplexMatrix::Constant(1, 1, Complex(value)); };
  Vector w(6);
  w << 1.0, 2.0, 5.0, 10.0, 12.5, 12.5;
  std::vector<ComplexMatrix> H(6, one(1.0));
  expect_invalid([&] { FrequencyResponse(w, H); },
                 "frequencies: not strictly increasing at index 5 (12.5 after 12.5)");
  w(5) = 20.0;
  w(1) = std::numeric_limits<double>::quiet_NaN();
  expect_invalid([&] { FrequencyResponse(w, H); },
                 "frequencies: entry 1 is not finite (NaN or Inf)");
  w(1) = 2.0;
  Vector negative = w;
  negative(0) = -1.0;
  expect_invalid([&] { FrequencyResponse(negative, H); },
                 "frequencies: expected frequencies >= 0, got -1 at index 0");
  expect_invalid([&] { FrequencyResponse(w, std::vector<ComplexMatrix>(5, one(1.0))); },
                 "response: expected 6 matrices (one per frequency), got 5");
  std::vector<ComplexMatrix> ragged = H;
  ragged[3] = ComplexMatrix::Zero(2, 1);
  expect_invalid([&] { FrequencyResponse(w, ragged); },
                 "response[3]: expected 1 x 1 like response[0], got 2 x 1");
  std::vector<ComplexMatrix> nan = H;
  nan[2](0, 0) = Complex(0.0, std::numeric_limits<double>::infinity());
  expect_invalid([&] { FrequencyResponse(w, nan); },
                 "response[2]: entry (0, 0) is not finite (NaN or Inf)");

  std::vector<Matrix> coherence(6, Matrix::Constant(1, 1, 0.9));
  EXPECT_NO_THROW(FrequencyResponse(w, H, coherence));
  std::vector<Matrix> wrong_shape = coherence;
  wrong_shape[0] = Matrix::Ones(2, 1);
  expect_invalid([&] { FrequencyResponse(w, H, wrong_shape); },
                 "coherence[0]: expected 1 x 1, got 2 x 1");
  expect_invalid([&] { FrequencyResponse(w, H, std::vector<Matrix>(2, Matrix::Ones(1, 1))); },
                 "coherence: expected 6 matrices (one per frequency), got 2");
  std::vector<Matrix> out_of_range = coherence;
  out_of_range[4](0, 0) = 1.5;
  expect_invalid([&] { FrequencyResponse(w, H, out_of_range); },
                 "coherence[4]: entry (0, 0) is 1.5, expected a value in [0, 1]");
  out_of_range[4](0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(FrequencyResponse(w, H, out_of_range), InvalidInput);
  FrequencyResponseChannels channels;
  channels.input_names = {"a", "b"};
  expect_invalid([&] { FrequencyResponse(w, H, {}, channels); },
                 "channels.input_names: expected 1 entries, got 2");
  expect_invalid([&] { FrequencyResponse(Vector(0), {}); },
                 "frequencies: expected at least 1 frequency, got 0");

  const FrequencyResponse data(w, H, coherence);
  EXPECT_TRUE(data.has_coherence());
  EXPECT_EQ(data.rcond().size(), 0);
  EXPECT_EQ(data.channels().input_names, (std::vector<std::string>{"u1"}));
  EXPECT_EQ(data.channels().output_units, (std::vector<std::string>{""}));
}

TEST(FrequencyResponseData, ArithmeticChecksGridsAndShapes) {
  const StateSpace sys(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                       Matrix::Zero(1, 1));
  Vector w(3);
  w << 0.0, 1.0, 3.0;
  std::vector<ComplexMatrix> H(3, ComplexMatrix::Constant(1, 1, Complex(1.0, 0.0)));
  std::vector<Matrix> coherence(3, Matrix::Constant(1, 1, 0.8));
  const FrequencyResponse data(w, H, coherence);
  const FrequencyResponse residual = data - sys;
  EXPECT_TRUE(residual.has_coherence());
  EXPECT_EQ(residual.rcond().size(), 3);
  // 1 - 1 / (jw + 1) = jw / (jw + 1): zero at w = 0, |.| = 1/sqrt(2) at w = 1.
  EXPECT_EQ(std::abs(residual.at(0)(0, 0)), 0.0);
  EXPECT_NEAR(residual.max_abs_over_channels()(1), std::sqrt(0.5), 4.0 * kEps);

  const StateSpace wide(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 2), Matrix::Ones(1, 1),
                        Matrix::Zero(1, 2));
  expect_invalid([&] { (void)(data - wide); },
                 "sys: expected 1 x 1 (outputs x inputs) like the data, got 1 x 2");
  Vector w_other = w;
  w_other(2) = 4.0;
  const FrequencyResponse other(w_other, H);
  expect_invalid([&] { (void)(data - other); }, "b: frequency grids differ at index 2 (4 vs 3)");
  const FrequencyResponse difference = data - FrequencyResponse(w, H);
  EXPECT_FALSE(difference.has_coherence());
  EXPECT_EQ(difference.max_abs_over_channels().maxCoeff(), 0.0);
}

TEST(FrequencyResponse, RejectsBadFrequenciesAndOptions) {
  const StateSpace sys(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                       Matrix::Zero(1, 1));
  Vector w(3);
  w << 1.0, std::numeric_limits<double>::quiet_NaN(), 3.0;
  expect_invalid([&] { frequency_response(sys, w); }, "w: entry 1 is not finite (NaN or Inf)");
  w(1) = 0.5;
  expect_invalid([&] { frequency_response(sys, w); },
                 "w: not strictly increasing at index 1 (0.5 after 1)");
  w(1) = 2.0;
  FrequencyResponseOptions options;
  options.near_pole_rcond = -1.0;
  expect_invalid([&] { frequency_response(sys, w, options); },
                 "options.near_pole_rcond: expected a value in [0, 1], got -1");
  options.near_pole_rcond = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(frequency_response(sys, w, options), InvalidInput);
  expect_invalid([&] { frequency_response(sys, Vector(0)); },
                 "w: expected at least 1 frequency, got 0");
}

}  // namespace
}  // namespace kestrel::lti

namespace kestrel::lti {
namespace {

// Issue 18: G = c b / (s + a) at w = 1e308 with a = -1e308 ... gave -inf dB (1 / (jw + a)
// was 0: |jw + a|^2 overflowed) and near_pole on every row. Closed form:
// G(jw) = c b / (a + jw), evaluated here in long double.
TEST(FrequencyResponseExtremeScale, ScalarLagMatchesItsClosedFormOverTheDoubleRange) {
  using Real = long double;
  int checked = 0;
  for (int ea : {-300, -150, 0, 150, 300, 308}) {
    for (int ebc : {-300, -100, 0, 100, 300}) {
      const double a = std::pow(10.0, ea), b = std::pow(10.0, ebc), c = std::pow(10.0, ebc / 2);
      const StateSpace sys(Matrix::Constant(1, 1, -a), Matrix::Constant(1, 1, b),
                           Matrix::Constant(1, 1, c), Matrix::Zero(1, 1));
      // The scaled evaluation covers w up to 2^1023 times the scale of A (tested below).
      std::vector<double> grid;
      for (double x : {1e-300, 1e-100, 1.0, 1e100, 1e200, 1e300, 1e308})
        if (x / a <= 1e300) grid.push_back(x);
      const Vector w = Eigen::Map<const Vector>(grid.data(), Index(grid.size()));
      bool representable = true;
      std::vector<std::complex<Real>> exact;
      for (Index k = 0; k < w.size(); ++k) {
        const std::complex<Real> g = Real(c) * Real(b) / std::complex<Real>(Real(a), Real(w(k)));
        const Real size = std::abs(g);
        if (size > 1e307L || size < 1e-300L) representable = false;
        exact.push_back(g);
      }
      if (!representable) continue;
      SCOPED_TRACE("a " + std::to_string(a) + " b " + std::to_string(b) + " c " +
                   std::to_string(c));
      const FrequencyResponse response = frequency_response(sys, w);
      for (Index k = 0; k < w.size(); ++k) {
        const Complex g = response.at(k)(0, 0);
        const std::complex<Real> diff = std::complex<Real>(g.real(), g.imag()) - exact[k];
        EXPECT_LE(double(std::abs(diff) / std::abs(exact[k])), 8 * kEps)
            << "a " << a << " b " << b << " c " << c << " w " << w(k);
        EXPECT_FALSE(response.near_pole()[static_cast<std::size_t>(k)]) << a << " " << w(k);
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, 12);  // the representable (a, b, c) of the grid
}

TEST(FrequencyResponseExtremeScale, PolesThreeHundredDecadesApart) {
  // G = 1 / (s + 1e300) + 1 / (s + 1): the tiny pivot of the scaled diag(-1, -2^-996) was
  // floored at eps ||sI - H|| (0 dB at w = 1e-300 came out as -5687 dB).
  using Real = long double;
  Matrix A(2, 2);
  A << -1e300, 0.0, 0.0, -1.0;
  const StateSpace sys(A, Matrix::Ones(2, 1), Matrix::Ones(1, 2), Matrix::Zero(1, 1));
  Vector w(5);
  w << 1e-300, 1e-98, 1.0, 2e105, 1e308;
  const FrequencyResponse response = frequency_response(sys, w);
  for (Index k = 0; k < w.size(); ++k) {
    const std::complex<Real> s(0.0L, Real(w(k)));
    const std::complex<Real> exact = Real(1) / (s + Real(1e300)) + Real(1) / (s + Real(1));
    const Complex g = response.at(k)(0, 0);
    const std::complex<Real> diff = std::complex<Real>(g.real(), g.imag()) - exact;
    EXPECT_LE(double(std::abs(diff) / std::abs(exact)), 16 * kEps) << "w " << w(k);
  }
}

TEST(FrequencyResponseExtremeScale, FrequencyBeyondTheRangeOfTheScaledLuIsAClearError) {
  // A = -1e-300 at w = 1e200: s / 2^k = 1e500 is no double.
  const StateSpace sys(Matrix::Constant(1, 1, -1e-300), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                       Matrix::Zero(1, 1));
  EXPECT_THROW(frequency_response(sys, Vector::Constant(1, 1e200)), InvalidInput);
  EXPECT_NO_THROW(frequency_response(sys, Vector::Constant(1, 1e-10)));
}

TEST(FrequencyResponseExtremeScale, OverflowingResponseIsAClearError) {
  // 1e200 * 1e200 / |1 + j| is no double.
  const StateSpace sys(Matrix::Constant(1, 1, -1.0), Matrix::Constant(1, 1, 1e200),
                       Matrix::Constant(1, 1, 1e200), Matrix::Zero(1, 1));
  try {
    frequency_response(sys, Vector::Constant(1, 1.0));
    ADD_FAILURE() << "no error";
  } catch (const InvalidInput& error) {
    EXPECT_NE(std::string(error.what()).find("overflows a double"), std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace kestrel::lti
