// CARE by the matrix sign function of the (scaled) Hamiltonian, Newton iteration with
// determinantal scaling (Byers 1987): Z <- (c Z + (c Z)^-1) / 2, c = |det Z|^(-1/2n).
// With W = sign(H), the stable subspace [I; Y] is the null space of W + I:
//   [W12; W22 + I] Y = -[W11 + I; W21]   (least squares, 2n x n).
#include <cmath>
#include <limits>
#include <complex>
#include <sstream>
#include <vector>

#define lapack_complex_float std::complex<float>
#define lapack_complex_double std::complex<double>
#include <lapacke.h>

#include "dense_kernels.hpp"
#include "riccati_backends.hpp"

namespace kestrel::solvers::detail {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

}  // namespace

BackendOutput riccati_sign(const RiccatiData& d, const RiccatiOptions& options) {
  BackendOutput out;
  if (d.discrete) {
    out.status = Status::invalid_input;
    out.message = "options.method: sign backend solves CARE only";
    return out;
  }
  if (!d.has_reduced) return needs_reduced(d, "sign");
  const Index n = d.n, n2 = 2 * n;
  const double qn = d.Qt.norm(), gn = d.Gt.norm();
  const double rho = (qn > 0.0 && gn > 0.0) ? std::sqrt(qn / gn) : 1.0;  // as in schur
  Matrix Z(n2, n2);
  Z << d.At, -rho * d.Gt, -d.Qt / rho, -d.At.transpose();
  bool scaling = true;
  double change = std::numeric_limits<double>::infinity();
  const double tolerance = 10.0 * double(n2) * kEps;
  bool converged = false;
  for (int k = 0; k < options.max_iterations; ++k) {
    const DenseLU lu(Z);  // LAPACK: Eigen's LU and inverse are 3-10x slower here
    const double rcond = lu.rcond();
    if (!(rcond > kEps)) {
      out.status = Status::eigenvalues_on_axis;
      out.message = "sign: iterate singular to working precision (rcond " +
                    message_number(rcond) +
                    "): the Hamiltonian has an eigenvalue on or at the imaginary axis";
      return out;
    }
    const double c = scaling ? std::exp(-lu.log_abs_det() / double(n2)) : 1.0;
    Matrix Znew = lu.inverse();
    Znew *= 0.5 / c;
    Znew += (0.5 * c) * Z;
    const double new_change = (Znew - Z).lpNorm<1>() / std::max(Znew.lpNorm<1>(), 1e-300);
    Z = std::move(Znew);
    ++out.iterations;
    if (new_change < 1e-2) scaling = false;  // near convergence scaling only slows it down
    if (new_change <= tolerance || (!scaling && new_change >= change && change < 1e-6)) {
      converged = true;
      break;
    }
    change = new_change;
  }
  if (!converged) {
    out.status = Status::not_converged;
    out.message = "sign: no convergence in " + std::to_string(options.max_iterations) +
                  " steps (relative change " + message_number(change) +
                  "); eigenvalues of H near the imaginary axis?";
    return out;
  }
  const Matrix I = Matrix::Identity(n, n);
  Matrix lhs(n2, n), rhs(n2, n);
  lhs << Z.topRightCorner(n, n), Z.bottomRightCorner(n, n) + I;
  rhs << -(Z.topLeftCorner(n, n) + I), -Z.bottomLeftCorner(n, n);
  // Rank-revealing least squares (dgelsy, complete orthogonal factorization with column
  // pivoting), rank threshold as Eigen's ColPivHouseholderQR: eps times the dimension.
  std::vector<lapack_int> pivots(static_cast<std::size_t>(n), 0);
  lapack_int rank = 0;
  const lapack_int info = LAPACKE_dgelsy(
      LAPACK_COL_MAJOR, static_cast<lapack_int>(n2), static_cast<lapack_int>(n),
      static_cast<lapack_int>(n), lhs.data(), static_cast<lapack_int>(n2), rhs.data(),
      static_cast<lapack_int>(n2), pivots.data(), double(n2) * kEps, &rank);
  if (info != 0 || rank < n) {
    out.status = Status::no_stabilizing_solution;
    out.message = "sign: [W12; W22 + I] has rank " + std::to_string(rank) + " < " +
                  std::to_string(n) + ": no stabilizing solution, or an X too ill-conditioned to compute";
    return out;
  }
  out.X = x_from_reduced(d, rho * Matrix(rhs.topRows(n)));
  return out;
}

}  // namespace kestrel::solvers::detail
