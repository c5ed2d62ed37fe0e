// X >= 0 for a stabilizing solution of an H-inf Riccati equation, decided against the rounding
// of the solve (shared by hinf_state_feedback and hinf_output_feedback; private to lib/).
#pragma once

#include "kestrel/solvers/riccati.hpp"

namespace kestrel::lti::detail {

struct PsdVerdict {
  bool holds = false;
  double lambda_min = 0.0;  // lambda_min(X)
  double relative = 0.0;    // lambda_min(X) / max(1, ||X||_2), the logged number
  double floor = 0.0;       // the rounding floor lambda_min was held against (0: not needed)
};

// X >= 0 when lambda_min(X) >= -kPsdTolerance ||X||_2 (1e-8, the cheap test), or else when
// lambda_min(X) >= -floor with the first-order rounding floor of the solve
//   floor = ||P||_2 (||Res(X)||_2 + 10 n eps T),   Ac' P + P Ac + I = 0,
// Ac = A - B K the closed loop of the solution (stable: the solver certified it),
// Res(X) = Q + A'X + XA - K'RK, T = ||Q||_2 + 2 ||A||_2 ||X||_2 + ||K'RK||_2 the size of its
// terms. Why: X - X* = Omega^-1(Res) to first order, Omega(Z) = Ac'Z + Z Ac, and for a
// symmetric E, ||Omega^-1(E)||_2 <= ||P||_2 ||E||_2 (the integral of e^{Ac't} E e^{Ac t});
// eps T is what evaluating Res (and the solve's own backward error) cannot resolve. So the
// floor is scaled by the data of the equation and its conditioning, not by ||X|| alone: a
// small X with a structural null space (a state that w does not excite, X ~ 1e-5) has
// lambda_min ~ -1e-13 from rounding and is >= 0; an X that is negative beyond what the
// rounding of its equation can produce is not.
PsdVerdict psd_check(const solvers::RiccatiProblem& problem, const solvers::RiccatiResult& solution);

}  // namespace kestrel::lti::detail
