// The DARE's Newton steps and the automatic path where I + G X is ill conditioned (||G X||
// large, R + B'XB well conditioned): the reduced residual and closed loop in the m x m form
// (R + B'XB)^-1 keep the digits that the n x n form (I + G X)^-1 lost. Before, Newton stalled
// at relres 1e-13 .. 1e-12 on random DAREs and auto fell through to gschur without reaching
// its target. Residuals are recomputed independently (riccati_relative_residual).
#include <gtest/gtest.h>

#include <string>

#include "kestrel/benchmarks/riccati_examples.hpp"
#include "kestrel/solvers/riccati.hpp"
#include "test_support.hpp"

namespace kestrel::solvers {
namespace {

using benchmarks::riccati_relative_residual;

RiccatiOptions with_method(RiccatiMethod method, bool refine = false) {
  RiccatiOptions o;
  o.method = method;
  o.refine = refine;
  return o;
}

// Random DAREs with some open-loop eigenvalues outside the unit circle: ||X|| ~ 1e3, so that
// ||G X|| ~ 1e5 while R + B'XB stays within a condition of 15.
TEST(DareAuto, NewtonReachesRoundingWhereIPlusGXIsIllConditioned) {
  for (const Index n : {60, 100}) {
    const auto e = benchmarks::random_dare(n, n / 10, 1000 + std::uint64_t(n));
    const RiccatiResult pencil =
        solve_dare(e.problem, with_method(RiccatiMethod::generalized_schur));
    ASSERT_TRUE(pencil.ok()) << pencil.message;
    // Newton from the pencil's X: one or two steps to rounding level (before: no step helped).
    const RiccatiResult refined =
        solve_dare(e.problem, with_method(RiccatiMethod::generalized_schur, true));
    ASSERT_TRUE(refined.ok()) << refined.message;
    EXPECT_LE(riccati_relative_residual(e.problem, refined.X, true), 1e-14) << "n " << n;
    EXPECT_LT(riccati_relative_residual(e.problem, refined.X, true),
              0.1 * riccati_relative_residual(e.problem, pencil.X, true))
        << "n " << n;
    // auto: doubling (and Newton where needed) meets what auto accepts, max(1e-14, 10 n eps),
    // without falling back (before: sda+newton->schur+newton->gschur, relres 1e-13 .. 1e-12).
    const RiccatiResult a = solve_dare(e.problem);
    ASSERT_TRUE(a.ok()) << a.message;
    EXPECT_EQ(a.method.find("->"), std::string::npos) << a.method << ", n " << n;
    // Twice what auto accepts: the independent residual differs from the certificate's in
    // its rounding.
    EXPECT_LE(riccati_relative_residual(e.problem, a.X, true), 20.0 * double(n) * 2.3e-16)
        << "n " << n;
    EXPECT_LE(testing::relative_difference(a.X, pencil.X),
              10.0 * (a.forward_error_bound + pencil.forward_error_bound))
        << "n " << n;
  }
}

// DAREX 1.13 (n = 26, data file): auto's sda+newton reached 3.6e-14 in the n x n form.
TEST(DareAuto, Example113ReachesRounding) {
  const auto dir = testing::shared_path("slicot_benchmark_data");
  if (dir.empty()) GTEST_SKIP() << "../shared/slicot_benchmark_data not present";
  benchmarks::ExampleOptions o;
  o.data_dir = dir;
  const auto e = benchmarks::darex(1, 13, o);
  const RiccatiResult a = solve_dare(e.problem);
  ASSERT_TRUE(a.ok()) << a.message;
  EXPECT_LE(riccati_relative_residual(e.problem, a.X, true), 1e-15);
}

}  // namespace
}  // namespace kestrel::solvers
