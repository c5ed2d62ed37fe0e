// State-feedback H-inf synthesis: one Riccati equation per gamma, bisection on log gamma.
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/hinf_norm.hpp"
#include "kestrel/lti/hinf_synthesis.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "hinf_psd.hpp"

namespace kestrel::lti {

const char* to_string(HinfSynthesisStatus status) {
  switch (status) {
    case HinfSynthesisStatus::ok:
      return "ok";
    case HinfSynthesisStatus::invalid_input:
      return "invalid_input";
    case HinfSynthesisStatus::assumption_failed:
      return "assumption_failed";
    case HinfSynthesisStatus::infeasible:
      return "infeasible";
    case HinfSynthesisStatus::not_converged:
      return "not_converged";
    case HinfSynthesisStatus::verification_failed:
      return "verification_failed";
  }
  return "unknown";
}

namespace {

std::string format_number(double value) {
  std::ostringstream out;
  out.precision(6);
  out << value;
  return out.str();
}

// The plant with u normalized: D12n = D12 T has orthonormal columns (T = V S^-1 from the SVD
// D12 = U S V'), B2n = B2 T; a gain Kn on the normalized input is K = T Kn.
struct NormalizedPlant {
  Matrix A, B1, B2, C1, D11, D12;
  Matrix input_transform;  // T, nu x nu
  // Diagonal state scaling x = diag(state_scaling) z (lti::balance of [A B; C D]): the AREs are
  // solved in z, where badly scaled weight states (1e-8 next to 1e5) no longer look like
  // eigenvalues near the axis.
  Vector state_scaling;

  Matrix original_gain(const Matrix& Kz) const {
    return input_transform * Kz * state_scaling.cwiseInverse().asDiagonal();
  }
  Matrix original_solution(const Matrix& Xz) const {
    const auto inverse = state_scaling.cwiseInverse().asDiagonal();
    return inverse * Xz * inverse;
  }
  double feedthrough_bound = 0.0;  // sigma_max((I - D12n D12n') D11)
};

void validate(const StateFeedbackPlant& plant) {
  require_square(plant.A, "A");
  const Index n = plant.A.rows();
  if (plant.B1.rows() != n) require_shape(plant.B1, n, plant.B1.cols(), "B1");
  if (plant.B2.rows() != n) require_shape(plant.B2, n, plant.B2.cols(), "B2");
  if (plant.C1.cols() != n) require_shape(plant.C1, plant.C1.rows(), n, "C1");
  const Index nz = plant.C1.rows();
  if (plant.B2.cols() == 0) throw InvalidInput("B2: the plant has no control input (nu = 0)");
  if (nz == 0) throw InvalidInput("C1: the plant has no performance output (nz = 0)");
  require_shape(plant.D12, nz, plant.B2.cols(), "D12");
  if (plant.D11.size() != 0) require_shape(plant.D11, nz, plant.B1.cols(), "D11");
  require_finite(plant.A, "A");
  require_finite(plant.B1, "B1");
  require_finite(plant.B2, "B2");
  require_finite(plant.C1, "C1");
  require_finite(plant.D11, "D11");
  require_finite(plant.D12, "D12");
}

// Checks the assumptions; returns the normalized plant (valid only when all hold).
NormalizedPlant check_assumptions(const StateFeedbackPlant& plant,
                                  std::vector<AssumptionCheck>& checks) {
  const Index n = plant.A.rows(), nz = plant.C1.rows(), nu = plant.B2.cols();
  NormalizedPlant normalized;
  normalized.A = plant.A;
  normalized.B1 = plant.B1;
  normalized.C1 = plant.C1;
  normalized.D11 = plant.D11.size() != 0 ? plant.D11 : Matrix::Zero(nz, plant.B1.cols());

  // Each assumption is decided by lti/assumptions (the rules of hinf_output_feedback and the
  // analysis commands).
  AssumptionCheck rank = check_full_column_rank("D12 full column rank", plant.D12, plant.C1);
  if (rank.holds) {
    Eigen::JacobiSVD<Matrix> svd(plant.D12, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const Vector& sigma = svd.singularValues();
    normalized.input_transform = svd.matrixV() * sigma.cwiseInverse().asDiagonal();
    normalized.D12 = svd.matrixU();
    normalized.B2 = plant.B2 * normalized.input_transform;
    const Index nw = plant.B1.cols();
    Matrix B(n, nw + nu), D(nz, nw + nu);
    B << normalized.B1, normalized.B2;
    D << normalized.D11, normalized.D12;
    const BalanceResult balanced = balance(StateSpace(normalized.A, B, normalized.C1, D));
    normalized.state_scaling = balanced.scaling;
    normalized.A = balanced.system.A();
    normalized.B1 = balanced.system.B().leftCols(nw);
    normalized.B2 = balanced.system.B().rightCols(nu);
    normalized.C1 = balanced.system.C();
    const Matrix projected =
        normalized.D11 - normalized.D12 * (normalized.D12.transpose() * normalized.D11);
    normalized.feedthrough_bound =
        projected.size() ? Eigen::JacobiSVD<Matrix>(projected).singularValues()(0) : 0.0;
  } else {
    rank.detail += ": the control is not penalized in every direction";
  }
  checks.push_back(rank);
  checks.push_back(check_stabilizable("(A, B2) stabilizable", plant.A, plant.B2));
  // No invariant zeros of [A - sI, B2; C1, D12] on the imaginary axis: otherwise the X
  // Hamiltonian has imaginary eigenvalues at every gamma.
  const std::string zeros_name = "[A - jwI, B2; C1, D12] has no zeros on the imaginary axis";
  if (rank.holds) {
    checks.push_back(check_no_axis_zeros(zeros_name, plant.A, plant.B2, plant.C1, plant.D12));
  } else {
    checks.push_back({zeros_name, true, "not checked (D12 rank deficient)", {}});
  }
  return normalized;
}

double max_real_eigenvalue(const Matrix& M) {
  if (M.size() == 0) return -std::numeric_limits<double>::infinity();
  return sorted_eigenvalues(M).real().maxCoeff();
}

// The feasibility test at one gamma on the normalized plant; Kn is the gain on the normalized u.
GammaTest test_gamma(const NormalizedPlant& plant, double gamma,
                     const solvers::RiccatiOptions& riccati_options, Matrix* Kn, Matrix* X,
                     solvers::RiccatiResult* certificate) {
  GammaTest test;
  test.gamma = gamma;
  if (!(gamma > plant.feedthrough_bound * (1.0 + 1e-12))) {
    test.failed_test = "feedthrough_bound";
    test.detail =
        "gamma <= sigma_max((I - D12 D12^+) D11) = " + format_number(plant.feedthrough_bound);
    return test;
  }
  const Index n = plant.A.rows(), nw = plant.B1.cols(), nu = plant.B2.cols();
  Matrix Dh(plant.D11.rows(), nw + nu);
  Dh << plant.D11, plant.D12;
  solvers::RiccatiProblem problem;
  problem.A = plant.A;
  problem.B.resize(n, nw + nu);
  problem.B << plant.B1, plant.B2;
  problem.Q = plant.C1.transpose() * plant.C1;
  // w scaled by gamma (B1 / gamma, D11 / gamma): the same X, and R = Dh'Dh - diag(I, 0) stays
  // well conditioned at any gamma (the u rows of K, the gain, are unchanged).
  Dh.leftCols(nw) /= gamma;
  problem.B.leftCols(nw) /= gamma;
  problem.R = Dh.transpose() * Dh;
  problem.R.topLeftCorner(nw, nw) -= Matrix::Identity(nw, nw);
  problem.R = 0.5 * (problem.R + problem.R.transpose());
  problem.Q = 0.5 * (problem.Q + problem.Q.transpose());
  problem.S = plant.C1.transpose() * Dh;
  solvers::RiccatiResult riccati = solvers::solve_care(problem, riccati_options);
  test.x_residual = riccati.relative_residual;
  if (!riccati.ok()) {
    test.failed_test =
        riccati.status == solvers::Status::eigenvalues_on_axis ? "x_hamiltonian_axis" : "x_riccati";
    test.detail = riccati.message;
    if (certificate) *certificate = std::move(riccati);
    return test;
  }
  // X >= 0 against the rounding floor of its equation (hinf_psd.hpp).
  const detail::PsdVerdict psd = detail::psd_check(problem, riccati);
  test.x_min_eigenvalue = psd.relative;
  if (!psd.holds) {
    test.failed_test = "x_not_psd";
    test.detail = "lambda_min(X) = " + format_number(psd.lambda_min) + " (relative " +
                  format_number(psd.relative) +
                  (psd.floor > 0.0 ? ", rounding floor " + format_number(psd.floor) : "") + ")";
    if (certificate) *certificate = std::move(riccati);
    return test;
  }
  // u = -(rows of u in Rg^-1 (Bh'X + Dh'C1)) x; the solver's K is Rg^-1 (Bh'X + S').
  const Matrix gain = -riccati.K.bottomRows(nu);
  const Matrix closed_loop = plant.A + plant.B2 * gain;
  test.closed_loop_margin = -max_real_eigenvalue(closed_loop);
  if (!(test.closed_loop_margin > 0.0)) {
    test.failed_test = "closed_loop";
    test.detail = "A + B2 K has an eigenvalue with Re = " + format_number(-test.closed_loop_margin);
    if (certificate) *certificate = std::move(riccati);
    return test;
  }
  test.feasible = true;
  if (Kn) *Kn = gain;
  if (X) *X = riccati.X;
  if (certificate) *certificate = std::move(riccati);
  return test;
}

StateSpace closed_loop_system(const StateFeedbackPlant& plant, const Matrix& K) {
  const Matrix D11 =
      plant.D11.size() != 0 ? plant.D11 : Matrix::Zero(plant.C1.rows(), plant.B1.cols());
  return StateSpace(plant.A + plant.B2 * K, plant.B1, plant.C1 + plant.D12 * K, D11);
}

void validate_options(const HinfSynthesisOptions& options) {
  if (!(options.relative_tolerance >= 1e-12 && options.relative_tolerance <= 1.0))
    throw InvalidInput("relative_tolerance: expected a value in [1e-12, 1], got " +
                       format_number(options.relative_tolerance));
  if (!(options.suboptimality >= 0.0 && std::isfinite(options.suboptimality)))
    throw InvalidInput("suboptimality: expected delta >= 0, got " +
                       format_number(options.suboptimality));
  if (!(options.gamma_max >= 0.0 && std::isfinite(options.gamma_max)))
    throw InvalidInput("gamma_max: expected a positive number (0 = automatic), got " +
                       format_number(options.gamma_max));
  if (!(options.fixed_gamma >= 0.0 && std::isfinite(options.fixed_gamma)))
    throw InvalidInput("fixed_gamma: expected a positive number (0 = bisection), got " +
                       format_number(options.fixed_gamma));
  if (options.max_iterations < 2)
    throw InvalidInput("max_iterations: expected >= 2, got " +
                       std::to_string(options.max_iterations));
}

// The LQ gain (gamma = inf: R = I in normalized u), whose closed-loop norm bounds gamma_opt
// from above.
bool lq_upper_bound(const StateFeedbackPlant& plant, const NormalizedPlant& normalized,
                    const solvers::RiccatiOptions& riccati_options, double* bound,
                    std::string* why) {
  const Index nu = normalized.B2.cols();
  solvers::RiccatiProblem problem;
  problem.A = normalized.A;
  problem.B = normalized.B2;
  problem.Q = normalized.C1.transpose() * normalized.C1;
  problem.Q = 0.5 * (problem.Q + problem.Q.transpose());
  problem.R = Matrix::Identity(nu, nu);
  problem.S = normalized.C1.transpose() * normalized.D12;
  const solvers::RiccatiResult lq = solvers::solve_care(problem, riccati_options);
  if (!lq.ok()) {
    *why = "the LQ (gamma = inf) Riccati equation has no stabilizing solution: " + lq.message;
    return false;
  }
  const Matrix K = -normalized.original_gain(lq.K);
  const HinfNormResult norm = hinf_norm(closed_loop_system(plant, K));
  if (norm.status != HinfNormStatus::ok) {
    *why = "the LQ closed loop norm could not be computed: " + norm.message;
    return false;
  }
  *bound = norm.upper_bound;
  return true;
}

}  // namespace

GammaTest hinf_state_feedback_test(const StateFeedbackPlant& plant, double gamma,
                                   const solvers::RiccatiOptions& riccati_options, Matrix* K,
                                   Matrix* X, solvers::RiccatiResult* riccati) {
  validate(plant);
  std::vector<AssumptionCheck> checks;
  const NormalizedPlant normalized = check_assumptions(plant, checks);
  if (!checks.front().holds) throw InvalidInput("D12: " + checks.front().detail);
  Matrix Kn;
  GammaTest test = test_gamma(normalized, gamma, riccati_options, &Kn, X, riccati);
  if (test.feasible && K) *K = normalized.original_gain(Kn);
  if (test.feasible && X) *X = normalized.original_solution(*X);
  return test;
}

StateFeedbackResult hinf_state_feedback(const StateFeedbackPlant& plant,
                                        const HinfSynthesisOptions& options) {
  StateFeedbackResult result;
  try {
    validate(plant);
    validate_options(options);
  } catch (const InvalidInput& error) {
    result.status = HinfSynthesisStatus::invalid_input;
    result.message = error.what();
    return result;
  }
  const NormalizedPlant normalized = check_assumptions(plant, result.assumptions);
  for (const AssumptionCheck& check : result.assumptions) {
    if (!check.holds) {
      result.status = HinfSynthesisStatus::assumption_failed;
      result.message = "assumption failed: " + check.name + ": " + check.detail;
      return result;
    }
  }

  auto run_test = [&](double gamma) {
    GammaTest test = test_gamma(normalized, gamma, options.riccati, nullptr, nullptr, nullptr);
    result.log.push_back(test);
    return test.feasible;
  };
  auto out_of_tests = [&] { return static_cast<int>(result.log.size()) >= options.max_iterations; };

  double gamma_design = options.fixed_gamma;
  if (gamma_design == 0.0) {
    // Bracket: hi feasible, lo infeasible (or the feedthrough bound).
    double hi = options.gamma_max;
    if (hi == 0.0) {
      std::string why;
      if (!lq_upper_bound(plant, normalized, options.riccati, &hi, &why)) {
        result.status = HinfSynthesisStatus::infeasible;
        result.message = why;
        return result;
      }
      hi = std::max(1.01 * hi, 2.0 * normalized.feedthrough_bound);
      if (hi == 0.0) hi = 1.0;  // z = 0 on the closed loop: any gamma > 0 is achievable
      while (!run_test(hi)) {   // rounding at the LQ bound; doubling is the safe answer
        if (out_of_tests() || hi > 1e300) {
          result.status = HinfSynthesisStatus::infeasible;
          result.message = "no achievable gamma found up to " + format_number(hi);
          return result;
        }
        hi *= 2.0;
      }
    } else if (!run_test(hi)) {
      result.status = HinfSynthesisStatus::infeasible;
      result.message = "gamma_max = " + format_number(hi) + " is not achievable (" +
                       result.log.back().failed_test + ": " + result.log.back().detail + ")";
      return result;
    }
    double lo = normalized.feedthrough_bound;
    if (lo == 0.0) {
      // Halve until infeasible; a plant with gamma_opt = 0 (e.g. B1 = 0) stops at 1e-12 hi.
      lo = hi;
      const double floor = 1e-12 * hi;
      while (lo > floor) {
        lo *= 0.5;
        if (!run_test(lo)) break;
        hi = lo;
        if (out_of_tests()) break;
      }
      if (lo <= floor) lo = 0.0;
    }
    while (lo > 0.0 && hi / lo > 1.0 + options.relative_tolerance && !out_of_tests()) {
      const double mid = std::sqrt(lo * hi);
      (run_test(mid) ? hi : lo) = mid;
    }
    if (lo > 0.0 && hi / lo > 1.0 + options.relative_tolerance) {
      result.status = HinfSynthesisStatus::not_converged;
      result.gamma_opt = hi;
      result.message = "bisection stopped after " + std::to_string(result.log.size()) +
                       " tests with gamma in [" + format_number(lo) + ", " + format_number(hi) +
                       "]";
      return result;
    }
    result.gamma_opt = hi;
    gamma_design = (1.0 + options.suboptimality) * hi;
  }

  result.gamma = gamma_design;
  Matrix Kn;
  GammaTest final_test =
      test_gamma(normalized, gamma_design, options.riccati, &Kn, &result.X, &result.riccati);
  result.log.push_back(final_test);
  if (!final_test.feasible) {
    result.status = HinfSynthesisStatus::infeasible;
    result.message = "gamma = " + format_number(gamma_design) + " is not achievable (" +
                     final_test.failed_test + ": " + final_test.detail + ")";
    return result;
  }
  result.K = normalized.original_gain(Kn);
  result.X = normalized.original_solution(result.X);

  // Independent check on the original (unnormalized) data.
  const StateSpace closed_loop = closed_loop_system(plant, result.K);
  result.closed_loop_max_real_pole = max_real_eigenvalue(closed_loop.A());
  const HinfNormResult norm = hinf_norm(closed_loop);
  result.closed_loop_hinf = norm.norm;
  const double tolerance = std::max(options.relative_tolerance, 1e-8);
  if (norm.status != HinfNormStatus::ok) {
    result.status = HinfSynthesisStatus::verification_failed;
    result.message =
        std::string("closed loop check failed: ") + to_string(norm.status) + ": " + norm.message;
  } else if (norm.lower_bound > gamma_design * (1.0 + tolerance)) {
    result.status = HinfSynthesisStatus::verification_failed;
    result.message = "closed loop check failed: ||T_zw||_inf = " + format_number(norm.lower_bound) +
                     " > gamma = " + format_number(gamma_design);
  } else {
    result.status = HinfSynthesisStatus::ok;
    result.message = "gamma = " + format_number(gamma_design) +
                     ", ||T_zw||_inf = " + format_number(norm.norm) + " after " +
                     std::to_string(result.log.size()) + " gamma tests";
  }
  return result;
}

}  // namespace kestrel::lti
