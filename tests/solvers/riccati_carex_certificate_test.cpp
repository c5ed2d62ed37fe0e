// The certificate (rcond, forward_error_bound, status) of `auto` on the CAREX defaults,
// against independent references: the Kronecker form of Byers' condition number, the exact X
// of the collection, and X from Newton's method in quadruple precision where the collection
// gives none. Where auto balanced the equation (riccati_balancing.hpp) the certificate is that
// of the balanced equation, and so are the references.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <vector>

#include "kestrel/benchmarks/riccati_examples.hpp"
#include "kestrel/solvers/riccati.hpp"
#include "test_support.hpp"

namespace kestrel::solvers {
namespace {

using benchmarks::carex;
using benchmarks::ExampleOptions;

constexpr double kEps = std::numeric_limits<double>::epsilon();

std::filesystem::path data_dir() { return testing::shared_path("slicot_benchmark_data"); }

// The default examples, data-file ones only when ../shared holds the data.
std::vector<benchmarks::RiccatiExample> carex_defaults(Index max_n) {
  ExampleOptions o;
  o.data_dir = data_dir();
  std::vector<benchmarks::RiccatiExample> examples;
  for (const auto& [group, number] : benchmarks::carex_examples()) {
    if (benchmarks::carex_needs_data(group, number) && o.data_dir.empty()) continue;
    auto e = carex(group, number, o);
    if (e.problem.A.rows() <= max_n) examples.push_back(std::move(e));
  }
  return examples;
}

Matrix g_matrix(const RiccatiProblem& p) { return p.B * p.R.partialPivLu().solve(p.B.transpose()); }

Matrix kron(const Matrix& a, const Matrix& b) {
  Matrix k(a.rows() * b.rows(), a.cols() * b.cols());
  for (Index i = 0; i < a.rows(); ++i)
    for (Index j = 0; j < a.cols(); ++j)
      k.block(i * b.rows(), j * b.cols(), b.rows(), b.cols()) = a(i, j) * b;
  return k;
}

// Byers' number (||A|| ||Theta|| + ||Q|| ||Omega^-1|| + ||G|| ||Pi||) / ||X|| (CARE), with
// Frobenius data norms and the exact vec 1-norms of the operators, as riccati.hpp defines it.
double byers_condition(const RiccatiProblem& p, const Matrix& X) {
  const Index n = p.A.rows();
  const Matrix I = Matrix::Identity(n, n), G = g_matrix(p);
  const Matrix Ac = p.A - G * X;
  Matrix P = Matrix::Zero(n * n, n * n);  // vec(Z') = P vec(Z)
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < n; ++j) P(i * n + j, j * n + i) = 1.0;
  const Matrix Oinv = (kron(I, Ac.transpose()) + kron(Ac.transpose(), I)).inverse();
  auto norm1 = [](const Matrix& m) { return m.cwiseAbs().colwise().sum().maxCoeff(); };
  const double theta = norm1(Oinv * (kron(X, I) * P + kron(I, X)));  // Z'X + XZ
  const double pi = norm1(Oinv * kron(X, X));
  return (p.A.norm() * theta + p.Q.norm() * norm1(Oinv) + G.norm() * pi) / X.norm();
}

// The equation the certificate describes: the balanced one (x = D x_s: A_s = D^-1 A D,
// B_s = D^-1 B, Q_s = D Q D, X_s = D X D) when auto balanced it, else the one given.
struct Certified {
  RiccatiProblem problem;
  Matrix X;
};
Certified certified_equation(const RiccatiProblem& p, const RiccatiResult& r, const Matrix& X) {
  if (!r.balanced) return {p, X};
  const Vector& d = r.balancing;
  const Vector di = d.cwiseInverse();
  Certified c;
  c.problem = p;
  c.problem.A = di.asDiagonal() * p.A * d.asDiagonal();
  c.problem.B = di.asDiagonal() * p.B;
  c.problem.Q = d.asDiagonal() * p.Q * d.asDiagonal();
  c.X = d.asDiagonal() * X * d.asDiagonal();
  return c;
}

// Every CAREX default small enough for the n^2 x n^2 Kronecker form: the reported rcond is
// 1 / (3 ||L||_1) for the joint operator L, so within [1/3, 1] x (estimator factor) of
// 1 / Byers' sum. (SLICOT SB02RD is no reference here: it reports 1.6e-8 on 1.6 and 7e-6
// on 4.1, where the exact values are 1.6e-10 and 4.3e-10.)
TEST(CarexCertificate, RcondMatchesTheKroneckerFormOnTheDefaults) {
  for (const auto& e : carex_defaults(40)) {
    SCOPED_TRACE(e.name);
    const RiccatiResult r = solve_care(e.problem);
    ASSERT_TRUE(r.ok()) << r.message;
    const Certified c = certified_equation(e.problem, r, r.X);
    const double exact_rcond = 1.0 / byers_condition(c.problem, c.X);
    // 5 %: rounding in the explicit n^2 x n^2 inverse (4.1: cond 2e9, 2 % apart).
    EXPECT_GE(r.rcond, exact_rcond / 3.0 * 0.95);
    EXPECT_LE(r.rcond, 10.0 * exact_rcond);
  }
}

// Where the collection gives X: the reported bound covers the error (issue 3: error <= 10x
// the bound).
TEST(CarexCertificate, ForwardErrorBoundCoversTheKnownSolutions) {
  int known = 0;
  for (const auto& e : carex_defaults(1000)) {
    if (e.X.size() == 0) continue;
    SCOPED_TRACE(e.name);
    ++known;
    const RiccatiResult r = solve_care(e.problem);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_LE(testing::relative_difference(certified_equation(e.problem, r, r.X).X,
                                           certified_equation(e.problem, r, e.X).X),
              10.0 * r.forward_error_bound);
    EXPECT_LT(r.forward_error_bound, 1.0);
  }
  EXPECT_GE(known, 8);  // 1.1, 1.2, 2.1, 2.3-2.6, 3.2
}

#if defined(__SIZEOF_FLOAT128__)
using Quad = __float128;

// The stabilizing X in quadruple precision by Newton's method from X0 (Kleinman): each step
// solves Ac' X + X Ac = -Q - Xk G Xk, Ac = A - G Xk, in Kronecker form by Gaussian
// elimination with partial pivoting. For n <= 10; three steps from a double-precision X0.
Matrix quad_newton(const RiccatiProblem& p, const Matrix& X0, int steps) {
  const Index n = p.A.rows(), nn = n * n;
  const Matrix Gd = g_matrix(p);
  std::vector<Quad> X(X0.data(), X0.data() + nn);  // column-major, like Eigen
  auto at = [n](std::vector<Quad>& m, Index i, Index j) -> Quad& { return m[i + j * n]; };
  std::vector<Quad> A(p.A.data(), p.A.data() + nn), G(Gd.data(), Gd.data() + nn);
  std::vector<Quad> Q(p.Q.data(), p.Q.data() + nn);
  for (int step = 0; step < steps; ++step) {
    std::vector<Quad> GX(nn, 0), K(nn * nn, 0), b(nn);
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j < n; ++j)
        for (Index l = 0; l < n; ++l) at(GX, i, j) += at(G, i, l) * at(X, l, j);
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j < n; ++j) {
        const Index row = i + j * n;
        Quad xgx = 0;
        for (Index l = 0; l < n; ++l) xgx += at(X, i, l) * at(GX, l, j);
        b[row] = -at(Q, i, j) - xgx;
        // (Ac' Z + Z Ac)_ij = sum_l Ac(l, i) Z(l, j) + Z(i, l) Ac(l, j)
        for (Index l = 0; l < n; ++l) {
          K[row + (l + j * n) * nn] += at(A, l, i) - at(GX, l, i);
          K[row + (i + l * n) * nn] += at(A, l, j) - at(GX, l, j);
        }
      }
    auto abs = [](Quad v) { return v < 0 ? -v : v; };
    for (Index c = 0; c < nn; ++c) {
      Index pivot = c;
      for (Index r = c + 1; r < nn; ++r)
        if (abs(K[r + c * nn]) > abs(K[pivot + c * nn])) pivot = r;
      for (Index k = 0; k < nn; ++k) std::swap(K[c + k * nn], K[pivot + k * nn]);
      std::swap(b[c], b[pivot]);
      for (Index r = c + 1; r < nn; ++r) {
        const Quad f = K[r + c * nn] / K[c + c * nn];
        for (Index k = c; k < nn; ++k) K[r + k * nn] -= f * K[c + k * nn];
        b[r] -= f * b[c];
      }
    }
    for (Index c = nn - 1; c >= 0; --c) {
      Quad s = b[c];
      for (Index k = c + 1; k < nn; ++k) s -= K[c + k * nn] * b[k];
      b[c] = s / K[c + c * nn];
    }
    X = b;
  }
  Matrix result(n, n);
  for (Index k = 0; k < nn; ++k) result.data()[k] = static_cast<double>(X[k]);
  return result;
}

// Where the collection gives no X: the quadruple-precision Newton solution is the reference.
// CAREX 2.7 (rcond 7e-15) is where the normwise floor
// eps / rcond (3e-2) overstated the error by 9 digits; the componentwise floor does not.
TEST(CarexCertificate, ForwardErrorBoundAgainstQuadPrecisionNewton) {
  for (const auto& [group, number] : {std::pair{1, 5}, {2, 2}, {2, 7}}) {
    ExampleOptions o;
    o.data_dir = data_dir();
    if (benchmarks::carex_needs_data(group, number) && o.data_dir.empty()) continue;
    const auto e = carex(group, number, o);
    SCOPED_TRACE(e.name);
    const RiccatiResult r = solve_care(e.problem);
    ASSERT_TRUE(r.ok()) << r.message;
    const Matrix X = quad_newton(e.problem, r.X, 3);
    const double error = testing::relative_difference(certified_equation(e.problem, r, r.X).X,
                                                      certified_equation(e.problem, r, X).X);
    EXPECT_LE(error, 10.0 * r.forward_error_bound);
    if (group == 2 && number == 7) {
      // Balanced, Byers' number of 2.7 falls from 1.5e14 to 6e7 (rcond 7e-15 -> 1.7e-8);
      // the bound stays within three digits of the error it bounds (1.3e-8 against 1e-10..).
      EXPECT_TRUE(r.balanced);
      EXPECT_GT(r.rcond, 1e-10);
      EXPECT_LE(r.forward_error_bound, 1e3 * error + 1e-7);
    }
  }
}
#endif

// CAREX 4.4 (Lang/Penzl 1994, n = 421, ||A||_F = 6e11, ||X||_F = 1e8): Byers' normwise number
// of the equation as given is ~5e15 (rcond < eps; SB02RD's 1.2e-10 comes from Lyapunov solves
// it had to perturb, INFO = 7). auto balances it (the states span many decades): the balanced
// equation's rcond is 1.6e-11 and its bound 9e-7 (before balancing, the componentwise floor
// gave 3e-5): status ok.
TEST(CarexCertificate, Example44IsOkWithAComponentwiseBound) {
  if (data_dir().empty()) GTEST_SKIP() << "../shared/slicot_benchmark_data not present";
  ExampleOptions o;
  o.data_dir = data_dir();
  const auto e = carex(4, 4, o);
  const RiccatiResult r = solve_care(e.problem);
  ASSERT_EQ(r.status, Status::ok) << r.message;
  EXPECT_TRUE(r.balanced);
  EXPECT_GT(r.rcond, 1e-13);
  EXPECT_LT(r.forward_error_bound, 1e-5);
  EXPECT_GT(r.forward_error_bound, 0.0);
  EXPECT_LT(r.gain_error_bound, 1e-3);
}

}  // namespace
}  // namespace kestrel::solvers
