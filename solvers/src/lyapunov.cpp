#include "kestrel/solvers/lyapunov.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "dense_kernels.hpp"
#include "schur_kernels.hpp"
#include "triangular_lyapunov.hpp"

namespace kestrel::solvers {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kIllConditionedRcond = 1e-12;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Hammarling's factor is backward stable: a relative residual above this is not rounding.
constexpr double kFactorResidualLimit = 1e-8;

// Relative residuals exactly as documented in LyapunovResult.
double continuous_residual(const Matrix& A, const Matrix& X, const Matrix& Q, LyapunovForm form) {
  const Matrix AX = detail::product(A, form != LyapunovForm::standard, X, false);
  const Matrix R = AX + AX.transpose() + Q;
  return R.norm() / std::max(2.0 * A.norm() * X.norm() + Q.norm(), 1e-300);
}

double discrete_residual(const Matrix& A, const Matrix& X, const Matrix& Q, LyapunovForm form) {
  const bool standard = form == LyapunovForm::standard;
  const Matrix AXA = detail::product(detail::product(A, !standard, X, false), false, A, standard);
  const Matrix R = AXA - X + Q;
  const double norm_a = A.norm();
  return R.norm() / std::max((norm_a * norm_a + 1.0) * X.norm() + Q.norm(), 1e-300);
}

// The eigenvalue pair (i <= j) closest to making the equation singular:
// |lambda_i + lambda_j| (continuous) or |lambda_i lambda_j - 1| (discrete).
struct ClosestPair {
  double distance = std::numeric_limits<double>::infinity();
  Index i = 0, j = 0;
};

ClosestPair closest_pair(const ComplexVector& lambda, bool discrete) {
  ClosestPair pair;
  const Index n = lambda.size();
  for (Index i = 0; i < n; ++i) {
    for (Index j = i; j < n; ++j) {
      const double d =
          discrete ? std::abs(lambda(i) * lambda(j) - 1.0) : std::abs(lambda(i) + lambda(j));
      if (d < pair.distance) pair = {d, i, j};
    }
  }
  return pair;
}

}  // namespace

LyapunovSolver::LyapunovSolver(const Matrix& A, bool discrete) : A_(A), discrete_(discrete) {
  require_square(A, "A");
  require_finite(A, "A");
  const double start = detail::now_seconds();
  detail::RealSchur schur = detail::real_schur(A);
  T_ = std::move(schur.T);
  U_ = std::move(schur.U);
  eigenvalues_ = std::move(schur.eigenvalues);
  schur_info_ = schur.info;
  schur_seconds_ = detail::now_seconds() - start;
}

LyapunovResult LyapunovSolver::solve(const Matrix& Q, const LyapunovOptions& options) const {
  require_shape(Q, A_.rows(), A_.rows(), "Q");
  require_finite(Q, "Q");
  require_symmetric(Q, "Q");
  const double start = detail::now_seconds();
  const Matrix& A = A_;
  const bool discrete = discrete_;
  const Index n = A.rows();
  const bool standard = options.form == LyapunovForm::standard;
  LyapunovResult result;
  result.X = Matrix::Zero(n, n);
  result.sep_estimate = kNaN;
  result.rcond = kNaN;
  if (n == 0) {
    result.message = "empty equation";
    return result;
  }
  if (schur_info_ != 0) {
    result.status = Status::not_converged;
    result.message =
        "real Schur factorization (dgees) of A failed, INFO = " + std::to_string(schur_info_);
    return result;
  }
  const Matrix& T = T_;
  result.eigenvalues = eigenvalues_;

  // Solves the quasi-triangular equation Omega(Y) = V in place (adjoint: Omega^T(Y) = V),
  // Omega(Y) = T Y + Y T' or T Y T' - Y (standard form), T' Y + Y T or T' Y T - Y
  // (transposed form). Returns false when the equation was singular and perturbed.
  // symmetric: V is symmetric (the solve itself, not the estimator's arbitrary V), which the
  // recursive triangular Lyapunov kernel exploits.
  auto solve_schur = [&](Matrix& V, bool adjoint, bool symmetric) {
    const bool op_standard = standard != adjoint;
    if (discrete) {
      return op_standard ? detail::triangular_stein_standard(T, V)
                         : detail::triangular_stein_transposed(T, T, V);
    }
    int info = 0;
    const double s = symmetric ? detail::triangular_lyapunov(!op_standard, T, V, info)
                     : op_standard ? detail::triangular_sylvester('N', 'T', T, T, V, info)
                                   : detail::triangular_sylvester('T', 'N', T, T, V, info);
    result.scale = std::min(result.scale, s);
    if (s != 1.0) V /= s;
    return info == 0;
  };

  // Products in BLAS (dense_kernels.hpp): Eigen's are single-threaded without -march.
  Matrix Y = detail::product(U_, true, detail::product(Q, false, U_, false), false);
  Y *= -1.0;
  detail::symmetrize_in_place(Y);
  const bool regular = solve_schur(Y, false, true);
  const double solve_scale = result.scale;
  result.X = detail::product(detail::product(U_, false, Y, false), false, U_, true);
  detail::symmetrize_in_place(result.X);

  const double norm_a = A.norm();
  const double operator_norm = discrete ? norm_a * norm_a + 1.0 : 2.0 * norm_a;
  const ClosestPair pair = closest_pair(eigenvalues_, discrete);
  const double pair_tolerance = 10.0 * double(n) * kEps * operator_norm;

  if (options.estimate_separation) {
    const double inverse_norm =
        detail::estimate_operator_norm1(n, n, [&](Matrix& V, bool adj) { solve_schur(V, adj, false); });
    result.sep_estimate = inverse_norm > 0.0 ? 1.0 / inverse_norm : 0.0;
    result.rcond = result.sep_estimate / std::max(operator_norm, 1e-300);
  }
  result.scale = solve_scale;
  result.relative_residual = discrete ? discrete_residual(A, result.X, Q, options.form)
                                      : continuous_residual(A, result.X, Q, options.form);

  std::ostringstream os;
  const std::string lambda_i = format_complex(eigenvalues_(pair.i));
  const std::string lambda_j = format_complex(eigenvalues_(pair.j));
  const char* condition = discrete ? "|lambda_i lambda_j - 1|" : "|lambda_i + lambda_j|";
  if (pair.distance <= pair_tolerance || !regular) {
    result.status = Status::singular;
    os << "singular equation: eigenvalues lambda_" << pair.i + 1 << " = " << lambda_i
       << " and lambda_" << pair.j + 1 << " = " << lambda_j << " of A give " << condition << " = "
       << pair.distance << " <= " << pair_tolerance << "; X is not unique";
  } else if (result.rcond < kIllConditionedRcond) {
    result.status = Status::ill_conditioned;
    os << "ill-conditioned: estimated rcond = " << result.rcond << " < " << kIllConditionedRcond
       << " (sep ~ " << result.sep_estimate << "; closest pair lambda_" << pair.i + 1 << " = "
       << lambda_i << ", lambda_" << pair.j + 1 << " = " << lambda_j << ", " << condition << " = "
       << pair.distance << ")";
  } else {
    os << "solved: relative residual " << result.relative_residual << ", rcond " << result.rcond;
  }
  result.message = os.str();
  result.seconds = detail::now_seconds() - start;
  return result;
}

namespace {

// Hammarling (1982), complex Schur form, one column per step. Solves
//   T^H Y + Y T + R^H R = 0   or   T^H Y T - Y + R^H R = 0   (T upper triangular, stable)
// for the upper triangular U with Y = U^H U; R (n x n, upper triangular) is destroyed.
// Step j, with T = [alpha a; 0 T2], R = [rho r; 0 R2], U = [mu u; 0 U2]:
//   continuous: mu = |rho| / sqrt(-2 Re alpha),  u (T2 + conj(alpha) I) = -conj(rho/mu) r - mu a,
//               y = r - (rho/mu) u;
//   discrete:   mu = |rho| / sqrt(1 - |alpha|^2), u (conj(alpha) T2 - I) = -conj(rho/mu) r
//               - conj(alpha) mu a,  y = alpha r - (rho/mu) (mu a + u T2);
// and the trailing equation keeps its form with R2^H R2 replaced by R2^H R2 + y^H y, whose
// triangular factor a sweep of Givens rotations gives.
ComplexMatrix hammarling_triangular(const ComplexMatrix& T, ComplexMatrix& R, bool discrete) {
  const Index n = T.rows();
  ComplexMatrix U = ComplexMatrix::Zero(n, n);
  Eigen::RowVectorXcd u, y, rhs;
  ComplexMatrix M;
  for (Index j = 0; j < n; ++j) {
    const Complex alpha = T(j, j), rho = R(j, j);
    // (1 - |alpha|)(1 + |alpha|) rather than 1 - |alpha|^2: no cancellation near the circle.
    const double denominator = discrete
                                   ? std::sqrt((1.0 - std::abs(alpha)) * (1.0 + std::abs(alpha)))
                                   : std::sqrt(-2.0 * alpha.real());
    const double mu = std::abs(rho) / denominator;
    U(j, j) = mu;
    const Index n2 = n - j - 1;
    if (n2 == 0) break;
    const auto a = T.row(j).tail(n2);
    const auto T2 = T.bottomRightCorner(n2, n2);
    if (mu == 0.0) {
      // rho = 0: the first row and column of Y vanish and R2^H R2 gains r^H r.
      y = R.row(j).tail(n2);
      u.setZero(n2);
    } else {
      const Complex q = rho / mu;
      if (discrete) {
        M = std::conj(alpha) * T2;
        M.diagonal().array() -= 1.0;
        rhs = -std::conj(q) * R.row(j).tail(n2) - (std::conj(alpha) * mu) * a;
      } else {
        M = T2;
        M.diagonal().array() += std::conj(alpha);
        rhs = -std::conj(q) * R.row(j).tail(n2) - mu * a;
      }
      // Row-vector system u M = rhs with M upper triangular.
      u = M.transpose().triangularView<Eigen::Lower>().solve(rhs.transpose()).transpose();
      if (discrete) {
        y = alpha * R.row(j).tail(n2) - q * (mu * a + u * T2);
      } else {
        y = R.row(j).tail(n2) - q * u;
      }
    }
    U.row(j).tail(n2) = u;
    // Fold y into R2: rotate each row k of R2 against y to annihilate y(k).
    for (Index k = 0; k < n2; ++k) {
      const Index row = j + 1 + k;
      const Complex f = R(row, row), g = y(k);
      if (g == 0.0) continue;
      const double norm_f = std::abs(f);
      const double r = std::hypot(norm_f, std::abs(g));
      const double c = norm_f / r;
      const Complex s =
          norm_f == 0.0 ? std::conj(g) / std::abs(g) : (f / norm_f) * std::conj(g) / r;
      const Index len = n2 - k;
      for (Index col = row; col < row + len; ++col) {
        const Complex top = R(row, col), bottom = y(col - j - 1);
        R(row, col) = c * top + s * bottom;
        y(col - j - 1) = -std::conj(s) * top + c * bottom;
      }
      y(k) = 0.0;
    }
  }
  return U;
}

LyapunovFactorResult solve_lyapunov_factor(const Matrix& A, const Matrix& B, LyapunovForm form,
                                           bool discrete) {
  require_square(A, "A");
  const Index n = A.rows();
  if (form == LyapunovForm::standard) {
    if (B.rows() != n) require_shape(B, n, B.cols(), "B");
  } else if (B.cols() != n) {
    require_shape(B, B.rows(), n, "B");
  }
  require_finite(A, "A");
  require_finite(B, "B");
  const double start = detail::now_seconds();
  LyapunovFactorResult result;
  result.R = Matrix::Zero(n, n);
  if (n == 0) {
    result.message = "empty equation";
    return result;
  }

  // Both forms reduce to the transposed one: F' X + X F + C' C = 0 (or F' X F - X + C' C = 0)
  // with F = A', C = B' for the standard form.
  const Matrix F = form == LyapunovForm::standard ? Matrix(A.transpose()) : A;
  const Matrix C = form == LyapunovForm::standard ? Matrix(B.transpose()) : B;
  const detail::ComplexSchur schur = detail::complex_schur(F);
  if (schur.info != 0) {
    result.status = Status::not_converged;
    result.message =
        "complex Schur factorization (zgees) of A failed, INFO = " + std::to_string(schur.info);
    result.seconds = detail::now_seconds() - start;
    return result;
  }
  // F = A' has the eigenvalues of A (a real matrix's spectrum is closed under conjugation).
  result.eigenvalues = schur.T.diagonal().conjugate();
  for (Index i = 0; i < n; ++i) {
    const Complex lambda = result.eigenvalues(i);
    const bool stable = discrete ? std::abs(lambda) < 1.0 : lambda.real() < 0.0;
    if (!stable) {
      result.status = Status::unstable;
      result.message = "unstable: eigenvalue " + format_complex(lambda) +
                       (discrete ? " of A has |lambda| >= 1" : " of A has Re(lambda) >= 0") +
                       "; the Lyapunov solution is not positive semidefinite";
      result.R.setConstant(kNaN);
      result.relative_residual = kNaN;
      result.seconds = detail::now_seconds() - start;
      return result;
    }
  }

  // In Schur coordinates Y = Z^H X Z solves the equation with T and C Z; start from the
  // triangular factor of C Z (zero rows pad a short C).
  const ComplexMatrix CZ = C.cast<Complex>() * schur.Z;
  ComplexMatrix R0 = ComplexMatrix::Zero(n, n);
  if (CZ.rows() > 0) {
    const Eigen::HouseholderQR<ComplexMatrix> qr(CZ);
    const Index k = std::min(CZ.rows(), n);
    R0.topRows(k) = qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
  }
  const ComplexMatrix U = hammarling_triangular(schur.T, R0, discrete);

  // X = Z U^H U Z^H = W^H W with W = U Z^H; X is real, so X = [Re W; Im W]' [Re W; Im W]
  // and a real QR of that stack gives the real triangular factor.
  const ComplexMatrix W = U * schur.Z.adjoint();
  Matrix stacked(2 * n, n);
  stacked.topRows(n) = W.real();
  stacked.bottomRows(n) = W.imag();
  const Eigen::HouseholderQR<Matrix> qr(stacked);
  result.R = qr.matrixQR().topRows(n).triangularView<Eigen::Upper>();
  for (Index i = 0; i < n; ++i)
    if (result.R(i, i) < 0.0) result.R.row(i) *= -1.0;

  // The residual of X = R'R with R and B scaled by one power of 2 (the relative residual is
  // invariant under it): R'R and B B' overflow where R and B are representable (entries of
  // 1e160), and a NaN residual must not pass as a certificate.
  const double largest = std::max(result.R.cwiseAbs().maxCoeff(), B.cwiseAbs().maxCoeff());
  const double unit = largest > 0.0 && std::isfinite(largest)
                          ? std::ldexp(1.0, -std::ilogb(largest))
                          : 1.0;
  const Matrix Rs = unit * result.R, Bs = unit * B;
  const Matrix X = Rs.transpose() * Rs;
  const Matrix Q =
      form == LyapunovForm::standard ? Matrix(Bs * Bs.transpose()) : Matrix(Bs.transpose() * Bs);
  result.relative_residual =
      discrete ? discrete_residual(A, X, Q, form) : continuous_residual(A, X, Q, form);
  std::ostringstream os;
  if (!(result.relative_residual <= kFactorResidualLimit)) {
    result.status = Status::ill_conditioned;
    os << "the factor does not solve the equation to working accuracy: relative residual "
       << result.relative_residual << " > " << kFactorResidualLimit
       << (std::isfinite(result.relative_residual) ? "" : " (the data overflow double precision)");
  } else {
    os << "solved (Hammarling): relative residual " << result.relative_residual;
  }
  result.message = os.str();
  result.seconds = detail::now_seconds() - start;
  return result;
}

}  // namespace

namespace {
LyapunovResult solve_once(const Matrix& A, const Matrix& Q, const LyapunovOptions& options,
                          bool discrete) {
  require_square(A, "A");
  require_shape(Q, A.rows(), A.rows(), "Q");
  const LyapunovSolver solver(A, discrete);
  LyapunovResult result = solver.solve(Q, options);
  result.seconds += solver.schur_seconds();
  return result;
}
}  // namespace

LyapunovResult solve_continuous_lyapunov(const Matrix& A, const Matrix& Q,
                                         const LyapunovOptions& options) {
  return solve_once(A, Q, options, false);
}

LyapunovResult solve_discrete_lyapunov(const Matrix& A, const Matrix& Q,
                                       const LyapunovOptions& options) {
  return solve_once(A, Q, options, true);
}

LyapunovFactorResult solve_continuous_lyapunov_factor(const Matrix& A, const Matrix& B,
                                                      LyapunovForm form) {
  return solve_lyapunov_factor(A, B, form, false);
}

LyapunovFactorResult solve_discrete_lyapunov_factor(const Matrix& A, const Matrix& B,
                                                    LyapunovForm form) {
  return solve_lyapunov_factor(A, B, form, true);
}

}  // namespace kestrel::solvers
