// The range finder behind the doubling's low-rank A steps (solvers/src/dense_kernels.hpp, a
// private kernel): exact and decaying ranks, full rank, zero and non-finite input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "dense_kernels.hpp"
#include "test_support.hpp"

namespace kestrel::solvers::detail {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// U diag(sigma) V' with orthonormal U (rows x k) and V (cols x k) from seeded QRs.
Matrix with_singular_values(Index rows, Index cols, const Vector& sigma, std::uint64_t seed) {
  const Index k = sigma.size();
  const Matrix U =
      Eigen::HouseholderQR<Matrix>(testing::random_matrix(rows, k, seed)).householderQ() *
      Matrix::Identity(rows, k);
  const Matrix V =
      Eigen::HouseholderQR<Matrix>(testing::random_matrix(cols, k, seed + 1)).householderQ() *
      Matrix::Identity(cols, k);
  return U * sigma.asDiagonal() * V.transpose();
}

void expect_valid_range(const Matrix& M, const LowRankRange& range, double tol) {
  const Index r = range.Z.cols();
  ASSERT_EQ(range.Z.rows(), M.rows());
  ASSERT_EQ(range.P.rows(), r);
  ASSERT_EQ(range.P.cols(), M.cols());
  EXPECT_LE((range.Z.transpose() * range.Z - Matrix::Identity(r, r)).norm(), 50.0 * kEps);
  EXPECT_LE((M - range.Z * range.P).norm(), tol * M.norm());
}

// Well above rounding the rank is found exactly; at the doubling's own tolerance (2 sqrt(n)
// eps, near the sketch's rounding) a few directions of noise may come with it, and what is
// returned still meets the check.
TEST(LowRankRange, FindsTheExactRank) {
  for (const Index rank : {1, 7, 30}) {
    const Vector sigma = Vector::LinSpaced(rank, 1.0, 1e-3);
    const Matrix M = 1e3 * with_singular_values(120, 90, sigma, 40 + std::uint64_t(rank));
    const auto range = low_rank_range(M, 40, 1e-12);
    ASSERT_TRUE(range.has_value()) << "rank " << rank;
    EXPECT_EQ(range->Z.cols(), rank);
    expect_valid_range(M, *range, 1e-12);
  }
  const double tol = 2.0 * std::sqrt(120.0) * kEps;
  const Matrix M = with_singular_values(120, 90, Vector::LinSpaced(7, 1.0, 1e-3), 47);
  const auto range = low_rank_range(M, 40, tol);
  ASSERT_TRUE(range.has_value());
  EXPECT_GE(range->Z.cols(), 7);
  expect_valid_range(M, *range, tol);
}

// Geometric decay sigma_i = 2^-i, cut at 1e-10 (far above rounding): the rank kept is where
// the tail falls below the tolerance (34 directions), or at most six past it: the sketch is
// cut at a quarter of the tolerance (two directions here), and its trailing norms estimate
// M's only up to the mixing of the random sketch (38 kept as written).
TEST(LowRankRange, CutsADecayingSpectrumAtTheTolerance) {
  const Index n = 100;
  const double tol = 1e-10;
  Vector sigma(n);
  for (Index i = 0; i < n; ++i) sigma(i) = std::pow(0.5, double(i));
  const Matrix M = with_singular_values(n, n, sigma, 77);
  Index needed = 0;  // the fewest directions leaving a tail below tol ||M||_F
  while (sigma.tail(n - needed).norm() > tol * sigma.norm()) ++needed;
  const auto range = low_rank_range(M, 60, tol);
  ASSERT_TRUE(range.has_value()) << "needed " << needed;
  expect_valid_range(M, *range, tol);
  EXPECT_GE(range->Z.cols(), needed - 1);
  EXPECT_LE(range->Z.cols(), needed + 6);
}

TEST(LowRankRange, RefusesARankAtOrNearTheLimit) {
  const Matrix full = testing::random_matrix(60, 60, 5);
  EXPECT_FALSE(low_rank_range(full, 20, 1e-14).has_value());
  const Vector sigma = Vector::Constant(20, 1.0);
  EXPECT_FALSE(low_rank_range(with_singular_values(60, 60, sigma, 6), 20, 1e-14).has_value());
  // Rank 20 needs five spare sketch columns: 24 are refused, 25 suffice.
  const Matrix rank20 = with_singular_values(60, 60, sigma, 6);
  EXPECT_FALSE(low_rank_range(rank20, 24, 1e-13).has_value());
  EXPECT_TRUE(low_rank_range(rank20, 25, 1e-13).has_value());
  // A sketch as wide as M has rows spans them all: no spare columns needed (rank 17 of 20
  // rows), but a full row rank is no reduction.
  const Matrix wide = with_singular_values(20, 60, Vector::Constant(17, 1.0), 8);
  const auto all_rows = low_rank_range(wide, 20, 1e-13);
  ASSERT_TRUE(all_rows.has_value());
  EXPECT_EQ(all_rows->Z.cols(), 17);
  EXPECT_FALSE(low_rank_range(with_singular_values(20, 60, sigma, 8), 20, 1e-13).has_value());
}

TEST(LowRankRange, ZeroAndNonFiniteInput) {
  const auto zero = low_rank_range(Matrix::Zero(30, 20), 10, 1e-14);
  ASSERT_TRUE(zero.has_value());
  EXPECT_EQ(zero->Z.cols(), 0);
  EXPECT_EQ(zero->P.rows(), 0);
  EXPECT_EQ(zero->P.cols(), 20);
  Matrix bad = with_singular_values(30, 30, Vector::Constant(2, 1.0), 9);
  bad(3, 4) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(low_rank_range(bad, 10, 1e-14).has_value());
  EXPECT_FALSE(low_rank_range(Matrix::Zero(0, 5), 10, 1e-14).has_value());
}

}  // namespace
}  // namespace kestrel::solvers::detail
