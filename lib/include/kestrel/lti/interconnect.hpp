// Model algebra on StateSpace: series, parallel, feedback, concatenation,
// linear fractional transformations (LFTs), inverse, dual, state-coordinate
// changes, diagonal balancing, and channel selection.
//
// Conventions shared by every function here:
//  - Both operands must have the same sample time (a static gain built with
//    StateSpace::gain(D, Ts) carries its Ts too); otherwise InvalidInput.
//  - Dimension mismatches throw InvalidInput naming the operation and both sizes.
//  - The state of a combined model is the stacked state [x1; x2] of the
//    operands, in argument order; no states are removed (no minimal realization).
//  - Static gains (n = 0) work everywhere.
//  - Names: a combined model keeps the names of the operand that defines the
//    signal. Concatenated name lists that are both the defaults (u1.., y1..)
//    are renumbered (u1..u(m1+m2)); otherwise they are concatenated as given.
//  - Algebraic loops (feedback, LFTs) must be well posed: the loop matrix
//    L = I - D1 D2 must satisfy 1 / (||L^-1||_1 (1 + ||D1 D2||_1)) >=
//    kWellPosedRcond (the relative change of D1 D2 that makes L singular;
//    1-norm estimate), else InvalidInput "ill-posed algebraic loop: ...".
//    inverse() and similarity_transform() use the plain rcond of D and T.
#pragma once

#include <string>
#include <vector>

#include "kestrel/lti/state_space.hpp"

namespace kestrel::lti {

// Threshold on the loop rcond above (and rcond(D), rcond(T)). Below it the
// closed-loop matrices would carry fewer than ~4 correct digits of 16, so the
// interconnection is treated as singular rather than silently returning noise.
inline constexpr double kWellPosedRcond = 1e-12;

// Well-posedness of an algebraic loop with the square gain G: the relative change of G that
// makes I - G singular, 1 / (||(I - G)^-1||_1 (1 + ||G||_1)) (1-norm estimate of the inverse),
// 0 when I - G is exactly singular, 1 for an empty G. Well posed when >= kWellPosedRcond.
double loop_rcond(const Matrix& loop_gain);

// Series connection u -> g1 -> g2 -> y, i.e. the product g2 * g1 (H = H2 H1).
// g1: m1 inputs, p1 outputs; g2 must have m2 = p1 inputs. Result: m1 inputs
// (names of g1), p2 outputs (names of g2), state [x1; x2]:
//   A = [A1 0; B2 C1 A2], B = [B1; B2 D1], C = [D2 C1, C2], D = D2 D1.
StateSpace series(const StateSpace& g1, const StateSpace& g2);

// MATLAB meaning: g2 * g1 = series(g1, g2), H(s) = H2(s) H1(s).
StateSpace operator*(const StateSpace& g2, const StateSpace& g1);

// Parallel connection y = g1 u + g2 u (H = H1 + H2). Both p x m; names of g1.
//   A = diag(A1, A2), B = [B1; B2], C = [C1, C2], D = D1 + D2.
StateSpace parallel(const StateSpace& g1, const StateSpace& g2);
StateSpace operator+(const StateSpace& g1, const StateSpace& g2);
// g1 - g2 = parallel(g1, -g2).
StateSpace operator-(const StateSpace& g1, const StateSpace& g2);
// -g: C -> -C, D -> -D.
StateSpace operator-(const StateSpace& g);

// Feedback loop y = g u, u = r + sign * k y (sign = -1: negative feedback).
// g: m inputs, p outputs; k: p inputs, m outputs. Result r -> y, m inputs and
// p outputs (names of g), state [xg; xk], transfer H = G (I - sign K G)^-1.
// Well posed iff I - sign Dg Dk is invertible (rcond >= kWellPosedRcond).
// Throws InvalidInput for sign not in {-1, +1}.
StateSpace feedback(const StateSpace& g, const StateSpace& k, int sign = -1);

// Block-diagonal append: inputs [u1; u2], outputs [y1; y2], H = diag(H1, H2).
StateSpace append(const StateSpace& g1, const StateSpace& g2);

// Horizontal concatenation [g1, g2]: inputs [u1; u2], shared outputs
// (p1 = p2, names of g1), y = H1 u1 + H2 u2.
StateSpace horzcat(const StateSpace& g1, const StateSpace& g2);

// Vertical concatenation [g1; g2]: shared inputs (m1 = m2, names of g1),
// outputs [y1; y2].
StateSpace vertcat(const StateSpace& g1, const StateSpace& g2);

// Lower LFT F_l(P, K) = P11 + P12 K (I - P22 K)^-1 P21.
// P has inputs [w; u] (u = the last ncon inputs) and outputs [z; y]
// (y = the last nmeas outputs); K maps y (nmeas inputs) to u (ncon outputs).
// Result w -> z with P's names, state [xP; xK]. Well posed iff I - D22 DK is
// invertible.
StateSpace lft_lower(const StateSpace& P, const StateSpace& K, Index nmeas, Index ncon);

// Upper LFT F_u(P, Delta) = P22 + P21 Delta (I - P11 Delta)^-1 P12.
// P has inputs [w_delta; w] (w_delta = the first nw_delta inputs) and outputs
// [z_delta; z] (z_delta = the first nz_delta outputs); Delta maps z_delta
// (nz_delta inputs) to w_delta (nw_delta outputs). Result w -> z with P's
// names, state [xP; xDelta]. Well posed iff I - D11 DDelta is invertible.
StateSpace lft_upper(const StateSpace& P, const StateSpace& Delta, Index nz_delta, Index nw_delta);

// Inverse system y -> u of a square g with invertible D (rcond(D) >=
// kWellPosedRcond, else InvalidInput): H_inv = H^-1,
//   A - B D^-1 C, B D^-1, -D^-1 C, D^-1. Inputs and output names swap.
StateSpace inverse(const StateSpace& g);

// Dual (transpose) system: A', C', B', D', so H_t(s) = H(s)^T. Names swap.
StateSpace transpose(const StateSpace& g);

// State-coordinate change x = T z (T: n x n invertible, rcond(T) >=
// kWellPosedRcond): A -> T^-1 A T, B -> T^-1 B, C -> C T, D unchanged.
// The transfer function is invariant.
StateSpace similarity_transform(const StateSpace& g, const Matrix& T);

// Diagonal state scaling from balance().
struct BalanceResult {
  StateSpace system;         // T^-1 A T, T^-1 B, C T, D with T = diag(scaling)
  Vector scaling;            // n entries, each a power of 2; x = diag(scaling) z
  double norm_before = 0.0;  // sum of 1-norms of the off-diagonal rows and
  double norm_after = 0.0;   // columns of [A B; C 0] (see balance)
  int sweeps = 0;            // passes over the states until no scaling changed
};

// Diagonal similarity balancing of the system matrix S = [A B; C 0] over the
// states only (inputs and outputs keep their units). For each state i the
// off-diagonal 1-norms c_i = ||[A; C](:, i)|| and r_i = ||[A B](i, :)|| (A_ii
// excluded) are equalized by a power-of-2 factor whenever that lowers c_i + r_i
// by at least 5%: the Parlett-Reinsch (1969) / Osborne (1960) iteration used by
// LAPACK dgebal, extended with the B rows and C columns. Powers of 2 make the
// scaling exact in floating point, so H(s) is unchanged to rounding.
BalanceResult balance(const StateSpace& g);

// Subsystem with the given outputs and inputs (0-based indices, in that order,
// repeats allowed); all states are kept. Out-of-range indices throw InvalidInput.
StateSpace select(const StateSpace& g, const std::vector<Index>& output_indices,
                  const std::vector<Index>& input_indices);

// Same, by signal name (a separate name so that select(g, {0}, {0}) is not
// ambiguous). Unknown names, and names that occur more than once in the model
// (ambiguous), throw InvalidInput.
StateSpace select_by_name(const StateSpace& g, const std::vector<std::string>& output_names,
                          const std::vector<std::string>& input_names);

}  // namespace kestrel::lti
