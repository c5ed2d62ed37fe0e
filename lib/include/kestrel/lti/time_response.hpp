// Time response of a StateSpace model on a uniform time grid: lsim for a
// sampled input, step and impulse for every input channel.
//
// Continuous systems are propagated exactly for a zero-order-hold (piecewise
// constant) input: with dt the grid spacing,
//   exp([A B; 0 0] dt) = [Phi Gamma; 0 I],  x[k+1] = Phi x[k] + Gamma u[k],
// which is the exact solution of x' = A x + B u when u is constant on each
// [t_k, t_k+1) (Van Loan 1978). Discrete systems run their difference equation;
// the grid spacing must then equal the sample time.
#pragma once

#include <vector>

#include "kestrel/lti/state_space.hpp"

namespace kestrel::lti {

// Relative tolerance on the grid: every spacing t[k+1] - t[k] must be within
// kTimeGridTolerance * dt of the mean spacing dt, and for discrete systems dt
// must be within kTimeGridTolerance * Ts of Ts. Loose enough for linspace-built
// grids with t up to ~1e9 dt, tight enough to reject genuinely non-uniform ones.
inline constexpr double kTimeGridTolerance = 1e-6;

// One simulated trajectory, sampled at t.
struct TimeResponse {
  Vector t;  // nt sample times
  Matrix y;  // nt x p outputs, y.row(k) = y(t[k])
  Matrix x;  // nt x n states, x.row(k) = x(t[k])
};

// Simulates sys from x(t[0]) = x0 for the input u (nt x m, u.row(k) = u(t[k]),
// held constant on [t[k], t[k+1])):
//   y[k] = C x[k] + D u[k],  x[k+1] = Phi x[k] + Gamma u[k].
// t: nt >= 1 finite, strictly increasing and uniform (kTimeGridTolerance);
// x0: n entries, or empty for x0 = 0. Throws InvalidInput on a bad grid, wrong
// sizes of u or x0, NaN/Inf, (discrete) a spacing that is not Ts, a step over which
// e^{A dt} overflows, and a response that overflows a double (an unstable model run long
// enough): it never returns a non-finite sample. Phi and Gamma come from hold_integrals
// (discretization.hpp), accurate for stiff poles (|lambda| dt up to ~1e308).
TimeResponse lsim(const StateSpace& sys, const Matrix& u, const Vector& t,
                  const Vector& x0 = Vector());

// Unit step response for each input channel j = 0..m-1 (element j of the
// result): u = e_j for t >= 0, x(0) = 0. t must start at 0 (same grid rules as
// lsim). Continuous: y(t) = C A^-1 (e^{At} - I) B e_j + D e_j (computed by the
// ZOH recursion, which is exact for a step). Overflow is rejected as in lsim.
std::vector<TimeResponse> step(const StateSpace& sys, const Vector& t);

// Impulse response for each input channel j (element j of the result); t must
// start at 0.
// Continuous: response to a Dirac impulse at t = 0, x(t) = e^{At} B e_j,
// y(t) = C e^{At} B e_j. The D delta(t) term cannot be sampled and is omitted.
// Discrete: response to the unit pulse u[0] = e_j, u[k > 0] = 0:
// y[0] = D e_j, y[k] = C A^{k-1} B e_j, x[0] = 0.
std::vector<TimeResponse> impulse(const StateSpace& sys, const Vector& t);

}  // namespace kestrel::lti
