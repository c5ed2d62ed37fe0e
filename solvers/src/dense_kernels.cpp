#include "dense_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "blas_threads.hpp"
#include "kestrel/base/random.hpp"

#define lapack_complex_float std::complex<float>
#define lapack_complex_double std::complex<double>
#include <lapacke.h>

extern "C" {
// Fortran BLAS (every BLAS provides it; CBLAS is not guaranteed to be linked).
void dgemm_(const char* transa, const char* transb, const int* m, const int* n, const int* k,
            const double* alpha, const double* a, const int* lda, const double* b, const int* ldb,
            const double* beta, double* c, const int* ldc);
}

namespace kestrel::solvers::detail {

void gemm_blocks(double alpha, Eigen::Ref<const Matrix> A, bool trans_a, Eigen::Ref<const Matrix> B,
                 bool trans_b, double beta, Eigen::Ref<Matrix> C) {
  const Index m = trans_a ? A.cols() : A.rows();
  const Index k = trans_a ? A.rows() : A.cols();
  const Index n = trans_b ? B.rows() : B.cols();
  if (C.rows() != m || C.cols() != n)
    throw std::logic_error("gemm_blocks: C is " + std::to_string(C.rows()) + " x " +
                           std::to_string(C.cols()) + ", op(A) op(B) is " + std::to_string(m) +
                           " x " + std::to_string(n));  // a caller's bug, not bad input
  if (m == 0 || n == 0) return;
  if (k == 0) {
    if (beta == 0.0)
      C.setZero();
    else
      C *= beta;
    return;
  }
  const int im = static_cast<int>(m), in = static_cast<int>(n), ik = static_cast<int>(k);
  const int lda = static_cast<int>(std::max<Index>(1, A.outerStride()));
  const int ldb = static_cast<int>(std::max<Index>(1, B.outerStride()));
  const int ldc = static_cast<int>(std::max<Index>(1, C.outerStride()));
  const char ta = trans_a ? 'T' : 'N', tb = trans_b ? 'T' : 'N';
  dgemm_(&ta, &tb, &im, &in, &ik, &alpha, A.data(), &lda, B.data(), &ldb, &beta, C.data(), &ldc);
}

void gemm(double alpha, const Matrix& A, bool trans_a, const Matrix& B, bool trans_b, double beta,
          Matrix& C) {
  const Index m = trans_a ? A.cols() : A.rows();
  const Index n = trans_b ? B.rows() : B.cols();
  if (beta == 0.0 && (C.rows() != m || C.cols() != n)) C.resize(m, n);
  gemm_blocks(alpha, A, trans_a, B, trans_b, beta, C);
}

void add_symmetric_product(Eigen::Ref<const Matrix> A, bool trans_a, Eigen::Ref<const Matrix> B,
                           bool trans_b, Matrix& C) {
  const Index n = C.rows(), k = n / 2, r = n - k;
  // Rows [0, k) of op(A) are the first k rows of A or columns of A'; the last r likewise.
  auto rows_of_op_a = [&](Index first, Index count) {
    return trans_a ? Eigen::Ref<const Matrix>(A.middleCols(first, count))
                   : Eigen::Ref<const Matrix>(A.middleRows(first, count));
  };
  auto cols_of_op_b = [&](Index first, Index count) {
    return trans_b ? Eigen::Ref<const Matrix>(B.middleRows(first, count))
                   : Eigen::Ref<const Matrix>(B.middleCols(first, count));
  };
  gemm_blocks(1.0, rows_of_op_a(0, k), trans_a, B, trans_b, 1.0, C.topRows(k));
  gemm_blocks(1.0, rows_of_op_a(k, r), trans_a, cols_of_op_b(k, r), trans_b, 1.0,
              C.bottomRightCorner(r, r));
  C.bottomLeftCorner(r, k) = C.topRightCorner(k, r).transpose();
}

Matrix product(const Matrix& A, bool trans_a, const Matrix& B, bool trans_b) {
  Matrix C;
  gemm(1.0, A, trans_a, B, trans_b, 0.0, C);
  return C;
}

void DenseLU::compute(const Matrix& A) {
  lu_ = A;  // reuses lu_'s storage when the size is unchanged
  factor();
}

void DenseLU::compute(Matrix&& A) {
  lu_ = std::move(A);
  factor();
}

void DenseLU::factor() {
  const lapack_int n = static_cast<lapack_int>(lu_.rows());
  pivots_.assign(static_cast<std::size_t>(n), 0);
  singular_ = false;
  norm1_ = 0.0;
  if (n == 0) return;
  norm1_ = lu_.cwiseAbs().colwise().sum().maxCoeff();
  if (!lu_.allFinite()) {
    singular_ = true;
    return;
  }
  const SingleThreadedBlas one_thread(n <= kLuOneThreadMaxOrder);
  const lapack_int info =
      LAPACKE_dgetrf_work(LAPACK_COL_MAJOR, n, n, lu_.data(), n, pivots_.data());
  singular_ = info != 0;
}

double DenseLU::rcond() const {
  const lapack_int n = static_cast<lapack_int>(lu_.rows());
  if (n == 0) return 1.0;
  if (singular_ || !(norm1_ > 0.0)) return 0.0;
  double rc = 0.0;
  std::vector<double> work(static_cast<std::size_t>(4 * n));
  std::vector<lapack_int> iwork(static_cast<std::size_t>(n));
  const lapack_int info = LAPACKE_dgecon_work(LAPACK_COL_MAJOR, '1', n, lu_.data(), n, norm1_, &rc,
                                              work.data(), iwork.data());
  return info == 0 && std::isfinite(rc) ? rc : 0.0;
}

void DenseLU::solve_in_place(Matrix& B, bool transpose) const {
  const lapack_int n = static_cast<lapack_int>(lu_.rows());
  if (n == 0 || B.cols() == 0) return;
  LAPACKE_dgetrs_work(LAPACK_COL_MAJOR, transpose ? 'T' : 'N', n, static_cast<lapack_int>(B.cols()),
                      lu_.data(), n, pivots_.data(), B.data(), n);
}

Matrix DenseLU::solve(const Matrix& B, bool transpose) const {
  Matrix X = B;
  solve_in_place(X, transpose);
  return X;
}

// dgetrs on the identity: faster than dgetri with OpenBLAS on two cores at every size measured
// (best of 7: n = 200 0.37 against 0.67 ms, n = 400 2.3 against 2.9, n = 800 14.0 against 14.7).
Matrix DenseLU::inverse() const {
  Matrix inv = Matrix::Identity(lu_.rows(), lu_.rows());
  solve_in_place(inv);
  return inv;
}

void symmetrize_in_place(Matrix& M) {
  const Index n = M.rows();
  for (Index j = 0; j < n; ++j)
    for (Index i = 0; i < j; ++i) M(i, j) = M(j, i) = 0.5 * (M(i, j) + M(j, i));
}

Matrix SymmetricFactor::dense() const {
  Matrix US = U * S.asDiagonal();
  return product(US, false, U, true);
}

Matrix SymmetricFactor::apply(const Matrix& Y) const {
  Matrix UtY = product(U, true, Y, false);
  UtY = S.asDiagonal() * UtY;
  return product(U, false, UtY, false);
}

SymmetricFactor compress_symmetric(const Matrix& F, const Matrix& M,
                                   const SymmetricApply& partner) {
  const Index n = F.rows(), k = F.cols();
  SymmetricFactor g;
  if (k == 0 || n == 0) {
    g.U = Matrix::Zero(n, 0);
    g.S = Vector::Zero(0);
    return g;
  }
  // k may exceed n: R is then n x k upper trapezoidal and the rank at most n.
  const Index q = std::min(n, k);
  Matrix Q = F;
  Vector tau(q);
  const lapack_int ln = static_cast<lapack_int>(n), lk = static_cast<lapack_int>(k);
  const lapack_int lq = static_cast<lapack_int>(q);
  Matrix R;
  {
    const SingleThreadedBlas one_thread;
    LAPACKE_dgeqrf(LAPACK_COL_MAJOR, ln, lk, Q.data(), ln, tau.data());
    // F = Q R with R (q x k) upper trapezoidal: F M F' = Q (R M R') Q'.
    R = Q.topRows(q).triangularView<Eigen::Upper>();
    LAPACKE_dorgqr(LAPACK_COL_MAJOR, ln, lq, lq, Q.data(), ln, tau.data());
  }
  Q.conservativeResize(n, q);
  Matrix core = product(R, false, product(M, false, R, true), false);
  symmetrize_in_place(core);
  Vector lambda(q);
  {
    const SingleThreadedBlas one_thread;
    LAPACKE_dsyevd(LAPACK_COL_MAJOR, 'V', 'U', lq, core.data(), lq, lambda.data());
  }
  constexpr double eps = std::numeric_limits<double>::epsilon();
  const Vector size = lambda.cwiseAbs();
  std::vector<bool> keep(static_cast<std::size_t>(q));
  for (Index i = 0; i < q; ++i) keep[i] = size(i) > eps * size.maxCoeff();
  const bool all_kept = std::all_of(keep.begin(), keep.end(), [](bool k) { return k; });
  if (partner && !all_kept) {  // |lambda_i| ||P u_i||: the term's share of G P
    const Matrix PQZ = partner(product(Q, false, core, false));
    const Vector coupling = size.cwiseProduct(PQZ.colwise().norm().transpose());
    for (Index i = 0; i < q; ++i) keep[i] = keep[i] || coupling(i) > eps * coupling.maxCoeff();
  }
  std::vector<Index> kept;
  for (Index i = 0; i < q; ++i)
    if (keep[i]) kept.push_back(i);
  Matrix Z(q, static_cast<Index>(kept.size()));
  g.S.resize(static_cast<Index>(kept.size()));
  for (std::size_t j = 0; j < kept.size(); ++j) {
    Z.col(static_cast<Index>(j)) = core.col(kept[j]);
    g.S(static_cast<Index>(j)) = lambda(kept[j]);
  }
  g.U = product(Q, false, Z, false);
  return g;
}

Matrix qr_triangular_factor(const Matrix& F) {
  const Index n = F.rows(), k = F.cols(), q = std::min(n, k);
  if (q == 0) return Matrix::Zero(q, k);
  Matrix work = F;
  Vector tau(q);
  {
    const SingleThreadedBlas one_thread;
    LAPACKE_dgeqrf(LAPACK_COL_MAJOR, static_cast<lapack_int>(n), static_cast<lapack_int>(k),
                   work.data(), static_cast<lapack_int>(n), tau.data());
  }
  return work.topRows(q).triangularView<Eigen::Upper>();
}

std::optional<Matrix> low_rank_psd_factor(const Matrix& Q, Index max_rank) {
  const Index n = Q.rows();
  if (n == 0 || !Q.allFinite()) return std::nullopt;
  const double q_max = Q.cwiseAbs().maxCoeff();
  if (!(q_max > 0.0)) return Matrix::Zero(n, 0);
  constexpr double eps = std::numeric_limits<double>::epsilon();
  Matrix work = Q;
  std::vector<lapack_int> piv(static_cast<std::size_t>(n));
  lapack_int rank = 0;
  const lapack_int ln = static_cast<lapack_int>(n);
  // dpstrf stops once every diagonal entry of the Schur complement is below tol; for a
  // semidefinite complement that bounds every entry (|s_ij| <= sqrt(s_ii s_jj)).
  const double tol = 4.0 * eps * q_max;
  const lapack_int info =
      LAPACKE_dpstrf(LAPACK_COL_MAJOR, 'L', ln, work.data(), ln, piv.data(), &rank, tol);
  if (info < 0 || rank > max_rank) return std::nullopt;
  // L in the pivoted order: P'QP = Lp Lp', so Q = (P Lp)(P Lp)'.
  const Index r = rank;
  const Matrix Lp = work.leftCols(r).triangularView<Eigen::Lower>();
  Matrix L(n, r);
  for (Index i = 0; i < n; ++i) L.row(piv[static_cast<std::size_t>(i)] - 1) = Lp.row(i);
  // dpstrf does not detect an indefinite Q (it stops at a small or negative pivot), and it
  // leaves the Schur complement unformed: check the whole remainder here against the
  // backward error of a Cholesky factorization of rank r, (r + 1) eps |L||L'| <= (r + 1) eps
  // max |Q| per entry, plus the dropped complement (below tol).
  Matrix remainder = Q;
  if (r > 0) gemm(-1.0, L, false, L, true, 1.0, remainder);
  if (!(remainder.cwiseAbs().maxCoeff() <= 4.0 * double(r + 2) * eps * q_max)) return std::nullopt;
  return L;
}

namespace {
constexpr Index kOversampling = 5;
}  // namespace

std::optional<LowRankRange> low_rank_range(const Matrix& M, Index max_rank, double tol,
                                           double* last_share) {
  const Index m = M.rows(), n = M.cols(), p = std::min({max_rank, m, n});
  if (last_share) *last_share = 1.0;
  if (p <= 0 || !M.allFinite()) return std::nullopt;
  const double m_norm = M.norm();
  if (!(m_norm > 0.0)) return LowRankRange{Matrix::Zero(m, 0), Matrix::Zero(0, n)};
  // Uniform entries in [-1, 1) from the seeded SplitMix64 stream serve a range finder as well as Gaussian
  // ones and cost a nanosecond each (std::mt19937_64 with a distribution: ten).
  Matrix omega(n, p);
  SplitMix64 stream(0x6b657374726c);
  for (Index i = 0; i < omega.size(); ++i) omega.data()[i] = uniform(stream, -1.0, 1.0);
  Matrix Y = product(M, false, omega, false);
  Vector tau(p);
  const lapack_int lm = static_cast<lapack_int>(m);
  {
    const SingleThreadedBlas one_thread;
    LAPACKE_dgeqrf(LAPACK_COL_MAJOR, lm, static_cast<lapack_int>(p), Y.data(), lm, tau.data());
  }
  // ||Y - Q_j Q_j' Y||_F = ||R(j:, j:)||_F for the first j columns Q_j of Q: the smallest j
  // that leaves at most tol / 4 of ||Y||_F, if one below p does.
  const Matrix R = Y.topRows(p).triangularView<Eigen::Upper>();
  const double y_norm = R.norm();
  if (last_share && y_norm > 0.0) *last_share = std::abs(R(p - 1, p - 1)) / y_norm;
  Index r = p;
  double trailing_squared = 0.0;
  for (Index j = p - 1; j >= 0; --j) {
    trailing_squared += R.row(j).tail(p - j).squaredNorm();
    if (std::sqrt(trailing_squared) > 0.25 * tol * y_norm) break;
    r = j;
  }
  // A cut within a few columns of p (and p < m) leaves the sketch too little oversampling to
  // trust its range: the check would most likely fail after costing as much as the sketch.
  if (r >= p || (r + kOversampling > p && p < m)) return std::nullopt;
  LowRankRange range;
  if (r > 0) {
    const SingleThreadedBlas one_thread;
    LAPACKE_dorgqr(LAPACK_COL_MAJOR, lm, static_cast<lapack_int>(r), static_cast<lapack_int>(r),
                   Y.data(), lm, tau.data());
  }
  range.Z = Y.leftCols(r);
  range.P = product(range.Z, true, M, false);
  Matrix remainder = M;
  if (r > 0) gemm(-1.0, range.Z, false, range.P, false, 1.0, remainder);
  if (!(remainder.norm() <= tol * m_norm)) return std::nullopt;
  return range;
}

ComplexVector eigenvalues_only(const Matrix& A, int& info) {
  const Index n = A.rows();
  ComplexVector lambda(n);
  info = 0;
  if (n == 0) return lambda;
  Matrix work = A;
  Vector wr(n), wi(n);
  const lapack_int ln = static_cast<lapack_int>(n);
  double dummy = 0.0;
  const SingleThreadedBlas one_thread(n <= kHessenbergQrOneThreadMaxOrder);
  info = LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', ln, work.data(), ln, wr.data(), wi.data(),
                       &dummy, 1, &dummy, 1);
  for (Index i = 0; i < n; ++i) lambda(i) = Complex(wr(i), wi(i));
  return lambda;
}

}  // namespace kestrel::solvers::detail
