// Conversion between continuous- and discrete-time models.
//
// A model outside a method's domain (Tustin with a pole at s = 2/Ts, d2c ZOH
// with an eigenvalue of A on the closed negative real axis, d2c Tustin with an
// eigenvalue at -1) has no result: it is rejected as InvalidInput naming the
// eigenvalue, like any other argument outside the domain of the function.
#pragma once

#include <string_view>

#include "kestrel/lti/state_space.hpp"

namespace kestrel::lti {

enum class DiscretizationMethod {
  kZoh,     // zero-order hold (step invariant)
  kFoh,     // first-order (triangle) hold, c2d only
  kTustin,  // bilinear transform s = k (z - 1) / (z + 1), optionally prewarped
};

// The exact one-step maps of x' = A x + B u over a step t > 0 for held inputs:
//   Phi    = e^{A t},
//   Gamma0 = phi1(A t) B t = int_0^t e^{A s} ds B           (input held constant: ZOH),
//   Gamma1 = phi2(A t) B t = int_0^t e^{A s} (t - s)/t ds B  (the ramp part: FOH),
// with phi1(X) = sum_k X^k / (k+1)!, phi2(X) = sum_k X^k / (k+2)!, so that
// exp([X Y 0; 0 0 I; 0 0 0]) = [phi0(X) phi1(X) Y phi2(X) Y; 0 I I; 0 0 I] (Van Loan 1978).
//
// Scaling and squaring on the phi functions themselves: X = A t is scaled by 2^-s to
// ||X||_1 <= 1/2 (without forming A t, which may overflow), Pade on the augmented matrix,
// then s doublings phi0(2X) = phi0^2, phi1(2X) = (phi0 phi1 + phi1)/2,
// phi2(2X) = (phi1^2 + 2 phi2)/4 (Skaflestad & Wright 2009). Squaring the augmented matrix
// instead would square its identity block's rounding error 2^s times: with a stiff pole
// (|lambda| t = 1e15) that loses every digit of Gamma0. Beyond 8 doublings (||A t||_1 > 128)
// the doublings run on the triangular factor of the complex Schur form with the diagonal
// reset from scalar phi functions each time (Al-Mohy & Higham 2009), so that slow modes
// beside a stiff one keep their digits; that costs a complex Schur form (~5x the dense path).
struct HoldIntegrals {
  Matrix Phi;     // n x n, e^{A t}
  Matrix Phi1;    // n x n, phi1(A t); empty unless with_ramp
  Matrix Gamma0;  // n x m
  Matrix Gamma1;  // n x m; empty unless asked for
};

// Throws InvalidInput naming `what` (the step's name in the caller, e.g. "c2d: Ts") for t <= 0
// or non-finite, and when a result overflows a double (e^{A t} of an unstable A over a long
// step), with the step and the largest Re lambda(A).
HoldIntegrals hold_integrals(const Matrix& A, const Matrix& B, double t, bool with_ramp,
                             std::string_view what);

struct DiscretizationOptions {
  // Tustin only: frequency w (rad/s, 0 < w < pi/Ts) where the discrete and
  // continuous frequency responses coincide; k = w / tan(w Ts / 2). 0 = none, k = 2/Ts.
  double prewarp_frequency = 0.0;
};

// Discretizes the continuous sys (n states, m inputs, p outputs) with sample time Ts > 0.
//  zoh:    expm([A B; 0 0] Ts) = [Ad Bd; 0 I],  Cd = C, Dd = D.
//  foh:    expm([A B 0; 0 0 I/Ts; 0 0 0] Ts) = [Phi G1 G2; 0 I I; 0 0 I];
//          Ad = Phi, Bd = G1 + Phi G2 - G2, Cd = C, Dd = D + C G2
//          (state x - G2 u[k]; the triangle-hold equivalent of Franklin, Powell & Workman,
//          Digital Control of Dynamic Systems). Bd is formed as phi1(A Ts) G1, the same
//          matrix (I + X phi2(X) = phi1(X)) without the cancellation G1 - G2 ~ 1/|lambda Ts|
//          that the sum suffers for stiff poles.
//  tustin: with h = 2/k and M = I - (h/2) A:  Ad = M^-1 (I + (h/2) A),
//          Bd = sqrt(h) M^-1 B, Cd = sqrt(h) C M^-1, Dd = D + (h/2) C M^-1 B.
// Returns a discrete model with the same signal names. Static gains map to static gains.
// zoh and foh use hold_integrals (accurate for stiff poles up to |lambda| Ts ~ 1e308).
// Throws InvalidInput for a discrete sys, Ts <= 0 or non-finite, a prewarp frequency out of
// range or given for another method, (tustin) sigma_min(M) <= 10 n eps ||M||_F, and a result
// that does not fit in a double (e.g. e^{A Ts} overflows; the message says which matrix).
StateSpace c2d(const StateSpace& sys, double Ts,
               DiscretizationMethod method = DiscretizationMethod::kZoh,
               const DiscretizationOptions& options = {});

// Inverse of c2d for a discrete sys with sample time Ts.
//  zoh:    [A B; 0 0] Ts = logm([Ad Bd; 0 I]) (principal logarithm). Needs every
//          eigenvalue of Ad off the closed negative real axis: zero, or real negative
//          with |Im| <= sqrt(eps) |lambda|, is rejected.
//  tustin: with N = I + Ad: A = k N^-1 (Ad - I), B = (2/sqrt(h)) N^-1 Bd,
//          C = (2/sqrt(h)) Cd N^-1, D = Dd - Cd N^-1 Bd; rejects
//          sigma_min(N) <= 10 n eps ||N||_F (an eigenvalue of Ad at -1).
// foh is not invertible this way and is rejected. A result that overflows a double (e.g.
// log(Ad) / Ts for a tiny Ts) is rejected as InvalidInput naming the matrix.
StateSpace d2c(const StateSpace& sys, DiscretizationMethod method = DiscretizationMethod::kZoh,
               const DiscretizationOptions& options = {});

}  // namespace kestrel::lti
