// Arnold-Laub (1984) generalized Schur method on the extended (2n+m) pencil, compressed to
// 2n by a QR factorization of its last block column (Van Dooren 1981), so that R is never
// inverted and B R^-1 B' never formed: R may be singular (DARE) or ill-conditioned/indefinite.
//   CARE: L = [A 0 B; -Q -A' -S; S' B' R],  M = [E 0 0; 0 E' 0; 0 0 0]
//   DARE: L = [A 0 B; -Q E' -S; S' 0 R],    M = [E 0 0; 0 A' 0; 0 -B' 0]
// for the vector [x; lambda; u]; the stable deflating subspace [U1; U2; U3] gives
// lambda = X E x, i.e. X = U2 (E U1)^-1. The G form uses the 2n pencil [A -G; -Q -A'], diag(E, E').
#include <cmath>
#include <complex>
#include <limits>
#include <vector>

#define lapack_complex_float std::complex<float>
#define lapack_complex_double std::complex<double>
#include <lapacke.h>

#include "riccati_backends.hpp"
#include "schur_kernels.hpp"

namespace kestrel::solvers::detail {
namespace {

lapack_logical select_left_half(const double* ar, const double*, const double* b) {
  return *b > 0.0 && *ar < 0.0;
}

lapack_logical select_inside_circle(const double* ar, const double* ai, const double* b) {
  return std::hypot(*ar, *ai) < *b;
}

}  // namespace

BackendOutput riccati_generalized_schur(const RiccatiData& d, const RiccatiOptions&) {
  const Index n = d.n, m = d.m;
  const Matrix I = Matrix::Identity(n, n), O = Matrix::Zero(n, n);
  Matrix L(2 * n, 2 * n), M(2 * n, 2 * n);
  if (d.g_form) {
    L << d.A, -d.G, -d.Q, -d.A.transpose();
    M << d.E, O, O, d.E.transpose();
  } else {
    Matrix Le(2 * n + m, 2 * n + m), Me = Matrix::Zero(2 * n + m, 2 * n + m);
    if (!d.discrete) {
      Le << d.A, O, d.B, -d.Q, -d.A.transpose(), -d.S, d.S.transpose(), d.B.transpose(), d.R;
      Me.topLeftCorner(n, n) = d.E;
      Me.block(n, n, n, n) = d.E.transpose();
    } else {
      Le << d.A, O, d.B, -d.Q, d.E.transpose(), -d.S, d.S.transpose(), Matrix::Zero(m, n), d.R;
      Me.topLeftCorner(n, n) = d.E;
      Me.block(n, n, n, n) = d.A.transpose();
      Me.block(2 * n, n, m, n) = -d.B.transpose();
    }
    // Qw' [B; -S; R] = [Rw; 0]: the last 2n rows of Qw' Le, Qw' Me have zero last m columns.
    Eigen::HouseholderQR<Matrix> qr(Le.rightCols(m));
    const Matrix QtL = qr.householderQ().transpose() * Le.leftCols(2 * n);
    const Matrix QtM = qr.householderQ().transpose() * Me.leftCols(2 * n);
    L = QtL.bottomRows(2 * n);
    M = QtM.bottomRows(2 * n);
  }
  // CARE: scale L by a positive scalar so that ||L|| ~ ||M||; eigenvalues scale by it and
  // keep their half plane. (The DARE needs the unit circle fixed: no scaling.)
  const double lm = L.norm(), mm = M.norm();
  const double sigma = (!d.discrete && lm > 0.0 && mm > 0.0) ? lm / mm : 1.0;
  L /= sigma;
  const double pencil_norm = std::sqrt(L.squaredNorm() + M.squaredNorm());  // ||(L, M)||_F
  const lapack_int n2 = static_cast<lapack_int>(2 * n);
  Vector ar(2 * n), ai(2 * n), beta(2 * n);
  Matrix Qz(2 * n, 2 * n), Z(2 * n, 2 * n);
  lapack_int sdim = 0;
  const lapack_int info = LAPACKE_dgges(LAPACK_COL_MAJOR, 'N', 'V', 'S',
                                        d.discrete ? select_inside_circle : select_left_half, n2,
                                        L.data(), n2, M.data(), n2, &sdim, ar.data(), ai.data(),
                                        beta.data(), Qz.data(), n2, Z.data(), n2);
  BackendOutput out;
  if (info != 0 && info != n2 + 2 && info != n2 + 3) {
    out.status = Status::not_converged;
    out.message = "gschur: the QZ algorithm failed (LAPACK info " + std::to_string(info) + ")";
    return out;
  }
  // L, M now hold the generalized Schur form (S, T). An eigenvalue is on the axis / circle to
  // working precision when its chordal distance from it does not exceed its own first-order
  // error bound eps ||(L, M)||_F / s (dtgsna): the backward error of QZ can move it across.
  // Only eigenvalues within sqrt(eps) of the boundary are examined (eigenvectors of those only).
  const double eps = std::numeric_limits<double>::epsilon();
  Vector distance(2 * n);
  std::vector<bool> near(static_cast<std::size_t>(2 * n), false);
  bool any = false;
  for (Index i = 0; i < 2 * n; ++i) {
    distance(i) = chordal_boundary_distance(ar(i), ai(i), beta(i), d.discrete);
    near[i] = distance(i) <= std::sqrt(eps);
    any = any || near[i];
  }
  if (any) {
    const Vector bound = generalized_eigenvalue_error_bounds(L, M, near, pencil_norm);
    for (Index i = 0; i < 2 * n; ++i) {
      if (!near[i] || distance(i) > bound(i)) continue;
      const Complex z = Complex(ar(i), ai(i)) / beta(i);
      out.status = Status::eigenvalues_on_axis;
      out.message = std::string("gschur: pencil eigenvalue ") + format_complex(z * sigma) +
                    (d.discrete ? " lies on the unit circle" : " lies on the imaginary axis") +
                    " to working precision (chordal distance " + message_number(distance(i)) +
                    " <= its error bound " + message_number(bound(i)) +
                    "): no stabilizing solution that double precision can certify";
      return out;
    }
  }
  if (sdim != static_cast<lapack_int>(n)) {
    out.status = Status::no_stabilizing_solution;
    out.message = "gschur: " + std::to_string(sdim) + " stable finite eigenvalues instead of " +
                  std::to_string(n) + " (LAPACK info " + std::to_string(info) + ")";
    return out;
  }
  return solution_from_basis(d.E * Z.topLeftCorner(n, n), Z.bottomLeftCorner(n, n), "gschur");
}

}  // namespace kestrel::solvers::detail
