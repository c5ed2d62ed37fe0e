// Laub's (1979) Schur method on the reduced form: the stable invariant subspace of the
// Hamiltonian (CARE) or the stable deflating subspace of the symplectic pencil (DARE),
// X from the basis [U11; U21] by a solve with U11 (not an inverse).
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <vector>

#define lapack_complex_float std::complex<float>
#define lapack_complex_double std::complex<double>
#include <lapacke.h>

#include "riccati_backends.hpp"
#include "schur_kernels.hpp"

namespace kestrel::solvers::detail {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// U11 with a reciprocal condition number below this gives no digit of X.
constexpr double kU11Rcond = 1e3 * kEps;

lapack_logical select_left_half(const double* wr, const double*) { return *wr < 0.0; }

lapack_logical select_inside_circle(const double* ar, const double* ai, const double* b) {
  return std::hypot(*ar, *ai) < *b;
}

}  // namespace

// X = U21 U11^-1 from a 2n x n basis; status no_stabilizing_solution when U11 is singular to
// working precision (SLICOT-Reference#44: do not return garbage).
BackendOutput solution_from_basis(const Matrix& U1, const Matrix& U2, const char* backend) {
  BackendOutput out;
  Eigen::PartialPivLU<Matrix> lu(U1.transpose());
  const double rc = lu_rcond(lu);
  if (!(rc >= kU11Rcond)) {
    out.status = Status::no_stabilizing_solution;
    out.message = std::string(backend) + ": U11 of the stable subspace basis is singular (rcond " +
                  message_number(rc) + " < " + message_number(kU11Rcond) +
                  "): no stabilizing solution ((A, B) not stabilizable), or an X too ill-conditioned to compute";
    return out;
  }
  out.X = lu.solve(U2.transpose()).transpose();
  return out;
}

BackendOutput riccati_schur(const RiccatiData& d, const RiccatiOptions&) {
  if (!d.has_reduced) return needs_reduced(d, "schur");
  const Index n = d.n;
  // Symplectic scaling X = rho Xs (the similarity diag(sqrt(rho) I, I / sqrt(rho)) of H is
  // symplectic): Qt / rho and rho Gt get equal norms. The diagonal symplectic balancing of
  // badly scaled states is done before any backend runs (riccati_balancing.hpp).
  const double qn = d.Qt.norm(), gn = d.Gt.norm();
  const double rho = (qn > 0.0 && gn > 0.0) ? std::sqrt(qn / gn) : 1.0;
  const Matrix Qs = d.Qt / rho, Gs = rho * d.Gt;
  const lapack_int n2 = static_cast<lapack_int>(2 * n);
  Vector wr(2 * n), wi(2 * n);
  Matrix Z(2 * n, 2 * n);
  lapack_int sdim = 0, info = 0;
  double scale = 0.0;
  Vector beta = Vector::Ones(2 * n);
  Vector balance = Vector::Ones(2 * n);
  Matrix H;     // CARE: the balanced Hamiltonian, then its Schur form
  Matrix L, M;  // DARE: the symplectic pencil, then its generalized Schur form
  double pencil_norm = 0.0;
  if (!d.discrete) {
    H.resize(2 * n, 2 * n);
    H << d.At, -Gs, -Qs, -d.At.transpose();
    // Diagonal balancing D^-1 H D (dgebal, scaling only): the QR algorithm's backward error is
    // eps ||D^-1 H D||, which on badly scaled data (CAREX 4.4: ||H||_F = 9e11, balanced 2e6)
    // is what separates eigenvalues near the axis from it. The basis is mapped back by D.
    lapack_int ilo = 1, ihi = n2;
    LAPACKE_dgebal(LAPACK_COL_MAJOR, 'S', n2, H.data(), n2, &ilo, &ihi, balance.data());
    scale = H.cwiseAbs().colwise().sum().maxCoeff();  // ||D^-1 H D||_1
    info = LAPACKE_dgees(LAPACK_COL_MAJOR, 'V', 'S', select_left_half, n2, H.data(), n2, &sdim,
                         wr.data(), wi.data(), Z.data(), n2);
  } else {
    // L - z M with L = [At 0; -Qt I], M = [I Gt; 0 At'].
    L.resize(2 * n, 2 * n);
    M.resize(2 * n, 2 * n);
    L << d.At, Matrix::Zero(n, n), -Qs, Matrix::Identity(n, n);
    M << Matrix::Identity(n, n), Gs, Matrix::Zero(n, n), d.At.transpose();
    pencil_norm = std::sqrt(L.squaredNorm() + M.squaredNorm());
    Matrix Qz(2 * n, 2 * n);
    info = LAPACKE_dgges(LAPACK_COL_MAJOR, 'N', 'V', 'S', select_inside_circle, n2, L.data(), n2,
                         M.data(), n2, &sdim, wr.data(), wi.data(), beta.data(), Qz.data(), n2,
                         Z.data(), n2);
  }
  BackendOutput out;
  if (info != 0 && info != n2 + 2 && info != n2 + 3) {
    out.status = Status::not_converged;
    out.message = "schur: the QR/QZ algorithm failed (LAPACK info " + std::to_string(info) + ")";
    return out;
  }
  if (!d.discrete) {
    // An eigenvalue is on the axis to working precision when |Re lambda| does not exceed its
    // first-order error bound eps ||H||_1 / s (LAPACK Users' Guide 4.8.1, s = |y'x| from
    // dtrsna): a backward error of that size can move it across. Only eigenvalues within
    // sqrt(eps) ||H||_1 of the axis are examined (eigenvectors of those only). CAREX 2.8
    // (Re = 5e-13, s = 1) is off the axis; CAREX 2.5 at eps = 0 (a Jordan pair at +-i,
    // s = 6e-9) is on it.
    std::vector<bool> near(static_cast<std::size_t>(2 * n), false);
    bool any = false;
    for (Index i = 0; i < 2 * n; ++i) {
      near[i] = std::abs(wr(i)) <= std::sqrt(kEps) * scale;
      any = any || near[i];
    }
    if (any) {
      const Vector bound = eigenvalue_error_bounds(H, near, scale);
      for (Index i = 0; i < 2 * n; ++i) {
        if (near[i] && std::abs(wr(i)) <= bound(i)) {
          out.status = Status::eigenvalues_on_axis;
          out.message = "schur: Hamiltonian eigenvalue " + format_complex(Complex(wr(i), wi(i))) +
                        " lies on the imaginary axis to working precision (|Re| <= " +
                        message_number(bound(i)) +
                        ", its error bound eps ||H||_1 / s): no stabilizing solution that double precision can certify";
          return out;
        }
      }
    }
  } else {
    // The same test on the symplectic pencil: the chordal distance of each eigenvalue from the
    // unit circle against its error bound eps ||(L, M)||_F / s (dtgsna), for eigenvalues
    // within sqrt(eps) of the circle.
    Vector distance(2 * n);
    std::vector<bool> near(static_cast<std::size_t>(2 * n), false);
    bool any = false;
    for (Index i = 0; i < 2 * n; ++i) {
      distance(i) = chordal_boundary_distance(wr(i), wi(i), beta(i), true);
      near[i] = distance(i) <= std::sqrt(kEps);
      any = any || near[i];
    }
    if (any) {
      const Vector bound = generalized_eigenvalue_error_bounds(L, M, near, pencil_norm);
      for (Index i = 0; i < 2 * n; ++i) {
        if (!near[i] || distance(i) > bound(i)) continue;
        const Complex z = Complex(wr(i), wi(i)) / beta(i);
        out.status = Status::eigenvalues_on_axis;
        out.message = "schur: symplectic pencil eigenvalue " + format_complex(z) +
                      " lies on the unit circle to working precision (chordal distance " +
                      message_number(distance(i)) + " <= its error bound " +
                      message_number(bound(i)) + "): no stabilizing solution that double precision can certify";
        return out;
      }
    }
  }
  if (sdim != static_cast<lapack_int>(n)) {
    out.status = Status::no_stabilizing_solution;
    out.message = "schur: " + std::to_string(sdim) + " stable eigenvalues instead of " +
                  std::to_string(n) + " (LAPACK info " + std::to_string(info) + ")";
    return out;
  }
  // In balanced coordinates (orthonormal basis, the classical U11 test) Xb = Z21 Z11^-1; the
  // basis of H is D [Z11; Z21], so X = D2 Xb D1^-1 with D = diag(D1, D2).
  out = solution_from_basis(Z.topLeftCorner(n, n), Z.bottomLeftCorner(n, n), "schur");
  if (out.status == Status::ok) {
    const Vector d1 = balance.head(n), d2 = balance.tail(n);
    Matrix X = d2.asDiagonal() * out.X * d1.cwiseInverse().asDiagonal();
    out.X = x_from_reduced(d, rho * symmetric_part(X));
  }
  return out;
}

}  // namespace kestrel::solvers::detail
