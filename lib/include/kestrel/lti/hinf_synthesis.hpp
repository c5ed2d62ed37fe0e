// H-infinity synthesis by gamma-iteration, explaining every decision it makes.
//
// State feedback (full information), continuous time, one Riccati equation:
//   x' = A x + B1 w + B2 u,   z = C1 x + D11 w + D12 u,   u = K x.
// gamma is achievable iff the H-inf ARE with Bh = [B1 B2], Dh = [D11 D12],
//   A'X + X A - (X Bh + C1'Dh) Rg^-1 (Bh'X + Dh'C1) + C1'C1 = 0,
//   Rg = Dh'Dh - diag(gamma^2 I, 0),
// has a stabilizing solution X >= 0 (Khargonekar-Petersen-Zhou 1990; Zhou-Doyle-Glover 1996,
// ch. 16) with Rg of inertia (nw negative, nu positive), i.e. gamma above the feedthrough bound
// sigma_max((I - D12 D12^+) D11). The gain is the u-part of -Rg^-1 (Bh'X + Dh'C1), which for
// D11 = 0 is K = -(D12'D12)^-1 (B2'X + D12'C1). u is normalized (D12 to orthonormal columns
// by its SVD) before solving, so badly scaled controls (R ~ 1e-15) do not matter.
//
// Output feedback (DGKF, Doyle-Glover-Khargonekar-Francis 1989): see hinf_output_feedback.
//
// Each gamma tried is logged with the test that decided it; the final controller is verified
// independently (closed loop stable, ||T_zw||_inf <= gamma (1 + tol) by hinf_norm). A failed
// verification is an error (status verification_failed), never a warning.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "kestrel/lti/assumptions.hpp"
#include "kestrel/lti/state_space.hpp"
#include "kestrel/solvers/riccati.hpp"

namespace kestrel::lti {

enum class HinfSynthesisStatus {
  ok,
  invalid_input,        // sizes, NaN/Inf, options out of range (message names the argument)
  assumption_failed,    // a structural assumption fails (see assumptions; nothing was iterated)
  infeasible,           // even the upper end of the gamma range is not achievable
  not_converged,        // bisection did not reach the tolerance in max_iterations
  verification_failed,  // the final controller failed the independent closed-loop check
};
const char* to_string(HinfSynthesisStatus status);

constexpr double kNotComputed = std::numeric_limits<double>::quiet_NaN();

// One gamma of the iteration. failed_test is empty when feasible, else one of
//   "feedthrough_bound"      gamma <= the bound on D11 (Rg of the wrong inertia)
//   "x_hamiltonian_axis"     X Hamiltonian has eigenvalues on the imaginary axis
//   "x_riccati"              no stabilizing X (message of the Riccati solver in detail)
//   "x_not_psd"              X has a negative eigenvalue beyond tolerance
//   "y_hamiltonian_axis", "y_riccati", "y_not_psd"     (output feedback)
//   "spectral_radius"        rho(X Y) >= gamma^2       (output feedback)
//   "closed_loop"            the closed loop at this gamma is not stable
struct GammaTest {
  double gamma = 0.0;
  bool feasible = false;
  std::string failed_test;
  std::string detail;
  double x_min_eigenvalue = kNotComputed;  // lambda_min(X) / max(1, ||X||_2)
  double y_min_eigenvalue = kNotComputed;
  double spectral_radius = kNotComputed;  // rho(X Y) / gamma^2
  double x_residual = kNotComputed;       // relative Riccati residuals
  double y_residual = kNotComputed;
  double closed_loop_margin = kNotComputed;  // -max Re lambda of the closed loop at this gamma
};

struct HinfSynthesisOptions {
  double relative_tolerance = 1e-6;  // bisection on log gamma stops at upper/lower <= 1 + tol
  double suboptimality = 0.0;        // delta >= 0: the controller at (1 + delta) gamma_opt
  double gamma_max = 0.0;            // > 0: upper end of the search (0 = automatic)
  double fixed_gamma = 0.0;          // > 0: no bisection, design at this gamma
  int max_iterations = 200;          // gamma tests in all
  // Output feedback, singular D12 / D21: 0 = none, > 0 = this eps, < 0 = automatic (with a
  // warning in the message that gamma is then an upper bound).
  double regularization = 0.0;
  solvers::RiccatiOptions riccati;  // backend for every ARE solve
};

// The state-feedback plant. D11 may be empty (= 0).
struct StateFeedbackPlant {
  Matrix A;    // n x n
  Matrix B1;   // n x nw
  Matrix B2;   // n x nu
  Matrix C1;   // nz x n
  Matrix D11;  // nz x nw, or empty
  Matrix D12;  // nz x nu, full column rank
};

struct StateFeedbackResult {
  HinfSynthesisStatus status = HinfSynthesisStatus::invalid_input;
  std::string message;
  double gamma_opt = kNotComputed;         // the optimum within relative_tolerance (feasible end)
  double gamma = kNotComputed;             // the gamma the gain is designed at
  Matrix K;                                // nu x n, u = K x
  Matrix X;                                // n x n ARE solution at gamma
  solvers::RiccatiResult riccati;          // its certificate (in the normalized u coordinates)
  double closed_loop_hinf = kNotComputed;  // ||T_zw||_inf with u = K x
  double closed_loop_max_real_pole = kNotComputed;  // max Re lambda(A + B2 K)
  std::vector<AssumptionCheck> assumptions;
  std::vector<GammaTest> log;

  bool ok() const { return status == HinfSynthesisStatus::ok; }
};

// Bracketing: the lower end is the feedthrough bound (or the first infeasible gamma found by
// halving), the upper end 1.01 ||T_zw|| of the LQ (gamma = inf) gain, or gamma_max when given
// (status infeasible at once if gamma_max fails). Assumptions: (A, B2) stabilizable, D12 full
// column rank, [A - jwI, B2; C1, D12] without zeros on the imaginary axis.
StateFeedbackResult hinf_state_feedback(const StateFeedbackPlant& plant,
                                        const HinfSynthesisOptions& options = {});

// The feasibility test of hinf_state_feedback at one gamma (no bisection); K and X are set
// when feasible.
GammaTest hinf_state_feedback_test(const StateFeedbackPlant& plant, double gamma,
                                   const solvers::RiccatiOptions& riccati_options, Matrix* K,
                                   Matrix* X, solvers::RiccatiResult* riccati = nullptr);

// Output feedback (DGKF), implemented in hinf_output_feedback.cpp. plant: inputs [w; u] with
// the last ncon inputs u, outputs [z; y] with the last nmeas outputs y; continuous or
// discrete.
struct OutputFeedbackResult {
  HinfSynthesisStatus status = HinfSynthesisStatus::invalid_input;
  std::string message;
  double gamma_opt = kNotComputed;
  double gamma = kNotComputed;
  StateSpace controller = StateSpace::gain(Matrix::Zero(0, 0));  // u = K y
  Matrix X, Y;                  // the two ARE solutions at gamma (normalized coordinates)
  double regularization = 0.0;  // eps used (0 = none)
  Index residualized_states = 0;  // controller states removed with E's null space (descriptor)
  double closed_loop_hinf = kNotComputed;
  double closed_loop_max_real_pole = kNotComputed;  // discrete: max |lambda| - 1
  std::vector<AssumptionCheck> assumptions;
  std::vector<GammaTest> log;

  bool ok() const { return status == HinfSynthesisStatus::ok; }
};

OutputFeedbackResult hinf_output_feedback(const StateSpace& plant, Index nmeas, Index ncon,
                                          const HinfSynthesisOptions& options = {});

}  // namespace kestrel::lti
