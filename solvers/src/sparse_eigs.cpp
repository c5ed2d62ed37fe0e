// The closed-loop certificate of the sparse CARE solvers: max Re lambda(A - B K, E).
// Small n: every eigenvalue by dense QZ (LAPACK dggev). Large n: ARPACK (arpack-ng, BSD-3,
// Debian libarpack2-dev) implicitly restarted Arnoldi on OP = (A - B K)^-1 E, whose largest
// eigenvalues 1/lambda belong to the lambda nearest 0; OP is applied with the KLU LU of A and
// Sherman-Morrison-Woodbury for the rank-m term B K, so nothing n x n is formed.
#include <lapacke.h>

#include <algorithm>
#include <arpack/arpack.hpp>
#include <cmath>
#include <limits>

#include "sparse_riccati_detail.hpp"

namespace kestrel::solvers::sparse_detail {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double dense_margin(const Data& d, const Matrix& K) {
  Matrix Ac = Matrix(d.p.A) - d.p.B * K;
  Matrix E = d.has_e ? Matrix(d.p.E) : Matrix::Identity(d.n, d.n);
  Vector alpha_re(d.n), alpha_im(d.n), beta(d.n);
  const auto n = static_cast<lapack_int>(d.n);
  double unused = 0.0;
  const lapack_int info =
      LAPACKE_dggev(LAPACK_COL_MAJOR, 'N', 'N', n, Ac.data(), n, E.data(), n, alpha_re.data(),
                    alpha_im.data(), beta.data(), &unused, 1, &unused, 1);
  if (info != 0) return kNaN;
  double top = -std::numeric_limits<double>::infinity();
  // Infinite eigenvalues (beta = 0, only for a singular E, which the solver rejects) skipped.
  for (Index i = 0; i < d.n; ++i)
    if (beta(i) != 0.0) top = std::max(top, alpha_re(i) / beta(i));
  return -top;
}

double arnoldi_margin(const Data& d, const SparsePencil& pencil, const Matrix& K, int nev,
                      std::string* how) {
  const PencilFactorization lu = pencil.factor(Complex(0.0, 0.0));  // A itself
  if (!lu.ok()) {
    *how = "not computed: A is " + lu.message() + " (the shift-invert Arnoldi factors A)";
    return kNaN;
  }
  // (A - B K)^-1 = A^-1 + A^-1 B (I - K A^-1 B)^-1 K A^-1.
  Matrix AiB = d.p.B;
  lu.solve(AiB);
  const Eigen::PartialPivLU<Matrix> capacitance(Matrix::Identity(d.m, d.m) - K * AiB);
  auto apply = [&](const double* x, double* y) {
    Matrix v(d.n, 1);
    const Eigen::Map<const Vector> xv(x, d.n);
    v.col(0) = d.has_e ? Vector(d.E * xv) : Vector(xv);
    lu.solve(v);
    if (d.m > 0) v.col(0) += AiB * capacitance.solve(K * v.col(0));
    Eigen::Map<Vector>(y, d.n) = v.col(0);
  };
  const a_int n = static_cast<a_int>(d.n);
  const a_int k = static_cast<a_int>(std::min<Index>(nev, d.n - 2));
  const a_int ncv = static_cast<a_int>(std::min<Index>(d.n, std::max<Index>(2 * k + 1, 20)));
  if (k < 1) {
    *how = "not computed: n too small for Arnoldi";
    return kNaN;
  }
  std::vector<double> resid(d.n), v(static_cast<std::size_t>(d.n * ncv)),
      workd(static_cast<std::size_t>(3 * d.n));
  const a_int lworkl = 3 * ncv * ncv + 6 * ncv;
  std::vector<double> workl(static_cast<std::size_t>(lworkl));
  a_int iparam[11] = {1, 0, 1000, 1, 0, 0, 1, 0, 0, 0, 0};  // exact shifts, maxit, mode 1
  a_int ipntr[14] = {};
  a_int ido = 0, info = 0;
  const double tol = 0.0;  // machine precision
  while (true) {
    arpack::naupd(ido, arpack::bmat::identity, n, arpack::which::largest_magnitude, k, tol,
                  resid.data(), ncv, v.data(), n, iparam, ipntr, workd.data(), workl.data(), lworkl,
                  info);
    if (ido != 1 && ido != -1) break;
    apply(&workd[static_cast<std::size_t>(ipntr[0] - 1)],
          &workd[static_cast<std::size_t>(ipntr[1] - 1)]);
  }
  if (info < 0) {
    *how = "not computed: ARPACK dnaupd info " + std::to_string(info);
    return kNaN;
  }
  std::vector<double> dr(static_cast<std::size_t>(k + 1)), di(static_cast<std::size_t>(k + 1)),
      workev(static_cast<std::size_t>(3 * ncv));
  std::vector<a_int> select(static_cast<std::size_t>(ncv));
  double z_unused = 0.0;
  a_int info_e = 0;
  arpack::neupd(0, arpack::howmny::ritz_vectors, select.data(), dr.data(), di.data(), &z_unused, 1,
                0.0, 0.0, workev.data(), arpack::bmat::identity, n,
                arpack::which::largest_magnitude, k, tol, resid.data(), ncv, v.data(), n, iparam,
                ipntr, workd.data(), workl.data(), lworkl, info_e);
  const a_int converged = iparam[4];
  if (info_e != 0 || converged < 1) {
    *how = "not computed: ARPACK dneupd info " + std::to_string(info_e) + ", " +
           std::to_string(converged) + " converged";
    return kNaN;
  }
  double top = -std::numeric_limits<double>::infinity();
  for (a_int i = 0; i < std::min(converged, k); ++i) {
    const Complex theta(dr[static_cast<std::size_t>(i)], di[static_cast<std::size_t>(i)]);
    if (theta == Complex(0.0, 0.0)) continue;
    top = std::max(top, (1.0 / theta).real());
  }
  *how = "arnoldi(" + std::to_string(std::min(converged, k)) + " nearest 0)";
  return -top;
}

}  // namespace

double closed_loop_margin(const Data& d, const SparsePencil& pencil, const Matrix& K,
                          const SparseRiccatiOptions& options, std::string* how) {
  if (d.n == 0) {
    *how = "qz";
    return std::numeric_limits<double>::infinity();
  }
  if (d.n <= options.stability_check_max_n) {
    *how = "qz";
    return dense_margin(d, K);
  }
  return arnoldi_margin(d, pencil, K, options.closed_loop_eigenvalues, how);
}

}  // namespace kestrel::solvers::sparse_detail
