#include "schur_kernels.hpp"

#include "blas_threads.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <limits>

#define lapack_complex_float std::complex<float>
#define lapack_complex_double std::complex<double>
#include <lapacke.h>

namespace kestrel::solvers::detail {

RealSchur real_schur(const Matrix& A) {
  const Index n = A.rows();
  RealSchur schur;
  schur.T = A;
  schur.U = Matrix::Identity(n, n);
  schur.eigenvalues = ComplexVector::Zero(n);
  if (n == 0) return schur;
  Vector wr(n), wi(n);
  lapack_int sdim = 0;
  const lapack_int ln = static_cast<lapack_int>(n);
  const SingleThreadedBlas one_thread(n <= kHessenbergQrOneThreadMaxOrder);
  schur.info = LAPACKE_dgees(LAPACK_COL_MAJOR, 'V', 'N', nullptr, ln, schur.T.data(), ln, &sdim,
                             wr.data(), wi.data(), schur.U.data(), ln);
  for (Index i = 0; i < n; ++i) schur.eigenvalues(i) = Complex(wr(i), wi(i));
  return schur;
}

ComplexSchur complex_schur(const Matrix& A) {
  const Index n = A.rows();
  ComplexSchur schur;
  schur.T = A.cast<Complex>();
  schur.Z = ComplexMatrix::Identity(n, n);
  if (n == 0) return schur;
  ComplexVector w(n);
  lapack_int sdim = 0;
  const lapack_int ln = static_cast<lapack_int>(n);
  schur.info = LAPACKE_zgees(LAPACK_COL_MAJOR, 'V', 'N', nullptr, ln, schur.T.data(), ln, &sdim,
                             w.data(), schur.Z.data(), ln);
  // zgees leaves rounding-level garbage below the diagonal out of T; make it exact.
  schur.T.triangularView<Eigen::StrictlyLower>().setZero();
  return schur;
}

namespace {

// LAPACK's eigenvector and condition routines (dtrevc/dtrsna, dtgevc/dtgsna) want both
// members of a complex pair, a 2 x 2 diagonal block of the quasi-triangular Q, selected
// consistently: the pair is selected when either member is. count receives the number of
// selected eigenvalues.
std::vector<lapack_int> pairwise_selection(const Matrix& Q, const std::vector<bool>& select,
                                           Index& count) {
  const Index n = Q.rows();
  std::vector<lapack_int> sel(static_cast<std::size_t>(n), 0);
  count = 0;
  for (Index i = 0; i < n; ++i) {
    if (i + 1 < n && Q(i + 1, i) != 0.0) {
      const bool chosen = select[i] || select[i + 1];
      sel[i] = sel[i + 1] = chosen ? 1 : 0;
      count += chosen ? 2 : 0;
      ++i;
    } else {
      sel[i] = select[i] ? 1 : 0;
      count += select[i] ? 1 : 0;
    }
  }
  return sel;
}

// bound(i) = eps norm / s_k for the k-th selected eigenvalue i (+inf where s_k = 0).
void scatter_bounds(const std::vector<lapack_int>& chosen, const Vector& s, double norm,
                    Vector& bound) {
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  Index k = 0;
  for (Index i = 0; i < bound.size(); ++i)
    if (chosen[static_cast<std::size_t>(i)] != 0) {
      bound(i) = s(k) > 0.0 ? kEps * norm / s(k) : std::numeric_limits<double>::infinity();
      ++k;
    }
}

}  // namespace

Vector eigenvalue_error_bounds(const Matrix& T, const std::vector<bool>& select, double norm1) {
  const Index n = T.rows();
  const double inf = std::numeric_limits<double>::infinity();
  Vector bound = Vector::Constant(n, inf);
  Index count = 0;
  std::vector<lapack_int> sel = pairwise_selection(T, select, count);
  if (count == 0) return bound;
  const std::vector<lapack_int> chosen = sel;  // dtrevc rewrites sel for complex pairs
  const lapack_int ln = static_cast<lapack_int>(n), lm = static_cast<lapack_int>(count);
  // Zero-initialized: LAPACKE may NaN-check VL and VR on input (see below).
  Matrix VL = Matrix::Zero(n, count), VR = Matrix::Zero(n, count);
  lapack_int m = 0;
  if (LAPACKE_dtrevc(LAPACK_COL_MAJOR, 'B', 'S', sel.data(), ln, T.data(), ln, VL.data(), ln,
                     VR.data(), ln, lm, &m) != 0)
    return bound;
  sel = chosen;
  Vector s(count), sep(count);
  if (LAPACKE_dtrsna(LAPACK_COL_MAJOR, 'E', 'S', sel.data(), ln, T.data(), ln, VL.data(), ln,
                     VR.data(), ln, s.data(), sep.data(), lm, &m) != 0)
    return bound;
  scatter_bounds(chosen, s, norm1, bound);
  return bound;
}

Vector generalized_eigenvalue_error_bounds(const Matrix& S, const Matrix& T,
                                           const std::vector<bool>& select, double pencil_norm) {
  const Index n = S.rows();
  const double inf = std::numeric_limits<double>::infinity();
  Vector bound = Vector::Constant(n, inf);
  Index count = 0;
  std::vector<lapack_int> sel = pairwise_selection(S, select, count);
  if (count == 0) return bound;
  const std::vector<lapack_int> chosen = sel;
  const lapack_int ln = static_cast<lapack_int>(n), lm = static_cast<lapack_int>(count);
  // Zero-initialized: LAPACKE NaN-checks VL and VR on input, and uninitialized memory made
  // dtgevc return -12 at random (CAREX 2.9 called on the axis with an infinite bound).
  Matrix VL = Matrix::Zero(n, count), VR = Matrix::Zero(n, count);
  lapack_int m = 0;
  if (LAPACKE_dtgevc(LAPACK_COL_MAJOR, 'B', 'S', sel.data(), ln, S.data(), ln, T.data(), ln,
                     VL.data(), ln, VR.data(), ln, lm, &m) != 0)
    return bound;
  sel = chosen;
  Vector s(count), dif(count);
  // The _work interface with explicit workspace (LWORK >= N for JOB = 'E'): LAPACKE_dtgsna
  // with its own workspace query segfaulted here (Debian 12 LAPACKE).
  const lapack_int lwork = std::max<lapack_int>(1, ln);
  std::vector<double> work(static_cast<std::size_t>(lwork));
  std::vector<lapack_int> iwork(static_cast<std::size_t>(n + 6));
  if (LAPACKE_dtgsna_work(LAPACK_COL_MAJOR, 'E', 'S', sel.data(), ln, S.data(), ln, T.data(), ln,
                          VL.data(), ln, VR.data(), ln, s.data(), dif.data(), lm, &m, work.data(),
                          lwork, iwork.data()) != 0)
    return bound;
  scatter_bounds(chosen, s, pencil_norm, bound);
  return bound;
}

double chordal_boundary_distance(double alpha_re, double alpha_im, double beta, bool unit_circle) {
  // Stereographic image of z = alpha / beta on the unit sphere: (2 Re(z), 2 Im(z), |z|^2 - 1)
  // / (|z|^2 + 1), homogeneous in (alpha, beta). The axis is the great circle x1 = 0, the unit
  // circle the equator x3 = 0; the angle to a great circle is asin |x_k|, and the chordal
  // metric is sin(angle / 2) (half the Euclidean chord of the unit sphere).
  const double modulus = std::hypot(alpha_re, alpha_im);
  const double scale = std::max(modulus, beta);
  if (!(scale > 0.0)) return 0.0;  // 0 / 0: an indeterminate (singular) pencil
  const double a = modulus / scale, b = beta / scale, ar = alpha_re / scale;
  const double coordinate = unit_circle ? std::abs(a - b) * (a + b) / (a * a + b * b)
                                        : 2.0 * std::abs(ar) * b / (a * a + b * b);
  return std::sin(0.5 * std::asin(std::min(coordinate, 1.0)));
}

double balance_in_place(Matrix& A) {
  if (A.rows() == 0) return 0.0;
  balance_scaling(A);
  return A.cwiseAbs().colwise().sum().maxCoeff();
}

Vector balance_scaling(Matrix& A) {
  const Index n = A.rows();
  Vector scale = Vector::Ones(n);
  if (n == 0) return scale;
  const lapack_int ln = static_cast<lapack_int>(n);
  lapack_int ilo = 1, ihi = ln;
  if (LAPACKE_dgebal(LAPACK_COL_MAJOR, 'S', ln, A.data(), ln, &ilo, &ihi, scale.data()) != 0)
    scale.setOnes();
  return scale;
}

std::vector<Index> diagonal_blocks(const Matrix& T) {
  const Index n = T.rows();
  std::vector<Index> starts;
  Index i = 0;
  while (i < n) {
    starts.push_back(i);
    i += (i + 1 < n && T(i + 1, i) != 0.0) ? 2 : 1;
  }
  starts.push_back(n);
  return starts;
}

double triangular_sylvester(char trans_a, char trans_b, const Matrix& TA, const Matrix& TB,
                            Matrix& C, int& info) {
  double scale = 1.0;
  info = 0;
  if (C.size() == 0) return scale;
  const lapack_int m = static_cast<lapack_int>(TA.rows());
  const lapack_int n = static_cast<lapack_int>(TB.rows());
  // dtrsyl3 (LAPACK 3.11, blocked, level-3 BLAS) is 2-5x faster than dtrsyl at n >= 200;
  // both return the same scale / INFO contract.
  info = LAPACKE_dtrsyl3(LAPACK_COL_MAJOR, trans_a, trans_b, 1, m, n, TA.data(), m, TB.data(), n,
                         C.data(), m, &scale);
  return scale;
}

namespace {

using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 4, 4>;
using SmallVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 4, 1>;

// Solves A' Y B - Y = R for blocks A (k x k), B (l x l), k, l <= 2, through the
// Kronecker form (B' (x) A' - I) vec(Y) = vec(R). A pivot below the tolerance is
// replaced by it (as dtrsyl does) and reported.
bool solve_small_stein(const Eigen::Ref<const Matrix>& A, const Eigen::Ref<const Matrix>& B,
                       Eigen::Ref<Matrix> R, double tolerance) {
  const Index k = A.rows(), l = B.rows();
  SmallMatrix K(k * l, k * l);
  for (Index q = 0; q < l; ++q)
    for (Index p = 0; p < l; ++p) K.block(q * k, p * k, k, k) = B(p, q) * A.transpose();
  K -= SmallMatrix::Identity(k * l, k * l);
  SmallVector rhs(k * l);
  for (Index q = 0; q < l; ++q) rhs.segment(q * k, k) = R.col(q);
  Eigen::FullPivLU<SmallMatrix> lu(K);
  bool regular = true;
  SmallVector y;
  if (lu.rank() < k * l || lu.matrixLU().diagonal().cwiseAbs().minCoeff() < tolerance) {
    // Perturb the pivots: a wrong-but-finite answer whose residual reports the failure.
    SmallMatrix Kp = K + tolerance * SmallMatrix::Identity(k * l, k * l);
    y = Kp.fullPivLu().solve(rhs);
    regular = false;
  } else {
    y = lu.solve(rhs);
  }
  for (Index q = 0; q < l; ++q) R.col(q) = y.segment(q * k, k);
  return regular;
}

}  // namespace

bool triangular_stein_transposed(const Matrix& T1, const Matrix& T2, Matrix& R) {
  const Index m = T1.rows(), n = T2.rows();
  if (m == 0 || n == 0) return true;
  const std::vector<Index> rows = diagonal_blocks(T1);
  const std::vector<Index> cols = diagonal_blocks(T2);
  const double tolerance =
      std::numeric_limits<double>::epsilon() * std::max({1.0, T1.norm() * T2.norm(), 1e-300});
  bool regular = true;
  Matrix rhs;
  // Column recursion (Barraud 1977): with W = Y(:, <l) T2(<l, l) known, block column l
  // solves T1' Y_l T2_ll - Y_l = R_l - T1' W, a Stein equation in Y_l solved row block
  // by row block because T1' is lower quasi-triangular.
  for (std::size_t bl = 0; bl + 1 < cols.size(); ++bl) {
    const Index cl = cols[bl], nl = cols[bl + 1] - cols[bl];
    rhs = R.middleCols(cl, nl);
    if (cl > 0) rhs.noalias() -= T1.transpose() * (R.leftCols(cl) * T2.block(0, cl, cl, nl));
    const auto T2ll = T2.block(cl, cl, nl, nl);
    for (std::size_t bk = 0; bk + 1 < rows.size(); ++bk) {
      const Index rk = rows[bk], mk = rows[bk + 1] - rows[bk];
      if (rk > 0)
        rhs.middleRows(rk, mk).noalias() -=
            (T1.block(0, rk, rk, mk).transpose() * R.block(0, cl, rk, nl)) * T2ll;
      R.block(rk, cl, mk, nl) = rhs.middleRows(rk, mk);
      regular &=
          solve_small_stein(T1.block(rk, rk, mk, mk), T2ll, R.block(rk, cl, mk, nl), tolerance);
    }
  }
  return regular;
}

bool triangular_stein_standard(const Matrix& T, Matrix& R) {
  // With P the exchange matrix, S = P T' P is upper quasi-triangular and
  // T Y T' - Y = R  <=>  S' (P Y P) S - (P Y P) = P R P.
  const Matrix S = T.transpose().reverse();
  Matrix flipped = R.reverse();
  const bool regular = triangular_stein_transposed(S, S, flipped);
  R = flipped.reverse();
  return regular;
}

double estimate_operator_norm1(Index rows, Index cols,
                               const std::function<void(Matrix&, bool)>& apply) {
  const Index size = rows * cols;
  if (size == 0) return 0.0;
  // Zero-initialized: LAPACKE_dlacn2 NaN-checks both arrays on every call, including the
  // first, and an uninitialized NaN pattern makes it return early with estimate 0.
  Matrix x = Matrix::Zero(rows, cols);
  Vector v = Vector::Zero(size);
  std::vector<lapack_int> sign(static_cast<std::size_t>(size));
  lapack_int isave[3] = {0, 0, 0};
  lapack_int kase = 0;
  double estimate = 0.0;
  const lapack_int n = static_cast<lapack_int>(size);
  for (;;) {
    LAPACKE_dlacn2(n, v.data(), x.data(), sign.data(), &estimate, &kase, isave);
    if (kase == 0) break;
    apply(x, kase == 2);
  }
  return estimate;
}

double now_seconds() {
  using clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(clock::now().time_since_epoch()).count();
}

}  // namespace kestrel::solvers::detail
