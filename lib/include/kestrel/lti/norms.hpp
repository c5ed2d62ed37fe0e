// System norms of a StateSpace model.
#pragma once

#include <string>

#include "kestrel/lti/state_space.hpp"
#include "kestrel/solvers/status.hpp"

namespace kestrel::lti {

struct NormResult {
  double value = 0.0;
  solvers::Status status = solvers::Status::ok;
  std::string message;             // why the value is what it is (e.g. "infinite: D != 0 ...")
  double relative_residual = 0.0;  // of the Gramian factor's Lyapunov equation; 0 if none
  double seconds = 0.0;
  bool ok() const { return status == solvers::Status::ok; }
};

// Largest Lyapunov relative residual (see solvers::LyapunovFactorResult) accepted for an H2
// norm: a backward-stable Hammarling solve gives ~n eps; above sqrt(eps) half the digits of
// the Gramian factor may be gone, and a NaN residual never passes.
inline constexpr double kH2MaxRelativeResidual = 1.5e-8;

// H2 norm.
//   continuous: ||G||_2^2 = 1/(2 pi) int trace(G(jw)^H G(jw)) dw = trace(C Wc C'), finite
//               only for D = 0: D != 0 gives +inf with Status::ok and the reason;
//   discrete:   ||G||_2^2 = 1/(2 pi) int_-pi^pi trace(G^H G) dtheta = trace(C Wc C' + D D')
//               (the impulse response's energy; no Ts factor, as MATLAB's norm(sys, 2)).
// Computed as ||Rc C'||_F^2 (+ ||D||_F^2) from the Hammarling factor Wc = Rc' Rc, so the
// square is a sum of squares. An unstable A gives +inf with Status::unstable naming the pole.
// A static gain: ||D||_F (discrete); 0 (continuous, D = 0) or +inf (D != 0).
// Scale-safe: the Lyapunov equation is solved for the system with A / 4^k (continuous time
// scaling, ||G||_2 -> 2^k ||G||_2), B and C divided by powers of 2 to unit entries, and the
// states balanced (interconnect.hpp), and the factors are put back in a wider exponent range;
// relative_residual is that scaled equation's. A Lyapunov residual above
// kH2MaxRelativeResidual (or NaN) gives Status::ill_conditioned and value NaN. A norm outside
// the normal double range (e.g. A = -1e308, B = C = 1e308: ||G||_2 = 1e462 / sqrt(2)) throws
// InvalidInput naming the value and the limit, like any result the type cannot hold.
NormResult h2_norm(const StateSpace& sys);

}  // namespace kestrel::lti
