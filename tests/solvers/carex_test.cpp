// CAREX / DAREX generators: sizes, symmetry, exact solutions (residual of the published X),
// parameters, bad input, and (when Debian's SLICOT is linked) identical data to BB01AD / BB02AD.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>

#include "kestrel/benchmarks/riccati_examples.hpp"
#include "test_support.hpp"

#ifdef KESTREL_HAVE_SLICOT
#include "kestrel/reference/slicot.hpp"
#endif

namespace kestrel::benchmarks {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

std::filesystem::path data_dir() {
  return ::kestrel::testing::shared_path("slicot_benchmark_data");
}

// (n, m) of every default example, from the collection papers' tables.
const std::map<std::pair<int, int>, std::pair<Index, Index>> kCarexSizes = {
    {{1, 1}, {2, 1}},    {{1, 2}, {2, 1}},  {{1, 3}, {4, 2}},   {{1, 4}, {8, 2}},
    {{1, 5}, {9, 3}},    {{1, 6}, {30, 3}}, {{2, 1}, {2, 1}},   {{2, 2}, {2, 2}},
    {{2, 3}, {2, 1}},    {{2, 4}, {2, 2}},  {{2, 5}, {2, 1}},   {{2, 6}, {3, 3}},
    {{2, 7}, {4, 1}},    {{2, 8}, {4, 1}},  {{2, 9}, {55, 2}},  {{3, 1}, {39, 20}},
    {{3, 2}, {64, 64}},  {{4, 1}, {21, 1}}, {{4, 2}, {100, 1}}, {{4, 3}, {60, 2}},
    {{4, 4}, {421, 211}}};
const std::map<std::pair<int, int>, std::pair<Index, Index>> kDarexSizes = {
    {{1, 1}, {2, 1}},   {{1, 2}, {2, 2}},  {{1, 3}, {2, 1}},   {{1, 4}, {3, 2}},
    {{1, 5}, {4, 2}},   {{1, 6}, {4, 2}},  {{1, 7}, {4, 4}},   {{1, 8}, {5, 2}},
    {{1, 9}, {6, 2}},   {{1, 10}, {9, 3}}, {{1, 11}, {11, 2}}, {{1, 12}, {13, 2}},
    {{1, 13}, {26, 6}}, {{2, 1}, {2, 1}},  {{2, 2}, {2, 2}},   {{2, 3}, {2, 1}},
    {{2, 4}, {3, 3}},   {{2, 5}, {4, 1}},  {{4, 1}, {100, 1}}};

ExampleOptions with_data() {
  ExampleOptions o;
  o.data_dir = data_dir();
  return o;
}

void check_example(const RiccatiExample& e, Index n, Index m) {
  SCOPED_TRACE(e.name);
  const auto& p = e.problem;
  EXPECT_EQ(p.A.rows(), n);
  EXPECT_EQ(p.A.cols(), n);
  EXPECT_EQ(p.B.rows(), n);
  EXPECT_EQ(p.B.cols(), m);
  EXPECT_EQ(p.R.rows(), m);
  EXPECT_EQ(p.R.cols(), m);
  EXPECT_EQ(p.Q.rows(), n);
  EXPECT_EQ(p.Q.cols(), n);
  EXPECT_TRUE(p.A.allFinite() && p.B.allFinite() && p.Q.allFinite() && p.R.allFinite());
  // Q and R symmetric to rounding (products C'WC, U D U are symmetrized or exact).
  EXPECT_LE((p.Q - p.Q.transpose()).norm(), 8 * kEps * p.Q.norm());
  EXPECT_LE((p.R - p.R.transpose()).norm(), 8 * kEps * p.R.norm());
  if (p.S.size() > 0) {
    EXPECT_EQ(p.S.rows(), n);
    EXPECT_EQ(p.S.cols(), m);
  }
  if (e.X.size() > 0) {
    ASSERT_EQ(e.X.rows(), n);
    EXPECT_LE((e.X - e.X.transpose()).norm(), 8 * kEps * e.X.norm());
    // The published X rounded to doubles: residual evaluation error is <= gamma_n times the
    // denominator and the rounding of X adds <= 2u of it (|Ac'dX + dX Ac| <= 2u ||Ac|| ||X||),
    // so relres <= (c n + 2) u; 20 (n + 2) u leaves a factor ~5 for the O(1) constants.
    EXPECT_LE(riccati_relative_residual(p, e.X, e.discrete),
              20.0 * static_cast<double>(n + 2) * kEps);
  }
}

TEST(Carex, EveryDefaultExampleHasTheCollectionsSizes) {
  const bool have_data = !data_dir().empty();
  int built = 0;
  for (const auto& [g, k] : carex_examples()) {
    if (carex_needs_data(g, k) && !have_data) continue;
    const RiccatiExample e = carex(g, k, with_data());
    EXPECT_EQ(e.name, "carex " + std::to_string(g) + "." + std::to_string(k));
    EXPECT_FALSE(e.discrete);
    const auto [n, m] = kCarexSizes.at({g, k});
    check_example(e, n, m);
    ++built;
  }
  EXPECT_GE(built, 14);
  if (!have_data)
    GTEST_SKIP() << "../shared/slicot_benchmark_data not present: data examples skipped";
}

TEST(Darex, EveryDefaultExampleHasTheCollectionsSizes) {
  const bool have_data = !data_dir().empty();
  for (const auto& [g, k] : darex_examples()) {
    if (darex_needs_data(g, k) && !have_data) continue;
    const RiccatiExample e = darex(g, k, with_data());
    EXPECT_TRUE(e.discrete);
    const auto [n, m] = kDarexSizes.at({g, k});
    check_example(e, n, m);
  }
  if (!have_data)
    GTEST_SKIP() << "../shared/slicot_benchmark_data not present: data examples skipped";
}

TEST(Carex, ExactSolutionsWhereTheCollectionGivesThem) {
  // BB01AD provides X for 1.1, 1.2, 2.1, 2.3-2.6, 3.2.
  for (const auto& [g, k] : std::vector<std::pair<int, int>>{
           {1, 1}, {1, 2}, {2, 1}, {2, 3}, {2, 4}, {2, 5}, {2, 6}, {3, 2}})
    EXPECT_GT(carex(g, k).X.size(), 0) << g << "." << k;
  EXPECT_EQ(carex(2, 2).X.size(), 0);
  // 1.1 by hand: A'X + XA - XBB'X + Q with X = [2 1; 1 2] is exactly zero.
  const RiccatiExample e = carex(1, 1);
  EXPECT_EQ(riccati_relative_residual(e.problem, e.X, false), 0.0);
}

TEST(Carex, ParametersChangeTheProblemAndKeepXExact) {
  for (double eps : {1e-3, 0.5, 2.0}) {
    for (int k : {1, 3, 4, 6}) {
      ExampleOptions o;
      o.parameters = {eps};
      const RiccatiExample e = carex(2, k, o);
      ASSERT_EQ(e.parameters.size(), 1u);
      EXPECT_EQ(e.parameters[0], eps);
      EXPECT_LE(riccati_relative_residual(e.problem, e.X, false), 100 * kEps)
          << e.name << " eps " << eps;
    }
  }
  ExampleOptions o;
  o.scale = 10;
  EXPECT_EQ(carex(3, 1, o).problem.A.rows(), 19);  // n = 2l - 1
  EXPECT_EQ(carex(3, 2, o).problem.A.rows(), 10);
  EXPECT_LE(riccati_relative_residual(carex(3, 2, o).problem, carex(3, 2, o).X, false), 100 * kEps);
  EXPECT_EQ(carex(4, 3, o).problem.A.rows(), 20);  // n = 2l
  o.parameters = {2.0, 3.0};
  const RiccatiExample e41 = carex(4, 1, o);
  EXPECT_EQ(e41.problem.Q(0, 0), 2.0);
  EXPECT_EQ(e41.problem.R(0, 0), 3.0);
}

TEST(Darex, ParametersKeepXExact) {
  for (double p : {0.1, 1.0, 1e3}) {
    ExampleOptions o;
    o.parameters = {p};
    for (int k : {1, 3, 4}) {
      const RiccatiExample e = darex(2, k, o);
      EXPECT_LE(riccati_relative_residual(e.problem, e.X, true), 100 * kEps) << e.name << " " << p;
    }
  }
  ExampleOptions o;
  o.scale = 7;
  o.parameters = {5.0};
  const RiccatiExample e = darex(4, 1, o);  // X = diag(1..n) for every r
  EXPECT_EQ(e.X(6, 6), 7.0);
  EXPECT_EQ(riccati_relative_residual(e.problem, e.X, true), 0.0);
}

TEST(RiccatiExamples, RejectsUnknownExamplesAndBadParameters) {
  EXPECT_THROW(carex(0, 1), InvalidInput);
  EXPECT_THROW(carex(1, 7), InvalidInput);
  EXPECT_THROW(carex(2, 10), InvalidInput);
  EXPECT_THROW(darex(3, 1), InvalidInput);
  EXPECT_THROW(darex(1, 14), InvalidInput);
  ExampleOptions o;
  o.parameters = {0.0};
  EXPECT_THROW(carex(2, 1, o), InvalidInput);  // eps = 0 makes (A, B) unstabilizable
  EXPECT_THROW(darex(2, 1, o), InvalidInput);  // r = 0
  ExampleOptions bad_size;
  bad_size.scale = 1;
  EXPECT_THROW(carex(3, 1, bad_size), InvalidInput);
  EXPECT_THROW(random_care(0, 1, 1), InvalidInput);
}

TEST(RiccatiExamples, MissingDataFileIsAClearError) {
  ExampleOptions o;
  o.data_dir = "/nonexistent-kestrel-data";
  try {
    carex(1, 3, o);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("BB01103.dat"), std::string::npos) << e.what();
  }
}

TEST(RiccatiExamples, RandomProblemsAreReproducibleAndHaveUnstableModes) {
  const RiccatiExample a = random_care(30, 3, 7), b = random_care(30, 3, 7),
                       c = random_care(30, 3, 8);
  EXPECT_EQ(a.problem.A, b.problem.A);
  EXPECT_EQ(a.problem.B, b.problem.B);
  EXPECT_NE(a.problem.A, c.problem.A);
  const Eigen::VectorXcd ev = a.problem.A.eigenvalues();
  EXPECT_GT((ev.real().array() > 0).count(), 0);
  const RiccatiExample d = random_dare(30, 3, 7);
  EXPECT_GT((d.problem.A.eigenvalues().array().abs() > 1).count(), 0);
  EXPECT_TRUE(d.discrete);
}

TEST(RiccatiExamples, ScalingMapsExactSolutions) {
  const RiccatiExample e = carex(3, 2);
  const RiccatiExample s = scaled(e, 1e4);
  EXPECT_LE(riccati_relative_residual(s.problem, s.X, false), 20.0 * 66 * kEps);
  EXPECT_EQ(s.X(0, 0), 1e4 * e.X(0, 0));
}

#ifdef KESTREL_HAVE_SLICOT
// BB01AD/BB02AD open their data files by bare name: run them inside the data folder.
class InDirectory {
 public:
  explicit InDirectory(const std::filesystem::path& dir) : saved_(std::filesystem::current_path()) {
    if (!dir.empty()) std::filesystem::current_path(dir);
  }
  ~InDirectory() { std::filesystem::current_path(saved_); }

 private:
  std::filesystem::path saved_;
};

Matrix block(const std::vector<double>& a, int ld, Index r, Index c) {
  Matrix M(r, c);
  for (Index j = 0; j < c; ++j)
    for (Index i = 0; i < r; ++i) M(i, j) = a[static_cast<std::size_t>(i + j * ld)];
  return M;
}

// Same formulas evaluated in a different order: entries agree to the rounding of the
// operations, <= 8 n u for products and solves with well-conditioned matrices (the mass
// matrix of 4.2 has cond <= 3, U is orthogonal); G = B R^-1 B' adds cond(R) (CAREX 2.2:
// R = [1+eps 1; 1 1], cond ~ 4/eps).
double same_data(Index n, const Matrix& R = Matrix::Identity(1, 1)) {
  const Eigen::JacobiSVD<Matrix> svd(R);
  const double cond = svd.singularValues()(0) / svd.singularValues().tail(1)(0);
  return 8.0 * static_cast<double>(std::max<Index>(n, 2)) * kEps * std::max(1.0, cond);
}

TEST(CarexSlicot, MatricesIdenticalToBB01AD) {
  const std::filesystem::path dir = data_dir();
  for (const auto& [g, k] : carex_examples()) {
    if (carex_needs_data(g, k) && dir.empty()) continue;
    SCOPED_TRACE("carex " + std::to_string(g) + "." + std::to_string(k));
    const RiccatiExample e = carex(g, k, with_data());
    const int ld = 430;
    std::vector<double> A(ld * ld), B(ld * ld), C(ld * ld), G(ld * ld), Q(ld * ld), X(ld * ld);
    int ldwork = ld * ld * 4;
    std::vector<double> work(static_cast<std::size_t>(ldwork));
    int nr[2] = {g, k}, ipar[4] = {0, 0, 0, 0}, bpar[6] = {1, 1, 1, 1, 1, 1}, vec[9] = {};
    double dpar[7] = {};
    char chpar[256];
    std::memset(chpar, ' ', sizeof chpar);
    int n = 0, m = 0, p = 0, info = -1, l = ld;
    {
      InDirectory in(dir);
      bb01ad_("D", nr, dpar, ipar, bpar, chpar, vec, &n, &m, &p, A.data(), &l, B.data(), &l,
              C.data(), &l, G.data(), &l, Q.data(), &l, X.data(), &l, work.data(), &ldwork, &info,
              1, 255);
    }
    ASSERT_EQ(info, 0);
    ASSERT_EQ(n, e.problem.A.rows());
    const double kSameData = same_data(n);
    const Matrix Gk = e.problem.B * e.problem.R.partialPivLu().solve(e.problem.B.transpose());
    EXPECT_LE(::kestrel::testing::relative_difference(e.problem.A, block(A, ld, n, n)), kSameData);
    EXPECT_LE(::kestrel::testing::relative_difference(Gk, block(G, ld, n, n)),
              same_data(n, e.problem.R));
    EXPECT_LE(::kestrel::testing::relative_difference(e.problem.Q, block(Q, ld, n, n)), kSameData);
    EXPECT_EQ(vec[8] != 0, e.X.size() > 0);
    if (vec[8] != 0 && e.X.size() > 0) {
      EXPECT_LE(::kestrel::testing::relative_difference(e.X, block(X, ld, n, n)), kSameData);
    }
  }
}

TEST(DarexSlicot, MatricesIdenticalToBB02AD) {
  const std::filesystem::path dir = data_dir();
  for (const auto& [g, k] : darex_examples()) {
    if (darex_needs_data(g, k) && dir.empty()) continue;
    SCOPED_TRACE("darex " + std::to_string(g) + "." + std::to_string(k));
    const RiccatiExample e = darex(g, k, with_data());
    const int ld = 110;
    std::vector<double> A(ld * ld), B(ld * ld), C(ld * ld), Q(ld * ld), R(ld * ld), S(ld * ld),
        X(ld * ld);
    int ldwork = ld * ld;
    std::vector<double> work(static_cast<std::size_t>(ldwork));
    // Q full, B and R factored, S returned.
    int nr[2] = {g, k}, ipar[3] = {0, 0, 0}, bpar[7] = {1, 1, 1, 0, 1, 1, 1}, vec[10] = {};
    double dpar[4] = {};
    char chpar[256];
    std::memset(chpar, ' ', sizeof chpar);
    int n = 0, m = 0, p = 0, info = -1, l = ld;
    {
      InDirectory in(dir);
      bb02ad_("D", nr, dpar, ipar, bpar, chpar, vec, &n, &m, &p, A.data(), &l, B.data(), &l,
              C.data(), &l, Q.data(), &l, R.data(), &l, S.data(), &l, X.data(), &l, work.data(),
              &ldwork, &info, 1, 255);
    }
    ASSERT_EQ(info, 0);
    ASSERT_EQ(n, e.problem.A.rows());
    ASSERT_EQ(m, e.problem.B.cols());
    const double kSameData = same_data(n);
    EXPECT_LE(::kestrel::testing::relative_difference(e.problem.A, block(A, ld, n, n)), kSameData);
    EXPECT_LE(::kestrel::testing::relative_difference(e.problem.B, block(B, ld, n, m)), kSameData);
    EXPECT_LE(::kestrel::testing::relative_difference(e.problem.R, block(R, ld, m, m)), kSameData);
    EXPECT_LE(::kestrel::testing::relative_difference(e.problem.Q, block(Q, ld, n, n)), kSameData);
    const Matrix Sk = e.problem.S.size() > 0 ? e.problem.S : Matrix::Zero(n, m);
    EXPECT_LE((Sk - block(S, ld, n, m)).norm(), kSameData * std::max(1.0, Sk.norm()));
    EXPECT_EQ(vec[9] != 0, e.X.size() > 0);
    if (g == 1 && k == 4) {
      // BB02AD's X = diag(1e5, 1e3, 0) does not solve its own equation (residual -9.9 at
      // (3,3)); ours is the solution (checked by residual above): only X(3,3) differs.
      const Matrix Xs = block(X, ld, n, n);
      EXPECT_EQ(Xs(2, 2), 0.0);
      EXPECT_GT(riccati_relative_residual(e.problem, Xs, true), 1e-5);
      EXPECT_EQ((e.X - Xs).cwiseAbs().maxCoeff(), std::abs(e.X(2, 2)));
    } else if (vec[9] != 0 && e.X.size() > 0) {
      EXPECT_LE(::kestrel::testing::relative_difference(e.X, block(X, ld, n, n)), kSameData);
    }
  }
}
#endif

}  // namespace
}  // namespace kestrel::benchmarks
