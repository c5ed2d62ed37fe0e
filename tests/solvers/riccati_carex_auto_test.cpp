// The automatic path on the CAREX examples that used to fail or lose digits: closed-loop
// eigenvalues 5e-13 from the axis (2.8), a badly scaled Hamiltonian (4.4, data file), the
// forward error against its bound (2.4), the accuracy cases (2.1, 2.6), the B-767 flutter
// example (2.9, data file), and a Hamiltonian whose eigenvalues really are on the axis (2.5).
// Residuals are recomputed independently (riccati_relative_residual).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <limits>

#include "kestrel/benchmarks/riccati_examples.hpp"
#include "kestrel/solvers/riccati.hpp"
#include "test_support.hpp"

namespace kestrel::solvers {
namespace {

using benchmarks::carex;
using benchmarks::ExampleOptions;
using benchmarks::riccati_relative_residual;
using ::testing::HasSubstr;

RiccatiOptions with_method(RiccatiMethod method) {
  RiccatiOptions o;
  o.method = method;
  return o;
}

std::filesystem::path data_dir() { return testing::shared_path("slicot_benchmark_data"); }

double forward_error(const Matrix& X, const Matrix& exact) {
  return (X - exact).norm() / exact.norm();
}

// CAREX 2.8 (Arnold/Laub 1984, eps = 1e-6): the stable closed-loop pair sits at
// -eps^2 / 2 +- i = -5e-13 +- i. Its eigenvalue condition is 1, so rounding moves it by
// ~eps ||Ac|| ~ 1e-15: the equation has a stabilizing solution and auto must find it.
TEST(CarexAuto, Example28ClosedLoopNearTheAxisIsStabilizing) {
  const auto e = carex(2, 8);
  for (const RiccatiMethod method : {RiccatiMethod::automatic, RiccatiMethod::schur}) {
    SCOPED_TRACE(std::string(to_string(method)));
    const RiccatiResult r = solve_care(e.problem, with_method(method));
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_LE(riccati_relative_residual(e.problem, r.X, false), 1e-13);
    const double eps = e.parameters.at(0);
    EXPECT_NEAR(r.closed_loop_margin, eps * eps / 2, 0.01 * eps * eps / 2);
  }
}

// CAREX 2.5 at its default eps = 0: Hamiltonian eigenvalues +-i, a Jordan pair on the axis
// (eigenvalue condition s ~ 6e-9): the Schur backend must say so and name the eigenvalue.
TEST(CarexAuto, Example25JordanPairOnTheAxisIsDetected) {
  const auto e = carex(2, 5);
  ASSERT_EQ(e.parameters.at(0), 0.0);
  const RiccatiResult r = solve_care(e.problem, with_method(RiccatiMethod::schur));
  EXPECT_EQ(r.status, Status::eigenvalues_on_axis);
  EXPECT_THAT(r.message, HasSubstr("lies on the imaginary axis to working precision"));
  EXPECT_THAT(r.message, HasSubstr("1i"));  // the eigenvalue near +-i is named
}

// CAREX 2.4 (Bai/Qian 1994, eps = 1e-7): the pencil method lost 5 digits (forward error
// 6.7e-11); auto now takes the balanced Hamiltonian Schur method after sda.
TEST(CarexAuto, Example24ForwardErrorWithinTheReportedBound) {
  const auto e = carex(2, 4);
  const RiccatiResult r = solve_care(e.problem);
  ASSERT_TRUE(r.ok()) << r.message;
  const double error = forward_error(r.X, e.X);
  EXPECT_LE(error, 10.0 * r.forward_error_bound);
  EXPECT_LE(error, 1e-14);
  EXPECT_LE(riccati_relative_residual(e.problem, r.X, false), 1e-13);
}

// CAREX 2.1 and 2.6, where SB02MD / SB02OD lose 4-12 digits (docs/algorithms.md): forward error
// at the rounding level of X (SB02RD: 2.3e-15 on 2.6).
TEST(CarexAuto, Examples21And26AccurateToRounding) {
  for (const int k : {1, 6}) {
    const auto e = carex(2, k);
    SCOPED_TRACE(e.name);
    const RiccatiResult r = solve_care(e.problem);
    ASSERT_TRUE(r.ok()) << r.message;
    const double error = forward_error(r.X, e.X);
    EXPECT_LE(error, 1e-14);
    EXPECT_LE(error, 10.0 * r.forward_error_bound);
  }
}

// CAREX 4.4 (Lang/Penzl 1994, n = 421): ||H||_F = 9e11 but balanced 2e6; the closed-loop
// pair at -0.016 +- 1.8e4 i is far from the axis relative to its error bound on the balanced
// matrix. The old fixed 1e-10 ||H|| tolerance (86) called it on the axis in every backend.
TEST(CarexAuto, Example44BadlyScaledHamiltonianIsSolved) {
  if (data_dir().empty()) GTEST_SKIP() << "../shared/slicot_benchmark_data not present";
  ExampleOptions o;
  o.data_dir = data_dir();
  const auto e = carex(4, 4, o);
  const RiccatiResult r = solve_care(e.problem);
  ASSERT_EQ(r.X.rows(), 421) << r.message;
  EXPECT_NE(r.status, Status::eigenvalues_on_axis) << r.message;
  EXPECT_NE(r.status, Status::no_stabilizing_solution) << r.message;
  EXPECT_GT(r.closed_loop_margin, 0.0);
  EXPECT_LE(riccati_relative_residual(e.problem, r.X, false), 1e-13);  // SB02MD: 2.0e-13
}

// CAREX 2.9 (IFAC 90-06, B-767 at flutter, n = 55) from BB012091.dat.
TEST(CarexAuto, Example29FlutterBenchmarkIsSolved) {
  if (data_dir().empty()) GTEST_SKIP() << "../shared/slicot_benchmark_data not present";
  ExampleOptions o;
  o.data_dir = data_dir();
  const auto e = carex(2, 9, o);
  const RiccatiResult r = solve_care(e.problem);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LE(riccati_relative_residual(e.problem, r.X, false), 1e-13);
  EXPECT_GT(r.closed_loop_margin, 0.0);
}

// CAREX 1.6 (n = 30, m = 3, rcond 5e-11): the doubling carries G factored for its first steps.
// Dropping the eigenvalues of G below eps max |lambda| lost three digits of X (2.6e-8 from
// the Hamiltonian Schur method); a term is now kept while it still shapes G H. The factored
// iteration is still less accurate than the dense one here (1.5e-9 against 1.1e-11), and the
// bound says so.
TEST(CarexAuto, Example16FactoredDoublingKeepsTheDigitsOfX) {
  const auto e = carex(1, 6);
  const RiccatiResult sda = solve_care(e.problem, with_method(RiccatiMethod::sda));
  const RiccatiResult schur = solve_care(e.problem, with_method(RiccatiMethod::schur));
  ASSERT_TRUE(sda.ok()) << sda.message;
  ASSERT_TRUE(schur.ok()) << schur.message;
  const double difference = testing::relative_difference(sda.X, schur.X);
  EXPECT_LE(difference, 5e-9);
  EXPECT_LE(difference, 10.0 * (sda.forward_error_bound + schur.forward_error_bound));
}

}  // namespace
}  // namespace kestrel::solvers
