// Private to kestrel_solvers: level-3 BLAS / LAPACK kernels for the dense iterations
// (SDA, Newton, the Riccati certificate). Eigen's own products are built without
// -march flags and run single-threaded; OpenBLAS's dgemm / dgetrf are 3-10x faster at
// n = 400 on two cores, which is what the Riccati speed target is measured against.
#pragma once

#include <functional>
#include <optional>
#include <utility>
#include <vector>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::solvers::detail {

// C = alpha op(A) op(B) + beta C (dgemm); C is resized when beta == 0.
// trans_a / trans_b: false for op(M) = M, true for M'.
void gemm(double alpha, const Matrix& A, bool trans_a, const Matrix& B, bool trans_b, double beta,
          Matrix& C);

// The same on column blocks of matrices (leftCols, middleCols, ...): C keeps its size and
// must match op(A) op(B).
void gemm_blocks(double alpha, Eigen::Ref<const Matrix> A, bool trans_a, Eigen::Ref<const Matrix> B,
                 bool trans_b, double beta, Eigen::Ref<Matrix> C);

// C <- C + op(A) op(B) when C (n x n, symmetric on entry) and the product are symmetric:
// the first n / 2 rows and the last diagonal block are multiplied (3/4 of the flops) and
// the lower off-diagonal block mirrored from the upper one.
void add_symmetric_product(Eigen::Ref<const Matrix> A, bool trans_a, Eigen::Ref<const Matrix> B,
                           bool trans_b, Matrix& C);

// op(A) op(B) as a new matrix.
Matrix product(const Matrix& A, bool trans_a, const Matrix& B, bool trans_b);

// LU with partial pivoting of a square matrix (dgetrf), solves (dgetrs) and the reciprocal
// 1-norm condition estimate (dgecon).
class DenseLU {
 public:
  DenseLU() = default;
  explicit DenseLU(const Matrix& A) { compute(A); }
  explicit DenseLU(Matrix&& A) { compute(std::move(A)); }
  void compute(const Matrix& A);
  void compute(Matrix&& A);  // factors A's own storage (no copy)
  // Reciprocal condition number in the 1-norm (LAPACK dgecon); 0 for an exactly singular or
  // non-finite factor, 1 for an empty matrix.
  double rcond() const;
  // B <- op(A)^-1 B (transpose: A'); B must have rows() rows.
  void solve_in_place(Matrix& B, bool transpose = false) const;
  Matrix solve(const Matrix& B, bool transpose = false) const;
  // A^-1 (dgetrs on the identity).
  Matrix inverse() const;
  // log |det A| from the diagonal of U (-inf when singular).
  double log_abs_det() const { return lu_.diagonal().array().abs().log().sum(); }
  Index rows() const { return lu_.rows(); }

 private:
  void factor();  // dgetrf of lu_ in place
  Matrix lu_;
  std::vector<int> pivots_;
  double norm1_ = 0.0;
  bool singular_ = false;
};

// M <- (M + M') / 2 without a temporary.
void symmetrize_in_place(Matrix& M);

// G = U S U' with U (n x r) orthonormal columns and S (r x r) diagonal: a symmetric matrix of
// low rank, as the doubling iterations carry B R^-1 B' and C'C while r << n.
struct SymmetricFactor {
  Matrix U;
  Vector S;
  Index rank() const { return U.cols(); }
  Matrix dense() const;                 // U S U'
  Matrix apply(const Matrix& Y) const;  // U S U' Y in O(n r k)
};

// Y -> P Y for the symmetric partner P of the matrix being compressed (see below).
using SymmetricApply = std::function<Matrix(const Matrix&)>;

// The orthonormal factor of F M F' (F n x k, M k x k symmetric): QR of F (dgeqrf / dorgqr),
// eigendecomposition of R M R' (dsyevd); eigenvalues at or below eps max |lambda| are
// dropped, which perturbs F M F' by no more than its own rounding.
// With a partner P (the other factor of the product that matters, H for G = F M F' in
// I + G H), an eigenvalue is dropped only when its term also moves G P by no more than
// eps ||G P|| (|lambda_i| ||P u_i|| <= eps max_j |lambda_j| ||P u_j||): a small eigenvalue
// of G in a direction where P is large still shapes I + G H (CAREX 1.6: without this test
// the doubling loses three digits of X).
SymmetricFactor compress_symmetric(const Matrix& F, const Matrix& M,
                                   const SymmetricApply& partner = {});

// R of F = Q R (F n x k; R min(n, k) x k upper trapezoidal): dgeqrf, without forming Q.
Matrix qr_triangular_factor(const Matrix& F);

// Q = L L' (L n x r, r <= max_rank) for a symmetric positive semidefinite Q of low rank:
// pivoted Cholesky (dpstrf), which costs O(n^2 r); nullopt when the rank exceeds max_rank
// or the part left over is not at rounding level (|Q - L L'| above 4 (r + 2) eps max |Q| in
// some entry: Q indefinite, or not that close to rank r).
std::optional<Matrix> low_rank_psd_factor(const Matrix& Q, Index max_rank);

// M = Z P with Z (rows x r) orthonormal and P = Z'M, when M is numerically of rank r below
// max_rank: the range comes from the QR of a random sketch M Omega (max_rank columns, fixed
// seed), cut where the rest of the sketch is below tol / 4 of it, and is accepted only
// if ||M - Z P||_F <= tol ||M||_F, checked after the fact. nullopt when the sketch shows no
// negligible direction (rank >= max_rank), leaves fewer than five spare columns (unless it
// spans all rows) or the check fails. last_share, when given, is set
// to |R(p, p)| / ||R||_F of the sketch's QR (1 without a sketch): how far the spectrum
// still is from falling below tol within max_rank directions.
struct LowRankRange {
  Matrix Z, P;
};
std::optional<LowRankRange> low_rank_range(const Matrix& M, Index max_rank, double tol,
                                           double* last_share = nullptr);

// Eigenvalues only (dgeev without vectors): cheaper than a Schur form with vectors.
ComplexVector eigenvalues_only(const Matrix& A, int& info);

}  // namespace kestrel::solvers::detail
