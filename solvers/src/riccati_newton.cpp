// Newton's method on the reduced form (Y = E'XE):
//   CARE: Kleinman (1968) with the exact line search of Benner & Byers (1998):
//         Ac = At - Gt Y, Ac'N + N Ac = -Res(Y), Y <- Y + t N, t minimizing
//         ||Res(Y + t N)||_F = ||(1 - t) Res(Y) - t^2 N Gt N||_F over [0, 2].
//   DARE: Hewer (1971) in correction form: Ac = (I + Gt Y)^-1 At, Ac'N Ac - N = -Res(Y).
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <sstream>

#include "dense_kernels.hpp"
#include "kestrel/solvers/lyapunov.hpp"
#include "riccati_backends.hpp"
#include "schur_kernels.hpp"
#include "triangular_lyapunov.hpp"

namespace kestrel::solvers::detail {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// argmin over [0, 2] of f(t) = a (1-t)^2 - 2 b (1-t) t^2 + c t^4, a = ||R||^2, b = <R, V>,
// c = ||V||^2: the endpoints and the real roots of the cubic f'(t) / 2 =
// 2 c t^3 + 3 b t^2 + (a - 2 b) t - a.
double line_search(double a, double b, double c) {
  auto f = [&](double t) {
    return a * (1 - t) * (1 - t) - 2 * b * (1 - t) * t * t + c * t * t * t * t;
  };
  double best = 1.0, fbest = f(1.0);
  auto consider = [&](double t) {
    if (t >= 0.0 && t <= 2.0 && f(t) < fbest) {
      best = t;
      fbest = f(t);
    }
  };
  consider(0.0);
  consider(2.0);
  const double coeff[4] = {2 * c, 3 * b, a - 2 * b, -a};
  if (std::abs(coeff[0]) > 0.0) {
    Eigen::Matrix3d companion = Eigen::Matrix3d::Zero();
    companion(0, 0) = -coeff[1] / coeff[0];
    companion(0, 1) = -coeff[2] / coeff[0];
    companion(0, 2) = -coeff[3] / coeff[0];
    companion(1, 0) = 1.0;
    companion(2, 1) = 1.0;
    const Eigen::Vector3cd roots = companion.eigenvalues();
    for (int i = 0; i < 3; ++i)
      if (std::abs(roots(i).imag()) <= 1e-8 * (1.0 + std::abs(roots(i)))) consider(roots(i).real());
  }
  return best;
}

// Eigenvalues by dgeev; a failed QR algorithm reads as an unstable eigenvalue (NaN).
ComplexVector closed_loop_eigenvalues(const Matrix& A) {
  int info = 0;
  ComplexVector lambda = eigenvalues_only(A, info);
  if (info != 0) lambda.setConstant(Complex(std::numeric_limits<double>::quiet_NaN(), 0.0));
  return lambda;
}

// Closed-loop matrix of the reduced form at Y.
Matrix closed_loop(const RiccatiData& d, const Matrix& Y) {
  if (!d.discrete) {
    Matrix Ac = d.At;
    gemm(-1.0, d.Gt, false, Y, false, 1.0, Ac);
    return Ac;
  }
  if (d.Bt.size() > 0) {  // At - Bt K: the m x m form (see reduced_dare_gain)
    Matrix Ac = d.At;
    gemm(-1.0, d.Bt, false, reduced_dare_gain(d, Y).K, false, 1.0, Ac);
    return Ac;
  }
  return (Matrix::Identity(d.n, d.n) + d.Gt * Y).partialPivLu().solve(d.At);
}

// The eigenvalue farthest from stability among lambda, and whether all are stable.
bool is_stable(const ComplexVector& lambda, bool discrete, Complex& worst) {
  bool stable = true;
  double margin = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < lambda.size(); ++i) {
    const double mi = discrete ? 1.0 - std::abs(lambda(i)) : -lambda(i).real();
    if (mi < margin) {
      margin = mi;
      worst = lambda(i);
    }
    stable = stable && mi > 0.0;
  }
  return stable;
}

// The Newton correction N: Ac'N + N Ac = -res (CARE) or Ac'N Ac - N = -res (DARE), with
// the closed loop's eigenvalues for the stability check. CARE: one real Schur form of Ac and
// the recursive blocked triangular Lyapunov solve (triangular_lyapunov.hpp), products in BLAS.
struct NewtonStep {
  Matrix N;
  ComplexVector eigenvalues;
  bool ok = false;
  std::string failure;
};

NewtonStep newton_correction(const RiccatiData& d, const Matrix& Ac, const Matrix& res) {
  NewtonStep step;
  if (!d.discrete) {
    const RealSchur schur = real_schur(Ac);
    step.eigenvalues = schur.eigenvalues;
    if (schur.info != 0) {
      step.failure = "real Schur factorization of the closed loop failed (dgees INFO " +
                     std::to_string(schur.info) + ")";
      return step;
    }
    Matrix C = product(schur.U, true, product(res, false, schur.U, false), false);
    C = -symmetric_part(C);
    int info = 0;
    const double scale = triangular_lyapunov(true, schur.T, C, info);
    if (info != 0) return step;  // Ac has eigenvalues nearly opposite: Ac lost stability
    step.N = product(schur.U, false, product(C, false, schur.U, true), false);
    step.N /= scale;
    step.N = symmetric_part(step.N);
    step.ok = true;
    return step;
  }
  LyapunovOptions lyap;
  lyap.form = LyapunovForm::transposed;
  lyap.estimate_separation = false;
  try {
    const LyapunovResult r = solve_discrete_lyapunov(Ac, res, lyap);
    step.eigenvalues = r.eigenvalues;
    step.ok = r.status == Status::ok;
    step.N = r.X;
  } catch (const InvalidInput& e) {
    step.failure = e.what();
  }
  return step;
}

}  // namespace

BackendOutput riccati_newton_from(const RiccatiData& d, const Matrix& X0, int max_steps,
                                  double target) {
  BackendOutput out;
  Matrix Y = reduced_from_x(d, symmetric_part(X0));
  Matrix res = reduced_residual(d, Y);
  double rr = reduced_relative_residual(d, Y, res);
  for (int k = 0; k < max_steps && rr > target; ++k) {
    const Matrix Ac = closed_loop(d, Y);
    const NewtonStep step = newton_correction(d, Ac, res);
    if (!step.failure.empty()) {
      out.status = Status::not_converged;
      out.message = "newton: Lyapunov step failed: " + step.failure;
      break;
    }
    if (k == 0) {
      Complex worst;
      if (!is_stable(step.eigenvalues, d.discrete, worst)) {
        out.status = Status::invalid_input;
        out.message = "newton: the starting point is not stabilizing (closed-loop eigenvalue " +
                      format_complex(worst) + "); give a stabilizing options.initial_gain";
        return out;
      }
    }
    if (!step.ok) break;  // Ac lost stability to rounding: keep Y
    const Matrix& N = step.N;
    double t = 1.0;
    if (!d.discrete) {
      const Matrix V = product(N, false, product(d.Gt, false, N, false), false);
      t = line_search(res.squaredNorm(), (res.array() * V.array()).sum(), V.squaredNorm());
    }
    Matrix Ynew = Y + t * N;
    Ynew = symmetric_part(Ynew);
    const Matrix res_new = reduced_residual(d, Ynew);
    const double rr_new = reduced_relative_residual(d, Ynew, res_new);
    if (!(rr_new < rr)) break;  // stagnation at rounding level
    Y = Ynew;
    res = res_new;
    rr = rr_new;
    ++out.iterations;
  }
  out.X = x_from_reduced(d, Y);
  return out;
}

BackendOutput riccati_newton(const RiccatiData& d, const RiccatiOptions& options) {
  if (!d.has_reduced) return needs_reduced(d, "newton");
  const Index n = d.n;
  Matrix X0 = Matrix::Zero(n, n);
  if (options.initial_gain.size() > 0) {
    // Y0 from the closed loop of K0: Ac'Y + Y Ac + Qk = 0 (CARE) or Ac'Y Ac - Y + Qk = 0
    // (DARE) with Ac = E^-1 (A - B K0), Qk = Q - S K0 - K0'S' + K0'R K0.
    const Matrix& K0 = options.initial_gain;
    const Matrix ABK = d.A - d.B * K0;
    const Matrix Ac = d.has_e ? Matrix(d.E_lu.solve(ABK)) : ABK;
    Complex worst;
    if (!is_stable(closed_loop_eigenvalues(Ac), d.discrete, worst)) {
      BackendOutput out;
      out.status = Status::invalid_input;
      out.message = "options.initial_gain: A - B K0 is not stabilizing (closed-loop eigenvalue " +
                    format_complex(worst) + ")";
      return out;
    }
    Matrix Qk = d.Q - d.S * K0 - K0.transpose() * d.S.transpose() + K0.transpose() * d.R * K0;
    Qk = symmetric_part(Qk);
    LyapunovOptions lyap;
    lyap.form = LyapunovForm::transposed;
    lyap.estimate_separation = false;
    const LyapunovResult first = d.discrete ? solve_discrete_lyapunov(Ac, Qk, lyap)
                                            : solve_continuous_lyapunov(Ac, Qk, lyap);
    X0 = x_from_reduced(d, first.X);
  } else {
    Complex worst;
    if (!is_stable(closed_loop_eigenvalues(d.At), d.discrete, worst)) {
      BackendOutput out;
      out.status = Status::invalid_input;
      out.message =
          std::string("options.initial_gain: empty, and K0 = R^-1 S' is not stabilizing") +
          " (eigenvalue " + format_complex(worst) +
          " of A - B R^-1 S'); newton needs a stabilizing initial gain";
      return out;
    }
  }
  // Iterate to stagnation: the last steps below the target still gain digits of X when
  // rcond is small; max_iterations bounds the work.
  const double target = std::max(options.target_residual, 10.0 * kEps);
  // The Lyapunov solve for K0 counts as the first iteration.
  const int first = options.initial_gain.size() > 0 ? 1 : 0;
  BackendOutput out = riccati_newton_from(d, X0, options.max_iterations - first, 0.0);
  out.iterations += first;
  if (out.status == Status::ok && out.iterations >= options.max_iterations) {
    const Matrix Y = reduced_from_x(d, out.X);
    const double rr = reduced_relative_residual(d, Y, reduced_residual(d, Y));
    if (rr > target) {
      out.status = Status::not_converged;
      out.message = "newton: relative residual " + message_number(rr) + " after " +
                    std::to_string(out.iterations) + " steps (options.max_iterations)";
    }
  }
  return out;
}

}  // namespace kestrel::solvers::detail
