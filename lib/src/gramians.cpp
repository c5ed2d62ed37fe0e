#include "kestrel/lti/gramians.hpp"

#include <cmath>
#include <limits>

#include "kestrel/solvers/lyapunov.hpp"

namespace kestrel::lti {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Controllability Gramians solve the standard form, observability ones the transposed.
solvers::LyapunovForm form_of(GramianType type) {
  return type == GramianType::controllability ? solvers::LyapunovForm::standard
                                              : solvers::LyapunovForm::transposed;
}

}  // namespace

std::string unstable_pole(const ComplexVector& poles, bool discrete) {
  for (Index i = 0; i < poles.size(); ++i) {
    const Complex pole = poles(i);
    if (discrete ? std::abs(pole) >= 1.0 : pole.real() >= 0.0) {
      return "unstable: pole " + solvers::format_complex(pole) +
             (discrete ? " has |p| >= 1" : " has Re(p) >= 0");
    }
  }
  return {};
}

GramianResult gramian(const StateSpace& sys, GramianType type) {
  GramianResult result;
  const Index n = sys.num_states();
  if (n == 0) {
    result.W = Matrix(0, 0);
    result.message = "static gain: empty Gramian";
    return result;
  }
  const bool controllability = type == GramianType::controllability;
  const Matrix Q = controllability ? Matrix(sys.B() * sys.B().transpose())
                                   : Matrix(sys.C().transpose() * sys.C());
  const solvers::LyapunovOptions options{form_of(type), true};
  const solvers::LyapunovResult lyap =
      sys.is_discrete() ? solvers::solve_discrete_lyapunov(sys.A(), Q, options)
                        : solvers::solve_continuous_lyapunov(sys.A(), Q, options);
  result.seconds = lyap.seconds;
  // The Gramian is the integral (sum) of e^{At} B B' e^{A't}: it exists only for stable A.
  if (std::string reason = unstable_pole(lyap.eigenvalues, sys.is_discrete()); !reason.empty()) {
    result.status = Status::unstable;
    result.message = std::move(reason);
    result.W = Matrix::Constant(n, n, kNaN);
    result.relative_residual = kNaN;
    result.rcond = kNaN;
    return result;
  }
  result.status = lyap.status;
  result.message = lyap.message;
  result.W = lyap.X;
  result.relative_residual = lyap.relative_residual;
  result.rcond = lyap.rcond;
  return result;
}

GramianFactorResult gramian_factor(const StateSpace& sys, GramianType type) {
  GramianFactorResult result;
  if (sys.is_static()) {
    result.R = Matrix(0, 0);
    result.message = "static gain: empty Gramian";
    return result;
  }
  const bool controllability = type == GramianType::controllability;
  const Matrix& factor = controllability ? sys.B() : sys.C();
  const solvers::LyapunovFactorResult f =
      sys.is_discrete() ? solvers::solve_discrete_lyapunov_factor(sys.A(), factor, form_of(type))
                        : solvers::solve_continuous_lyapunov_factor(sys.A(), factor, form_of(type));
  result.status = f.status;
  result.message =
      f.status == Status::unstable ? unstable_pole(f.eigenvalues, sys.is_discrete()) : f.message;
  result.R = f.R;
  result.relative_residual = f.relative_residual;
  result.seconds = f.seconds;
  return result;
}

HankelSingularValuesResult hankel_singular_values(const StateSpace& sys) {
  HankelSingularValuesResult result;
  if (sys.is_static()) {
    result.values = Vector(0);
    result.message = "static gain: no Hankel singular values";
    return result;
  }
  const GramianFactorResult rc = gramian_factor(sys, GramianType::controllability);
  if (!rc.ok()) {
    result.status = rc.status;
    result.message = rc.message;
    result.values = Vector::Constant(sys.num_states(), kNaN);
    return result;
  }
  const GramianFactorResult ro = gramian_factor(sys, GramianType::observability);
  if (!ro.ok()) {
    result.status = ro.status;
    result.message = ro.message;
    result.values = Vector::Constant(sys.num_states(), kNaN);
    return result;
  }
  // Wc Wo = Rc' Rc Ro' Ro is similar to (Ro Rc')' (Ro Rc'): eigenvalues sigma(Ro Rc')^2.
  const Matrix product = ro.R * rc.R.transpose();
  result.values = Eigen::JacobiSVD<Matrix>(product).singularValues();
  result.message = "Hankel singular values from the Gramian factors";
  return result;
}

BalancedRealizationResult balanced_realization(const StateSpace& sys, double truncation_tolerance) {
  if (!(truncation_tolerance >= 0.0 && truncation_tolerance < 1.0))
    throw_invalid("truncation_tolerance",
                  "expected a value in [0, 1), got " + format_double(truncation_tolerance));
  BalancedRealizationResult result;
  result.system = sys;
  const Index n = sys.num_states();
  result.T = Matrix::Identity(n, n);
  result.T_inverse = Matrix::Identity(n, n);
  if (n == 0) {
    result.hankel_singular_values = Vector(0);
    result.message = "static gain: nothing to balance";
    return result;
  }
  const GramianFactorResult rc = gramian_factor(sys, GramianType::controllability);
  const GramianFactorResult ro =
      rc.ok() ? gramian_factor(sys, GramianType::observability) : GramianFactorResult{};
  if (!rc.ok() || !ro.ok()) {
    result.status = rc.ok() ? ro.status : rc.status;
    result.message = rc.ok() ? ro.message : rc.message;
    result.hankel_singular_values = Vector::Constant(n, kNaN);
    return result;
  }
  const Eigen::JacobiSVD<Matrix> svd(ro.R * rc.R.transpose(),
                                     Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vector& sigma = svd.singularValues();
  result.hankel_singular_values = sigma;
  Index kept = n;
  if (truncation_tolerance > 0.0) {
    while (kept > 1 && !(sigma(kept - 1) > truncation_tolerance * sigma(0))) --kept;
  }
  if (!(sigma(kept - 1) > 1e-13 * sigma(0))) {
    result.status = Status::ill_conditioned;
    result.message = "not minimal: Hankel singular value sigma_" + std::to_string(kept) + " = " +
                     format_double(sigma(kept - 1)) +
                     " <= 1e-13 sigma_1 = " + format_double(sigma(0)) +
                     " (remove the state first: minimal_realization, or truncate)";
    return result;
  }
  result.truncated = n - kept;
  result.truncation_error_bound = 2.0 * sigma.tail(n - kept).sum();
  const Vector root = sigma.head(kept).cwiseSqrt().cwiseInverse();  // S^-1/2
  result.T = rc.R.transpose() * svd.matrixV().leftCols(kept) * root.asDiagonal();
  result.T_inverse = root.asDiagonal() * svd.matrixU().leftCols(kept).transpose() * ro.R;
  const Matrix& Ti = result.T_inverse;
  result.system = StateSpace(Ti * sys.A() * result.T, Ti * sys.B(), sys.C() * result.T, sys.D(),
                             sys.sample_time(), sys.input_names(), sys.output_names());
  const GramianResult wc = gramian(result.system, GramianType::controllability);
  const GramianResult wo = gramian(result.system, GramianType::observability);
  result.gramian_mismatch =
      wc.ok() && wo.ok() ? (wc.W - wo.W).cwiseAbs().maxCoeff() / sigma(0) : kNaN;
  result.message = "balanced by the square-root method; Hankel singular values " +
                   format_double(sigma(0)) + " .. " + format_double(sigma(kept - 1));
  if (result.truncated > 0)
    result.message +=
        "; " + std::to_string(result.truncated) +
        " states with sigma <= " + format_double(truncation_tolerance) +
        " sigma_1 truncated (||G - G_r||_inf <= " + format_double(result.truncation_error_bound) +
        ")";
  return result;
}

}  // namespace kestrel::lti
