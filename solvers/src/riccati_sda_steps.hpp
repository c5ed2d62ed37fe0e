// Private to kestrel_solvers: the kinds of doubling step that riccati_sda.cpp iterates, each
// in two halves, H first (the step that converges skips its A, G half): G and H dense, A of
// low rank late in the iteration (G and H dense), G factored, G and H factored. The formulas
// are in riccati_sda_steps.cpp.
#pragma once

#include "dense_kernels.hpp"
#include "riccati_sda_start.hpp"

namespace kestrel::solvers::detail {

// What the H half of a step leaves for its A, G half, and buffers kept across steps: each
// fresh n x n temporary costs its page faults again (about a quarter of a step at n = 400 on
// the machines measured).
// Dense: WAG = [A G] and then W^-1 [A G]: one dgetrs with 2n right-hand sides is about 30 %
// faster than two with n, and A W^-1 [A G] is one product; a step expected to be the last
// solves for W^-1 A only. Factored: C^-1 S, C^-1 S Z' and, with H factored, the new H as
// FH MH FH' before recompression.
// Low-rank A: G R' and (Q' H W^-1 Q) R, kept for the next W, which a step with A = Q R
// updates by its rank-r changes rather than forming it again.
struct StepBuffers {
  Matrix W, WAG, AWAG, T, Hnew;
  DenseLU w_lu;
  bool solved_g = false;   // WAG holds W^-1 G too
  bool w_updated = false;  // W already holds I + G H for the current G and H
  Matrix CS, CSZ, FH, MH;
  Matrix GR, CR;
};

// G goes dense once its rank passes n / 4, where factored steps stop paying off; H likewise,
// and H also goes dense with G (a dense step needs both dense).
void densify_when_full(Doubling& s);

// H half with G and H dense: W = I + G H, W^-1 A (and W^-1 G when with_g), and
// Hnew = H + A' H W^-1 A (s.H keeps the old H).
bool dense_h_half(Doubling& s, StepBuffers& b, bool with_g, double& rcond);

// A, G half with G dense: A <- A W^-1 A, G <- G + A W^-1 G A'.
void dense_ag_half(Doubling& s, StepBuffers& b);

// H half with A = Q R (G, H dense): W^-1 Q (and W^-1 G R' when with_g) into b.WAG, and
// Hnew = H + R' (Q' H W^-1 Q) R.
bool low_rank_a_h_half(Doubling& s, StepBuffers& b, bool with_g, double& rcond);

// A, G half with A = Q R: G <- G + Q (R W^-1 G R') Q', R <- (R W^-1 Q) R, then R cut to
// its numerical rank (Q <- Q Z, R <- Z'R) where it has fallen.
void low_rank_a_ag_half(Doubling& s, StepBuffers& b, double tol);

// A = Q R when the sketch finds A of numerical rank below n / 3: a step with the factors
// then costs W, its LU and at most about as much again (a dense step: five times W).
// Returns the number of steps to wait before looking again: the doubling about squares A,
// so the share rho of the sketch's last direction goes to rho^2, rho^4, ...; the next look
// is due when that reaches the tolerance (CAREX 3.2 keeps A at full rank, rho = 1e-2: every
// third step).
int factor_a_when_low_rank(Doubling& s, double tol);

// H half with G = U S U' and H dense: Hnew = H + A'H A - Z C^-1 S Z' (Z = A'HU).
bool g_factored_h_half(Doubling& s, StepBuffers& b, double& rcond);

// H half with G = U S U' and H = V T V': the new H as FH MH FH' and its relative change
// (the formulas are in riccati_sda_steps.cpp).
bool factored_h_half(Doubling& s, StepBuffers& b, double& rcond, double& change);

// A, G half with G factored: A <- A A - (A U) C^-1 S Z', G <- [U, AU] diag(S, C^-1 S)
// [U, AU]', and with H factored the new H from FH MH FH'; each recompressed against the
// other. Whatever goes dense here leaves its factor; H goes dense with G, and a dense H
// is left in b.Hnew as in the other steps.
void factored_ag_half(Doubling& s, StepBuffers& b);

}  // namespace kestrel::solvers::detail
