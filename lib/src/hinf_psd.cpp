#include "hinf_psd.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "kestrel/solvers/lyapunov.hpp"

namespace kestrel::lti::detail {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kPsdTolerance = 1e-8;
constexpr double kFloorSafety = 10.0;

double norm2_symmetric(const Matrix& S) {
  if (S.size() == 0) return 0.0;
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(0.5 * (S + S.transpose()),
                                                  Eigen::EigenvaluesOnly);
  return std::max(std::abs(eig.eigenvalues()(0)),
                  std::abs(eig.eigenvalues()(eig.eigenvalues().size() - 1)));
}

double norm2(const Matrix& M) {
  if (M.size() == 0) return 0.0;
  return Eigen::JacobiSVD<Matrix>(M).singularValues()(0);
}

}  // namespace

PsdVerdict psd_check(const solvers::RiccatiProblem& problem,
                     const solvers::RiccatiResult& solution) {
  PsdVerdict v;
  const Matrix& X = solution.X;
  const Index n = X.rows();
  if (n == 0) {
    v.holds = true;
    return v;
  }
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(0.5 * (X + X.transpose()),
                                                  Eigen::EigenvaluesOnly);
  const Vector& d = eig.eigenvalues();
  const double x_norm = std::max(std::abs(d(0)), std::abs(d(n - 1)));
  v.lambda_min = d(0);
  v.relative = d(0) / std::max(1.0, x_norm);
  if (d(0) >= -kPsdTolerance * x_norm) {
    v.holds = true;
    return v;
  }
  // The rounding floor (hinf_psd.hpp).
  const Matrix& K = solution.K;
  const Matrix Ac = problem.A - problem.B * K;
  solvers::LyapunovOptions options;
  options.form = solvers::LyapunovForm::transposed;
  options.estimate_separation = false;
  solvers::LyapunovResult lyap;
  try {
    lyap = solvers::solve_continuous_lyapunov(Ac, Matrix::Identity(n, n), options);
  } catch (const std::exception&) {
    return v;  // no floor: the cheap test decides
  }
  if (!lyap.ok() && lyap.status != solvers::Status::ill_conditioned) return v;
  const Matrix quadratic = K.transpose() * problem.R * K;
  const Matrix AX = problem.A.transpose() * X;
  const Matrix residual = problem.Q + AX + AX.transpose() - quadratic;
  const double terms = norm2_symmetric(problem.Q) + 2.0 * norm2(problem.A) * x_norm +
                       norm2_symmetric(quadratic);
  const double p_norm = norm2_symmetric(lyap.X);
  v.floor = p_norm * (norm2_symmetric(residual) + kFloorSafety * double(n) * kEps * terms);
  v.holds = std::isfinite(v.floor) && d(0) >= -v.floor;
  return v;
}

}  // namespace kestrel::lti::detail
