#include "kestrel/solvers/riccati.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "test_support.hpp"

#ifdef KESTREL_HAVE_SLICOT
#include "kestrel/reference/slicot.hpp"
#endif

namespace kestrel::solvers {
namespace {

using ::testing::HasSubstr;
constexpr double kEps = std::numeric_limits<double>::epsilon();

// A backward-stable solve leaves a relative residual of c n eps; c = 100 covers the
// 2n-dimensional Schur/QZ (~10 n eps) and the iterations' accumulated products.
double residual_tolerance(Index n) { return 100.0 * double(std::max<Index>(n, 1)) * kEps; }

// First-order forward error of a backward-stable solver: c eps / rcond, c = 100 n.
double forward_tolerance(Index n, double rcond) {
  return 100.0 * double(std::max<Index>(n, 1)) * kEps / std::max(rcond, 1e-300);
}

RiccatiOptions with_method(RiccatiMethod method) {
  RiccatiOptions options;
  options.method = method;
  return options;
}

// A stabilizing gain for (A, B) independent of the test's Q, R: the LQR gain for Q = I,
// R = I by the generalized Schur backend (Newton needs one when A is unstable).
Matrix stabilizing_gain(const Matrix& A, const Matrix& B, bool discrete) {
  RiccatiProblem p;
  p.A = A;
  p.B = B;
  p.Q = Matrix::Identity(A.rows(), A.rows());
  p.R = Matrix::Identity(B.cols(), B.cols());
  const RiccatiResult r = discrete ? solve_dare(p, with_method(RiccatiMethod::generalized_schur))
                                   : solve_care(p, with_method(RiccatiMethod::generalized_schur));
  EXPECT_TRUE(r.ok()) << r.message;
  return r.K;
}

RiccatiOptions options_for(RiccatiMethod method, const RiccatiProblem& p, bool discrete) {
  RiccatiOptions options = with_method(method);
  if (method == RiccatiMethod::newton && p.G.size() == 0)
    options.initial_gain = stabilizing_gain(p.A, p.B, discrete);
  return options;
}

RiccatiResult solve(const RiccatiProblem& p, bool discrete, RiccatiMethod method) {
  const RiccatiOptions options = options_for(method, p, discrete);
  return discrete ? solve_dare(p, options) : solve_care(p, options);
}

// Random stabilizable and detectable problem with an unstable A.
RiccatiProblem random_problem(Index n, Index m, std::uint64_t seed, bool discrete) {
  RiccatiProblem p;
  p.A = testing::random_matrix(n, n, seed) * ((discrete ? 1.2 : 1.0) / std::sqrt(double(n)));
  p.B = testing::random_matrix(n, m, seed + 1);
  const Matrix C = testing::random_matrix(n, n, seed + 2) / std::sqrt(double(n));
  p.Q = C.transpose() * C + 0.1 * Matrix::Identity(n, n);
  const Matrix F = testing::random_matrix(m, m, seed + 3) / std::sqrt(double(m));
  p.R = F.transpose() * F + Matrix::Identity(m, m);
  return p;
}

// Scalar CARE 2 a x - b^2 x^2 / r + q = 0, stabilizing root.
double scalar_care(double a, double b, double q, double r) {
  return r * (a + std::sqrt(a * a + b * b * q / r)) / (b * b);
}

// Scalar DARE: b^2 x^2 - (a^2 r - r + q b^2) x - q r = 0, positive root.
double scalar_dare(double a, double b, double q, double r) {
  const double c = a * a * r - r + q * b * b;
  return (c + std::sqrt(c * c + 4.0 * b * b * q * r)) / (2.0 * b * b);
}

#ifdef KESTREL_HAVE_SLICOT
// X by SLICOT SB02OD (extended pencil, JOBB = 'B', no cross term); info as SLICOT sets it.
Matrix slicot_sb02od(const RiccatiProblem& p, bool discrete, int& info) {
  const int n = int(p.A.rows()), m = int(p.B.cols()), pp = 0, n2m = 2 * n + m, n2 = 2 * n;
  Matrix X(n, n), S(n2m, n2m), T(n2m, n2), U(n2, n2), L = Matrix::Zero(n, m);
  Vector ar(n2), ai(n2), beta(n2);
  std::vector<int> iwork(std::max(1, std::max(m, n2))), bwork(n2);
  const int ldwork = std::max({7 * (2 * n + 1) + 16, 16 * n, 2 * n + m, 3 * m}) * 4;
  std::vector<double> dwork(ldwork);
  double rcond = 0.0, tol = 0.0;
  const int ld = std::max(1, n), ldr = std::max(1, m);
  sb02od_(discrete ? "D" : "C", "B", "N", "U", "Z", "S", &n, &m, &pp, p.A.data(), &ld, p.B.data(),
          &ld, p.Q.data(), &ld, p.R.data(), &ldr, L.data(), &ld, &rcond, X.data(), &ld, ar.data(),
          ai.data(), beta.data(), S.data(), &n2m, T.data(), &n2m, U.data(), &n2, &tol, iwork.data(),
          dwork.data(), &ldwork, bwork.data(), &info, 1, 1, 1, 1, 1, 1);
  return X;
}

#endif

struct BackendCase {
  RiccatiMethod method;
  bool discrete;
};

// Readable parameter in failure messages (and no padding bytes printed).
void PrintTo(const BackendCase& c, std::ostream* os) {
  *os << to_string(c.method) << (c.discrete ? " DARE" : " CARE");
}

std::string case_name(const ::testing::TestParamInfo<BackendCase>& info) {
  std::string name(to_string(info.param.method));
  return name + (info.param.discrete ? "_dare" : "_care");
}

std::vector<BackendCase> all_cases() {
  std::vector<BackendCase> cases;
  for (RiccatiMethod m :
       {RiccatiMethod::schur, RiccatiMethod::generalized_schur, RiccatiMethod::newton,
        RiccatiMethod::sign, RiccatiMethod::sda, RiccatiMethod::automatic}) {
    cases.push_back({m, false});
    if (m != RiccatiMethod::sign) cases.push_back({m, true});
  }
  return cases;
}

class RiccatiBackend : public ::testing::TestWithParam<BackendCase> {};

TEST_P(RiccatiBackend, ScalarClosedForm) {
  const auto [method, discrete] = GetParam();
  for (const double a : {-2.0, 0.0, 0.5, 3.0}) {
    RiccatiProblem p;
    p.A = Matrix::Constant(1, 1, a);
    p.B = Matrix::Constant(1, 1, 2.0);
    p.Q = Matrix::Constant(1, 1, 3.0);
    p.R = Matrix::Constant(1, 1, 0.5);
    const double exact = discrete ? scalar_dare(a, 2.0, 3.0, 0.5) : scalar_care(a, 2.0, 3.0, 0.5);
    const RiccatiResult r = solve(p, discrete, method);
    ASSERT_TRUE(r.ok()) << "a = " << a << ": " << r.message;
    // Scalar problems are perfectly conditioned up to the rcond the certificate reports.
    EXPECT_NEAR(r.X(0, 0), exact, forward_tolerance(1, r.rcond) * exact) << "a = " << a;
    EXPECT_LE(r.relative_residual, residual_tolerance(1));
    EXPECT_GT(r.closed_loop_margin, 0.0);
    EXPECT_GT(r.rcond, 0.0);
    const double gain = discrete ? 2.0 * exact * a / (0.5 + 4.0 * exact) : 2.0 * exact / 0.5;
    EXPECT_NEAR(r.K(0, 0), gain, 1e-12 * std::abs(gain) + 1e-14);
    EXPECT_FALSE(r.method.empty());
    EXPECT_GE(r.seconds, 0.0);
  }
}

TEST_P(RiccatiBackend, DiagonalSystemDecouples) {
  const auto [method, discrete] = GetParam();
  const Vector a = (Vector(4) << -1.0, 0.3, 2.0, 0.0).finished();
  const Vector q = (Vector(4) << 1.0, 2.0, 0.5, 4.0).finished();
  const Vector rr = (Vector(4) << 1.0, 0.25, 3.0, 1.0).finished();
  RiccatiProblem p;
  p.A = a.asDiagonal();
  p.B = Matrix::Identity(4, 4);
  p.Q = q.asDiagonal();
  p.R = rr.asDiagonal();
  const RiccatiResult r = solve(p, discrete, method);
  ASSERT_TRUE(r.ok()) << r.message;
  Matrix exact = Matrix::Zero(4, 4);
  for (Index i = 0; i < 4; ++i)
    exact(i, i) = discrete ? scalar_dare(a(i), 1, q(i), rr(i)) : scalar_care(a(i), 1, q(i), rr(i));
  EXPECT_LE(testing::relative_difference(r.X, exact), forward_tolerance(4, r.rcond));
  EXPECT_LE(r.relative_residual, residual_tolerance(4));
}

TEST_P(RiccatiBackend, RandomStabilizableSystems) {
  const auto [method, discrete] = GetParam();
  for (const Index n : {2, 5, 20, 60}) {
    const Index m = std::max<Index>(1, n / 4);
    const RiccatiProblem p = random_problem(n, m, 1000 + std::uint64_t(n), discrete);
    const RiccatiResult r = solve(p, discrete, method);
    ASSERT_TRUE(r.ok()) << "n = " << n << ": " << r.message;
    EXPECT_LE(r.relative_residual, residual_tolerance(n)) << "n = " << n;
    EXPECT_GT(r.closed_loop_margin, 0.0) << "n = " << n;
    EXPECT_LE(r.symmetry_defect, 1e-6) << "n = " << n;  // before symmetrization
    EXPECT_EQ((r.X - r.X.transpose()).norm(), 0.0);
    // The stabilizing solution of a problem with Q > 0 is positive definite.
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix>(r.X).eigenvalues().minCoeff(), 0.0);
    // The reported bound must cover the true error against an independent backend.
    const RiccatiResult ref = solve(p, discrete, RiccatiMethod::generalized_schur);
    ASSERT_TRUE(ref.ok()) << ref.message;
    const double difference = testing::relative_difference(r.X, ref.X);
    EXPECT_LE(difference, forward_tolerance(n, std::min(r.rcond, ref.rcond))) << "n = " << n;
    EXPECT_LE(difference, 10.0 * (r.forward_error_bound + ref.forward_error_bound) + 1e-15)
        << "n = " << n;
    EXPECT_GT(r.forward_error_bound, 0.0);
  }
}

TEST_P(RiccatiBackend, Size100) {
  const auto [method, discrete] = GetParam();
  const RiccatiProblem p = random_problem(100, 10, 77, discrete);
  const RiccatiResult r = solve(p, discrete, method);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LE(r.relative_residual, residual_tolerance(100));
  EXPECT_GT(r.closed_loop_margin, 0.0);
}

TEST_P(RiccatiBackend, DescriptorMatchesReducedProblem) {
  const auto [method, discrete] = GetParam();
  const Index n = 6;
  RiccatiProblem p = random_problem(n, 2, 31, discrete);
  p.E = Matrix::Identity(n, n) + 0.3 * testing::random_matrix(n, n, 32) / std::sqrt(double(n));
  const RiccatiResult r = solve(p, discrete, method);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LE(r.relative_residual, residual_tolerance(n));
  // Y = E'XE solves the equation with (E^-1 A, E^-1 B) and E = I.
  RiccatiProblem reduced = p;
  reduced.E.resize(0, 0);
  reduced.A = p.E.lu().solve(p.A);
  reduced.B = p.E.lu().solve(p.B);
  const RiccatiResult y = solve(reduced, discrete, RiccatiMethod::generalized_schur);
  ASSERT_TRUE(y.ok()) << y.message;
  EXPECT_LE(testing::relative_difference(p.E.transpose() * r.X * p.E, y.X),
            forward_tolerance(n, std::min(r.rcond, y.rcond)));
}

TEST_P(RiccatiBackend, CrossTermMatchesShiftedProblem) {
  const auto [method, discrete] = GetParam();
  const Index n = 5, m = 2;
  RiccatiProblem p = random_problem(n, m, 41, discrete);
  p.S = 0.2 * testing::random_matrix(n, m, 42);
  const RiccatiResult r = solve(p, discrete, method);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LE(r.relative_residual, residual_tolerance(n));
  // Completing the square: the same X solves the problem with A - B R^-1 S',
  // Q - S R^-1 S' and no cross term, for the CARE and for the DARE.
  RiccatiProblem shifted = p;
  const Matrix RiSt = p.R.lu().solve(p.S.transpose());
  shifted.A = p.A - p.B * RiSt;
  shifted.Q = p.Q - p.S * RiSt;
  shifted.Q = 0.5 * (shifted.Q + shifted.Q.transpose());
  shifted.S.resize(0, 0);
  const RiccatiResult s = solve(shifted, discrete, RiccatiMethod::generalized_schur);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_LE(testing::relative_difference(r.X, s.X),
            forward_tolerance(n, std::min(r.rcond, s.rcond)));
  // K differs by R^-1 S' (CARE) exactly; check the gain definition directly.
  const Matrix K = discrete ? Matrix((p.R + p.B.transpose() * r.X * p.B)
                                         .lu()
                                         .solve(p.B.transpose() * r.X * p.A + p.S.transpose()))
                            : Matrix(p.R.lu().solve(p.B.transpose() * r.X + p.S.transpose()));
  EXPECT_LE(testing::relative_difference(r.K, K), 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Backends, RiccatiBackend, ::testing::ValuesIn(all_cases()), case_name);

// CAREX 1.1 (Laub 1979, example 1): A = [0 1; 0 0], G = e2 e2', Q = diag(1, 2), X = [2 1; 1 2].
class CarexBackend : public ::testing::TestWithParam<RiccatiMethod> {};

TEST_P(CarexBackend, Example11ClosedForm) {
  RiccatiProblem p;
  p.A = (Matrix(2, 2) << 0, 1, 0, 0).finished();
  p.Q = (Matrix(2, 2) << 1, 0, 0, 2).finished();
  const Matrix exact = (Matrix(2, 2) << 2, 1, 1, 2).finished();
  RiccatiProblem g_form = p;
  g_form.G = (Matrix(2, 2) << 0, 0, 0, 1).finished();
  p.B = (Matrix(2, 1) << 0, 1).finished();
  p.R = Matrix::Identity(1, 1);
  for (const RiccatiProblem* problem : {&p, &g_form}) {
    RiccatiOptions options = with_method(GetParam());
    if (GetParam() == RiccatiMethod::newton && problem == &p)
      options.initial_gain =
          (Matrix(1, 2) << 1, 1).finished();  // A - BK has poles -0.5 +- i/2*sqrt3
    const RiccatiResult r = solve_care(*problem, options);
    if (GetParam() == RiccatiMethod::newton && problem == &g_form) {
      // A is not stable and the G form has no gain to start from: say so.
      EXPECT_EQ(r.status, Status::invalid_input);
      EXPECT_THAT(r.message, HasSubstr("stabilizing"));
      continue;
    }
    ASSERT_TRUE(r.ok()) << r.message;
    // SLICOT's reference rcond for CAREX 1.1 is 1.3e-1 (docs/algorithms.md); ours estimates the
    // same Byers/Sun quantity (1.4e-1), up to the estimator's norms.
    EXPECT_GT(r.rcond, 0.1);
    EXPECT_LT(r.rcond, 0.2);
    EXPECT_LE(testing::relative_difference(r.X, exact), forward_tolerance(2, r.rcond));
    EXPECT_LE(r.relative_residual, residual_tolerance(2));
    EXPECT_EQ(r.K.rows(), problem == &p ? 1 : 0);
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, CarexBackend,
                         ::testing::Values(RiccatiMethod::schur, RiccatiMethod::generalized_schur,
                                           RiccatiMethod::newton, RiccatiMethod::sign,
                                           RiccatiMethod::sda, RiccatiMethod::automatic),
                         [](const auto& info) { return std::string(to_string(info.param)); });

// The G form 0 = Q + A'X + XA - X G X with G = B R^-1 B' has the same solution.
TEST_P(CarexBackend, GFormMatchesBRForm) {
  const Index n = 8;
  RiccatiProblem p = random_problem(n, 3, 51, false);
  p.A = testing::random_stable_matrix(n, 52, 0.2, 3.0);  // Newton may start from K0 = 0
  RiccatiProblem g_form;
  g_form.A = p.A;
  g_form.Q = p.Q;
  g_form.G = p.B * p.R.lu().solve(p.B.transpose());
  g_form.G = 0.5 * (g_form.G + g_form.G.transpose()).eval();
  const RiccatiResult r = solve_care(g_form, with_method(GetParam()));
  ASSERT_TRUE(r.ok()) << r.message;
  const RiccatiResult ref = solve_care(p, with_method(RiccatiMethod::generalized_schur));
  ASSERT_TRUE(ref.ok()) << ref.message;
  EXPECT_LE(testing::relative_difference(r.X, ref.X),
            forward_tolerance(n, std::min(r.rcond, ref.rcond)));
  EXPECT_LE(r.relative_residual, residual_tolerance(n));
  EXPECT_EQ(r.K.size(), 0);
}

// H-inf type CARE, R = diag(-gamma^2 I, I) indefinite: G = B2 B2' - gamma^-2 B1 B1'.
TEST(RiccatiIndefinite, HinfTypeRWithSchurAndGeneralizedSchur) {
  const Index n = 6;
  const Matrix A = testing::random_matrix(n, n, 61) / std::sqrt(double(n));
  const Matrix B1 = testing::random_matrix(n, 2, 62), B2 = testing::random_matrix(n, 2, 63);
  const double gamma = 10.0;
  RiccatiProblem p;
  p.A = A;
  p.B.resize(n, 4);
  p.B << B1, B2;
  p.Q = Matrix::Identity(n, n);
  p.R = Matrix::Zero(4, 4);
  p.R.diagonal() << -gamma * gamma, -gamma * gamma, 1.0, 1.0;
  RiccatiProblem g_form;
  g_form.A = A;
  g_form.Q = p.Q;
  g_form.G = B2 * B2.transpose() - B1 * B1.transpose() / (gamma * gamma);
  const RiccatiResult ref = solve_care(g_form, with_method(RiccatiMethod::generalized_schur));
  ASSERT_TRUE(ref.ok()) << ref.message;
  for (const RiccatiMethod method :
       {RiccatiMethod::generalized_schur, RiccatiMethod::schur, RiccatiMethod::automatic}) {
    const RiccatiResult r = solve_care(p, with_method(method));
    ASSERT_TRUE(r.ok()) << to_string(method) << ": " << r.message;
    EXPECT_LE(r.relative_residual, residual_tolerance(n)) << to_string(method);
    EXPECT_GT(r.closed_loop_margin, 0.0);
    EXPECT_LE(testing::relative_difference(r.X, ref.X),
              forward_tolerance(n, std::min(r.rcond, ref.rcond)))
        << to_string(method);
  }
}

// random_problem with A shifted left so that only a few eigenvalues are unstable: with one or
// two inputs a 40-50 state system is then still well stabilizable (the unshifted one has about
// half its eigenvalues unstable, beyond what one input can move in floating point).
RiccatiProblem mostly_stable_problem(Index n, Index m, std::uint64_t seed, bool discrete) {
  RiccatiProblem p = random_problem(n, m, seed, discrete);
  if (discrete)
    p.A *= 0.9;
  else
    p.A.diagonal().array() -= 0.8;
  return p;
}

// The CARE p by SDA with its factored G against the same doubling run dense on the G form
// (same X to the condition's accuracy, same number of steps within one) and against the
// Hamiltonian Schur method.
void expect_factored_doubling_matches(const RiccatiProblem& p, const std::string& label) {
  const Index n = p.A.rows();
  RiccatiProblem g_form;
  g_form.A = p.A;
  g_form.Q = p.Q;
  g_form.G = p.B * p.R.ldlt().solve(p.B.transpose());
  const RiccatiResult factored = solve_care(p, with_method(RiccatiMethod::sda));
  const RiccatiResult dense = solve_care(g_form, with_method(RiccatiMethod::sda));
  const RiccatiResult schur = solve_care(p, with_method(RiccatiMethod::schur));
  ASSERT_TRUE(factored.ok()) << label << ": " << factored.message;
  ASSERT_TRUE(dense.ok()) << dense.message;
  ASSERT_TRUE(schur.ok()) << schur.message;
  EXPECT_LE(factored.relative_residual, residual_tolerance(n)) << label;
  EXPECT_NEAR(factored.iterations, dense.iterations, 1) << label;
  const double tolerance = forward_tolerance(n, std::min(factored.rcond, schur.rcond));
  EXPECT_LE(testing::relative_difference(factored.X, dense.X), tolerance) << label;
  EXPECT_LE(testing::relative_difference(factored.X, schur.X), tolerance) << label;
}

// SDA carries G = B R^-1 B' factored while its rank is at most n / 4 (m <= n / 4); the G form
// has no factor and runs every step dense. Both are the same doubling in exact arithmetic:
// same X to the condition's accuracy, same number of steps, and both agree with the
// Hamiltonian Schur method.
TEST(RiccatiSdaFactored, MatchesDenseDoublingAndSchur) {
  for (const Index m : {1, 3, 12}) {
    const Index n = 48;
    const RiccatiProblem p = mostly_stable_problem(n, m, 500 + std::uint64_t(m), false);
    expect_factored_doubling_matches(p, "m = " + std::to_string(m));
  }
}

// The factored G with an indefinite R (H-inf type, G = B2 B2' - B1 B1' / gamma^2), a
// descriptor E, and the DARE, each against the generalized Schur method.
TEST(RiccatiSdaFactored, IndefiniteDescriptorAndDiscrete) {
  const Index n = 40;
  RiccatiProblem hinf = mostly_stable_problem(n, 2, 71, false);
  hinf.R = Matrix::Zero(2, 2);
  hinf.R.diagonal() << -2500.0, 1.0;  // gamma = 50; at gamma = 32 the pencil has jw-axis eigenvalues
  RiccatiProblem descriptor = mostly_stable_problem(n, 3, 72, false);
  descriptor.E =
      Matrix::Identity(n, n) + 0.3 * testing::random_matrix(n, n, 73) / std::sqrt(double(n));
  const RiccatiProblem discrete = mostly_stable_problem(n, 2, 74, true);
  struct Case {
    const char* name;
    const RiccatiProblem* problem;
    bool discrete;
  };
  for (const Case c : {Case{"hinf", &hinf, false}, Case{"descriptor", &descriptor, false},
                       Case{"dare", &discrete, true}}) {
    const RiccatiResult r = solve(*c.problem, c.discrete, RiccatiMethod::sda);
    const RiccatiResult ref = solve(*c.problem, c.discrete, RiccatiMethod::generalized_schur);
    ASSERT_TRUE(r.ok()) << c.name << ": " << r.message;
    ASSERT_TRUE(ref.ok()) << c.name << ": " << ref.message;
    EXPECT_LE(r.relative_residual, residual_tolerance(n)) << c.name;
    EXPECT_LE(testing::relative_difference(r.X, ref.X),
              forward_tolerance(n, std::min(r.rcond, ref.rcond)))
        << c.name;
  }
}

// With Q = C'C of low rank as well, SDA carries H factored too (Q = L L' by pivoted
// Cholesky); the G form runs the same doubling dense. An indefinite Q of low rank keeps H
// dense, and Q = 0 with a stable A gives X = 0. CARE against the dense doubling and Schur,
// DARE against the generalized Schur method.
TEST(RiccatiSdaFactored, LowRankWeightMatchesDenseDoubling) {
  const Index n = 48;
  for (const Index p : {1, 4, 12}) {
    RiccatiProblem care = mostly_stable_problem(n, 2, 600 + std::uint64_t(p), false);
    const Matrix C = testing::random_matrix(p, n, 610 + std::uint64_t(p));
    care.Q = C.transpose() * C;
    expect_factored_doubling_matches(care, "p = " + std::to_string(p));

    RiccatiProblem dare = mostly_stable_problem(n, 2, 620 + std::uint64_t(p), true);
    dare.Q = care.Q;
    const RiccatiResult d = solve_dare(dare, with_method(RiccatiMethod::sda));
    const RiccatiResult ref = solve_dare(dare, with_method(RiccatiMethod::generalized_schur));
    ASSERT_TRUE(d.ok()) << "dare p = " << p << ": " << d.message;
    ASSERT_TRUE(ref.ok()) << ref.message;
    EXPECT_LE(d.relative_residual, residual_tolerance(n)) << "dare p = " << p;
    EXPECT_LE(testing::relative_difference(d.X, ref.X),
              forward_tolerance(n, std::min(d.rcond, ref.rcond)))
        << "dare p = " << p;
  }
  // Indefinite Q = c1 c1' - c2 c2' / 1000 and a stable A (at / 100 the Hamiltonian has
  // eigenvalues on the axis): the Cholesky factor is refused and H stays dense.
  RiccatiProblem indefinite = mostly_stable_problem(n, 3, 630, false);
  indefinite.A.diagonal().array() -= 1.0;
  const Matrix c = testing::random_matrix(n, 2, 631);
  indefinite.Q = c.col(0) * c.col(0).transpose() - 0.001 * c.col(1) * c.col(1).transpose();
  const RiccatiResult r = solve_care(indefinite, with_method(RiccatiMethod::sda));
  const RiccatiResult ref = solve_care(indefinite, with_method(RiccatiMethod::schur));
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_TRUE(ref.ok()) << ref.message;
  EXPECT_LE(r.relative_residual, residual_tolerance(n));
  EXPECT_LE(testing::relative_difference(r.X, ref.X),
            forward_tolerance(n, std::min(r.rcond, ref.rcond)));
  // Q = 0, A stable: X = 0 (H0 = 0 has rank 0).
  RiccatiProblem zero = mostly_stable_problem(n, 2, 640, false);
  zero.A.diagonal().array() -= 2.0 * zero.A.norm();
  zero.Q.setZero();
  const RiccatiResult z = solve_care(zero, with_method(RiccatiMethod::sda));
  ASSERT_TRUE(z.ok()) << z.message;
  EXPECT_EQ(z.X.norm(), 0.0);
}

// Random CAREs and DAREs whose G and Q both have low rank, so that SDA runs every kind of
// step (both factored, G alone, dense, and the late steps with A of low rank, which half of
// these cases reach) and every switch between them: wherever SDA and the
// generalized Schur method both certify X, they agree within ten times the sum of their
// forward-error bounds (a certified X is never silently wrong), and SDA certifies most.
TEST(RiccatiSdaFactored, RandomLowRankSweepAgreesWithinTheBounds) {
  int cases = 0, certified = 0;
  for (const Index n : {40, 80})
    for (const Index m : {Index(1), n / 10, n / 5})
      for (const Index p : {Index(1), n / 10, n / 4})
        for (const bool discrete : {false, true})
          for (std::uint64_t seed = 1; seed <= 2; ++seed) {
            const std::uint64_t s0 = seed * 1000 + std::uint64_t(n * 7 + m * 3 + p) +
                                     (discrete ? 99991 : 0);
            RiccatiProblem problem;
            problem.A = testing::random_matrix(n, n, s0) / std::sqrt(double(n));
            if (discrete)
              problem.A *= 1.1;
            else
              problem.A.diagonal().array() -= 0.3;
            problem.B = testing::random_matrix(n, m, s0 + 1);
            const Matrix C = testing::random_matrix(p, n, s0 + 2);
            problem.Q = C.transpose() * C;
            problem.R = Matrix::Identity(m, m);
            const RiccatiResult r = solve(problem, discrete, RiccatiMethod::sda);
            const RiccatiResult ref = solve(problem, discrete, RiccatiMethod::generalized_schur);
            if (!ref.ok()) continue;
            ++cases;
            if (!r.ok()) continue;
            ++certified;
            EXPECT_LE(testing::relative_difference(r.X, ref.X),
                      10.0 * (r.forward_error_bound + ref.forward_error_bound))
                << "n " << n << " m " << m << " rank(Q) " << p << (discrete ? " dare" : " care")
                << " seed " << seed;
          }
  EXPECT_GE(cases, 60);
  EXPECT_GE(certified, cases / 2);
}

// DARE with singular R = 0 (R + B'XB > 0): only gschur applies; schur, newton say so.
TEST(RiccatiSingularR, DareWithZeroRByGeneralizedSchur) {
  const Index n = 5;
  RiccatiProblem p = random_problem(n, 2, 71, true);
  p.R = Matrix::Zero(2, 2);
  const RiccatiResult r = solve_dare(p, with_method(RiccatiMethod::generalized_schur));
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LE(r.relative_residual, residual_tolerance(n));
  EXPECT_GT(r.closed_loop_margin, 0.0);
  // Continuity in R: the solution for R = delta I is within O(delta) of it.
  RiccatiProblem near = p;
  near.R = 1e-9 * Matrix::Identity(2, 2);
  const RiccatiResult s = solve_dare(near, with_method(RiccatiMethod::generalized_schur));
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_LE(testing::relative_difference(s.X, r.X), 1e-6);
  for (const RiccatiMethod method :
       {RiccatiMethod::schur, RiccatiMethod::newton, RiccatiMethod::sda}) {
    const RiccatiResult bad = solve_dare(p, with_method(method));
    EXPECT_EQ(bad.status, Status::invalid_input) << to_string(method);
    EXPECT_THAT(bad.message, HasSubstr("R is singular")) << to_string(method);
    EXPECT_THAT(bad.message, HasSubstr("use gschur")) << to_string(method);
  }
  // automatic goes straight to gschur.
  const RiccatiResult a = solve_dare(p);
  ASSERT_TRUE(a.ok()) << a.message;
  EXPECT_EQ(a.method, "gschur");
}

// CARE with R = diag(1, 1e-13): singular for B R^-1 B' (schur, newton refuse and point to
// gschur), not for the extended pencil. An exactly singular R makes the CARE undefined.
TEST(RiccatiSingularR, CareSchurAndNewtonSuggestGeneralizedSchur) {
  const Index n = 4;
  RiccatiProblem p = random_problem(n, 2, 72, false);
  p.R = Matrix::Zero(2, 2);
  p.R(0, 0) = 1.0;
  p.R(1, 1) = 1e-13;
  for (const RiccatiMethod method : {RiccatiMethod::schur, RiccatiMethod::newton}) {
    const RiccatiResult r = solve_care(p, with_method(method));
    EXPECT_EQ(r.status, Status::invalid_input);
    EXPECT_THAT(r.message, HasSubstr("rcond(R)"));
    EXPECT_THAT(r.message, HasSubstr("use gschur"));
  }
  const RiccatiResult g = solve_care(p, with_method(RiccatiMethod::generalized_schur));
  ASSERT_TRUE(g.ok()) << g.message;
  EXPECT_GT(g.closed_loop_margin, 0.0);
  // The residual of the R^-1 form loses digits through K = R^-1 (B'X + S'): it is only
  // evaluated to ~ kappa(R) eps = 2e-3 here; what it shows must stay below that.
  EXPECT_LE(g.relative_residual, 1e3 * kEps * 1e13);
#ifdef KESTREL_HAVE_SLICOT
  int info = -1;
  const Matrix ref = slicot_sb02od(p, false, info);
  ASSERT_EQ(info, 0);
  // Both methods are backward stable on the same pencil; X itself is well determined.
  EXPECT_LE(testing::relative_difference(g.X, ref), 1e-8);
#endif
  EXPECT_EQ(solve_care(p).method, "gschur");
  p.R(1, 1) = 0.0;
  const RiccatiResult singular = solve_care(p, with_method(RiccatiMethod::generalized_schur));
  EXPECT_EQ(singular.status, Status::invalid_input);
  EXPECT_THAT(singular.message, HasSubstr("R: expected a nonsingular matrix for the CARE"));
}

// Unstable, uncontrollable mode: no stabilizing solution, whatever the backend.
TEST(RiccatiFailure, UnstabilizablePair) {
  RiccatiProblem p;
  p.A = (Matrix(2, 2) << 1, 0, 0, -1).finished();
  p.B = (Matrix(2, 1) << 0, 1).finished();
  p.Q = Matrix::Identity(2, 2);
  p.R = Matrix::Identity(1, 1);
  for (const RiccatiMethod method :
       {RiccatiMethod::schur, RiccatiMethod::generalized_schur, RiccatiMethod::automatic}) {
    for (const bool discrete : {false, true}) {
      RiccatiProblem q = p;
      if (discrete) q.A(0, 0) = 2.0;
      const RiccatiResult r =
          discrete ? solve_dare(q, with_method(method)) : solve_care(q, with_method(method));
      EXPECT_EQ(r.status, Status::no_stabilizing_solution) << to_string(method) << " " << r.message;
      EXPECT_THAT(r.message, ::testing::AnyOf(HasSubstr("U11"), HasSubstr("not stabilizing"),
                                              HasSubstr("stable")))
          << to_string(method);
    }
  }
  for (const RiccatiMethod method : {RiccatiMethod::sign, RiccatiMethod::sda}) {
    const RiccatiResult r = solve_care(p, with_method(method));
    EXPECT_FALSE(r.ok()) << to_string(method);
    EXPECT_FALSE(r.message.empty());
  }
  // Newton from K0 = 0: not stabilizing, and it says so.
  const RiccatiResult r = solve_care(p, with_method(RiccatiMethod::newton));
  EXPECT_EQ(r.status, Status::invalid_input);
  EXPECT_THAT(r.message, HasSubstr("not stabilizing"));
}

// Undamped oscillator, B = 0, Q = 0: Hamiltonian eigenvalues +-i on the axis.
TEST(RiccatiFailure, EigenvalueOnImaginaryAxisIsNamed) {
  RiccatiProblem p;
  p.A = (Matrix(2, 2) << 0, 1, -1, 0).finished();
  p.B = Matrix::Zero(2, 1);
  p.Q = Matrix::Zero(2, 2);
  p.R = Matrix::Identity(1, 1);
  for (const RiccatiMethod method : {RiccatiMethod::schur, RiccatiMethod::generalized_schur}) {
    const RiccatiResult r = solve_care(p, with_method(method));
    EXPECT_EQ(r.status, Status::eigenvalues_on_axis) << to_string(method) << ": " << r.message;
    EXPECT_THAT(r.message, HasSubstr("imaginary axis"));
    EXPECT_THAT(r.message, HasSubstr("1i"));  // the eigenvalue +-1i
  }
  // A rotation in discrete time: eigenvalues on the unit circle.
  RiccatiProblem d = p;
  d.A = (Matrix(2, 2) << 0.6, 0.8, -0.8, 0.6).finished();
  for (const RiccatiMethod method : {RiccatiMethod::schur, RiccatiMethod::generalized_schur}) {
    const RiccatiResult r = solve_dare(d, with_method(method));
    EXPECT_EQ(r.status, Status::eigenvalues_on_axis) << to_string(method) << ": " << r.message;
    EXPECT_THAT(r.message, HasSubstr("unit circle"));
    EXPECT_THAT(r.message, HasSubstr("0.6"));
  }
  EXPECT_FALSE(solve_care(p, with_method(RiccatiMethod::sign)).ok());
  EXPECT_FALSE(solve_care(p, with_method(RiccatiMethod::sda)).ok());
  const RiccatiResult automatic = solve_care(p);
  EXPECT_EQ(automatic.status, Status::eigenvalues_on_axis) << automatic.message;
  // sda fails, the Hamiltonian Schur method names the axis, and so does the last resort,
  // gschur, whose verdict stands.
  EXPECT_EQ(automatic.method, "sda->schur->gschur");
}

TEST(RiccatiFailure, InvalidInputNamesTheArgument) {
  const RiccatiProblem good = random_problem(3, 1, 81, false);
  auto expect_invalid = [](const RiccatiResult& r, const std::string& what) {
    EXPECT_EQ(r.status, Status::invalid_input) << what;
    EXPECT_THAT(r.message, HasSubstr(what));
  };
  RiccatiProblem p = good;
  p.Q(0, 1) += 1e-3;
  expect_invalid(solve_care(p), "Q: expected a symmetric matrix, ||M - M'||_F / ||M||_F = ");
  p = good;
  p.R = (Matrix(1, 1) << 1).finished();
  p.A(1, 2) = std::numeric_limits<double>::quiet_NaN();
  expect_invalid(solve_care(p), "A:");
  p = good;
  p.B = Matrix::Ones(2, 1);
  expect_invalid(solve_dare(p), "B: expected 3 x 1, got 2 x 1");
  p = good;
  p.R = Matrix::Identity(2, 2);
  expect_invalid(solve_care(p), "R: expected 1 x 1");
  p = good;
  p.S = Matrix::Ones(3, 2);
  expect_invalid(solve_care(p), "S: expected 3 x 1");
  p = good;
  p.E = Matrix::Zero(3, 3);
  expect_invalid(solve_care(p), "E: expected a nonsingular");
  p = good;
  p.G = Matrix::Identity(3, 3);
  expect_invalid(solve_care(p), "G: the G form excludes B, R and S");
  RiccatiProblem g;
  g.A = good.A;
  g.Q = good.Q;
  g.G = Matrix::Identity(3, 3);
  expect_invalid(solve_dare(g), "G: the G form is for the CARE only");
  g.G(0, 2) = 1.0;
  expect_invalid(solve_care(g), "G: expected a symmetric matrix");
  expect_invalid(solve_dare(good, with_method(RiccatiMethod::sign)),
                 "sign backend solves CARE only");
  RiccatiOptions options;
  options.max_iterations = 0;
  expect_invalid(solve_care(good, options), "options.max_iterations");
  options = with_method(RiccatiMethod::newton);
  options.initial_gain = Matrix::Zero(2, 3);
  expect_invalid(solve_care(good, options), "options.initial_gain: expected 1 x 3");
  // A gain that is not stabilizing: A - B K0 for K0 = 0 and an antistable A.
  p = good;
  p.A = -testing::random_stable_matrix(3, 82);
  options.initial_gain = Matrix::Zero(1, 3);
  expect_invalid(solve_care(p, options), "options.initial_gain: A - B K0 is not stabilizing");
  EXPECT_THROW(riccati_method_from_string("laub"), InvalidInput);
  EXPECT_EQ(riccati_method_from_string("gschur"), RiccatiMethod::generalized_schur);
  EXPECT_EQ(riccati_method_from_string("auto"), RiccatiMethod::automatic);
}

TEST(RiccatiCertificate, EmptyProblemIsSolved) {
  RiccatiProblem p;
  p.A = Matrix::Zero(0, 0);
  p.B = Matrix::Zero(0, 2);
  p.Q = Matrix::Zero(0, 0);
  p.R = Matrix::Identity(2, 2);
  for (const bool discrete : {false, true}) {
    const RiccatiResult r = discrete ? solve_dare(p) : solve_care(p);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(r.X.size(), 0);
    EXPECT_EQ(r.K.rows(), 2);
    EXPECT_EQ(r.K.cols(), 0);
  }
}

// Kronecker form of the operators in Byers' / Sun's condition number; the 1-norm estimate
// (Hager/Higham) is a lower bound within a small factor of the exact 1-norm.
double exact_condition(const RiccatiProblem& p, const Matrix& X, bool discrete) {
  const Index n = p.A.rows();
  const Matrix I = Matrix::Identity(n, n);
  const Matrix G = p.B * p.R.lu().solve(p.B.transpose());
  const Matrix Ac = discrete ? Matrix((I + G * X).lu().solve(p.A)) : Matrix(p.A - G * X);
  auto kron = [](const Matrix& a, const Matrix& b) {
    Matrix k(a.rows() * b.rows(), a.cols() * b.cols());
    for (Index i = 0; i < a.rows(); ++i)
      for (Index j = 0; j < a.cols(); ++j)
        k.block(i * b.rows(), j * b.cols(), b.rows(), b.cols()) = a(i, j) * b;
    return k;
  };
  // vec(Z') = P vec(Z).
  Matrix P = Matrix::Zero(n * n, n * n);
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < n; ++j) P(i * n + j, j * n + i) = 1.0;
  const Matrix Omega = discrete ? Matrix(kron(Ac.transpose(), Ac.transpose()) - kron(I, I))
                                : Matrix(kron(I, Ac.transpose()) + kron(Ac.transpose(), I));
  const Matrix M = discrete ? Matrix(X * Ac) : X;
  const Matrix L = kron(M.transpose(), I) * P + kron(I, M.transpose());  // Z'M + M'Z
  const Matrix Pm = kron(M.transpose(), M.transpose());                  // M'Z M
  const Matrix Oinv = Omega.inverse();
  auto norm1 = [](const Matrix& m) { return m.cwiseAbs().colwise().sum().maxCoeff(); };
  return (p.A.norm() * norm1(Oinv * L) + p.Q.norm() * norm1(Oinv) + G.norm() * norm1(Oinv * Pm)) /
         X.norm();
}

TEST(RiccatiCertificate, ConditionEstimateMatchesKroneckerForm) {
  for (const bool discrete : {false, true}) {
    for (const std::uint64_t seed : {91u, 92u, 93u}) {
      const RiccatiProblem p = random_problem(4, 2, seed, discrete);
      const RiccatiResult r = solve(p, discrete, RiccatiMethod::generalized_schur);
      ASSERT_TRUE(r.ok()) << r.message;
      const double exact_rcond = 1.0 / exact_condition(p, r.X, discrete);
      // The certificate reports 3 ||L||_1 for the joint operator L (riccati.cpp), which lies
      // in [Byers' sum / k, 3 Byers' sum] for a 1-norm estimator within a factor k <= 3 of
      // the exact norm (Higham 1988).
      EXPECT_GE(r.rcond, exact_rcond / 3.0 * (1.0 - 1e-8)) << "seed " << seed;
      EXPECT_LE(r.rcond, 3.0 * exact_rcond) << "seed " << seed;
    }
  }
}

// An inexact X (one Newton step from a perturbed gain): the reported error estimate must
// cover the true error against the converged solution and not overstate it wildly.
TEST(RiccatiCertificate, ForwardErrorBoundCoversAnInexactX) {
  for (const bool discrete : {false, true}) {
    const Index n = 6;
    const RiccatiProblem p = random_problem(n, 2, 95, discrete);
    const RiccatiResult ref = solve(p, discrete, RiccatiMethod::generalized_schur);
    ASSERT_TRUE(ref.ok()) << ref.message;
    RiccatiOptions options = with_method(RiccatiMethod::newton);
    options.max_iterations = 1;
    options.initial_gain = ref.K + 1e-3 * testing::random_matrix(2, n, 96);
    const RiccatiResult r = discrete ? solve_dare(p, options) : solve_care(p, options);
    const double error = testing::relative_difference(r.X, ref.X);
    ASSERT_GT(error, 1e-10);  // really inexact
    // First-order estimate: exact up to O(error^2) and the eps * cond floor.
    EXPECT_GE(r.forward_error_bound, 0.5 * error);
    EXPECT_LE(r.forward_error_bound, 2.0 * error + 1e-12);
  }
}

TEST(RiccatiOptionsTest, RefineAndAutomaticPaths) {
  const Index n = 30;
  const RiccatiProblem p = random_problem(n, 3, 99, false);
  RiccatiOptions options = with_method(RiccatiMethod::schur);
  const RiccatiResult plain = solve_care(p, options);
  options.refine = true;
  const RiccatiResult refined = solve_care(p, options);
  ASSERT_TRUE(plain.ok() && refined.ok());
  EXPECT_LE(refined.relative_residual, plain.relative_residual);
  EXPECT_TRUE(refined.method == "schur" || refined.method == "schur+newton") << refined.method;
  const RiccatiResult automatic = solve_care(p);
  ASSERT_TRUE(automatic.ok()) << automatic.message;
  EXPECT_EQ(automatic.method.rfind("sda", 0), 0u) << automatic.method;
  EXPECT_LE(automatic.relative_residual, residual_tolerance(n));
  EXPECT_GT(automatic.iterations, 0);
  // Newton refinement from a perturbed X converges back (Kleinman from a stabilizing X).
  RiccatiOptions newton = with_method(RiccatiMethod::newton);
  newton.initial_gain = refined.K + 1e-3 * testing::random_matrix(3, n, 100);
  const RiccatiResult n1 = solve_care(p, newton);
  ASSERT_TRUE(n1.ok()) << n1.message;
  EXPECT_LE(testing::relative_difference(n1.X, refined.X), forward_tolerance(n, refined.rcond));
  EXPECT_GE(n1.iterations, 2);
}

#ifdef KESTREL_HAVE_SLICOT
TEST(RiccatiSlicot, MatchesSB02ODOnRandomProblems) {
  for (const bool discrete : {false, true}) {
    for (const Index n : {3, 10, 40}) {
      const RiccatiProblem p = random_problem(n, 2, 500 + std::uint64_t(n), discrete);
      int info = -1;
      const Matrix ref = slicot_sb02od(p, discrete, info);
      ASSERT_EQ(info, 0);
      for (const RiccatiMethod method :
           {RiccatiMethod::schur, RiccatiMethod::generalized_schur, RiccatiMethod::automatic}) {
        const RiccatiResult r = solve(p, discrete, method);
        ASSERT_TRUE(r.ok()) << r.message;
        EXPECT_LE(testing::relative_difference(r.X, ref), forward_tolerance(n, r.rcond))
            << to_string(method) << " n = " << n << (discrete ? " DARE" : " CARE");
      }
    }
  }
}
#endif

}  // namespace
}  // namespace kestrel::solvers
