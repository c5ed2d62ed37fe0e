// Algebraic Riccati equations, dense, behind one interface; every result carries its
// certificate (residual, condition estimate, forward-error bound, closed-loop margin).
//
// CARE:  0 = Q + A'X E + E'X A - (E'X B + S) R^-1 (B'X E + S')         (E = I if empty)
//   G form (problem.G non-empty): 0 = Q + A'X E + E'X A - E'X G X E
// DARE:  0 = A'X A - E'X E - (A'X B + S)(R + B'X B)^-1 (B'X A + S') + Q
//
// The stabilizing solution is returned: Ac = A - B K Hurwitz (CARE) or Schur (DARE), with
// K = R^-1 (B'X E + S') (CARE) or (R + B'X B)^-1 (B'X A + S') (DARE). R may be indefinite
// (H-inf equations, e.g. R = diag(-gamma^2 I, I)); only the generalized Schur backend never
// inverts R.
#pragma once

#include <string>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "kestrel/solvers/status.hpp"

namespace kestrel::solvers {

enum class RiccatiMethod {
  schur,              // Laub: ordered real Schur of the Hamiltonian / symplectic matrix
  generalized_schur,  // Arnold-Laub: QZ + reordering on the (2n+m) extended pencil
  newton,             // Newton-Kleinman with exact line search (Benner-Byers 1998)
  sign,               // matrix sign function with determinantal scaling (CARE only)
  sda,                // structure-preserving doubling (Chu-Fan-Lin 2005)
  automatic,          // fastest path meeting the accuracy target, falling back to generalized_schur
};

std::string_view to_string(RiccatiMethod method);
// Parses "schur", "gschur", "newton", "sign", "sda", "auto"; throws InvalidInput otherwise.
RiccatiMethod riccati_method_from_string(std::string_view name);

// One problem type for CARE and DARE. Empty S means 0; empty E means I; a non-empty G
// selects the G form (B, R, S must then be empty; CARE only).
struct RiccatiProblem {
  Matrix A;  // n x n
  Matrix B;  // n x m
  Matrix Q;  // n x n symmetric
  Matrix R;  // m x m symmetric, nonsingular (need not be definite)
  Matrix S;  // n x m cross term, or empty
  Matrix E;  // n x n nonsingular descriptor matrix, or empty
  Matrix G;  // n x n symmetric, or empty
};

struct RiccatiOptions {
  RiccatiMethod method = RiccatiMethod::automatic;
  bool refine = false;             // one or more Newton steps on the backend's X
  double target_residual = 1e-14;  // relative residual that `automatic` aims for
  int max_iterations = 100;        // Newton / sign / SDA
  Matrix initial_gain;             // Newton: stabilizing K0 (m x n); empty: none given
  bool estimate_condition = true;  // rcond and forward_error_bound (costs Lyapunov solves)
};

struct RiccatiResult {
  Status status = Status::invalid_input;
  std::string message;  // names the violated condition when status != ok
  Matrix X;             // n x n symmetric stabilizing solution
  Matrix K;             // m x n gain (empty in the G form)
  // ||Res(X)||_F / (||Q||_F + 2 ||A||_F ||X||_F + ||X||_F^2 ||G||_F), G = B R^-1 B' (CARE)
  // (with E: 2 ||A||_F ||E||_F ||X||_F; when rcond(R) < 1e-12 the last term is the norm of
  // the quadratic term itself). DARE: ||Res||_F / (||Q||_F + ||A'XA||_F + ||E'XE||_F +
  // ||(A'XB + S) K||_F), the sum of the norms of its terms.
  // When the problem was balanced (see `balanced`), the norms are those of the balanced
  // equation, in which X's entries are of comparable size.
  double relative_residual = 0.0;
  // max_ij |Res_ij| / max(T_ij, sqrt(T_ii T_jj)), T_ij the sum of the magnitudes of the terms
  // that make up Res_ij (the second: the max-norm residual in the coordinates where each
  // state's own terms are of unit size, so that entries of X that vanish in exact arithmetic
  // are judged by their row's and column's scale, not by their own rounding):
  // CARE |Q| + |A'||XE| + |XE|'|A| + |F|'|K| (F = B'XE + S' formed as |B|'|XE| + |S|';
  // G form |XE|'|G||XE|), DARE |Q| + |A'||X||A| + |E'||X||E| + |F|'|K| (0/0 counts as 0).
  // Invariant under any diagonal scaling of the states, so a badly scaled X cannot hide an
  // O(1) residual in its small entries behind the norm of its large ones, as the normwise
  // residual can (X with entries 1e10 beside 1e-5).
  double componentwise_residual = 0.0;
  // Reciprocal condition estimate (Byers 1985 / Sun 1998) for the equivalent equation in
  // E'XE, S eliminated: 1 / (3 ||L||_1) for the joint perturbation operator L, estimated by
  // the 1-norm estimator with about five Lyapunov solves; within [1/3, 3] of the reciprocal
  // of Byers' sum of three norms. NaN when not estimated (options.estimate_condition off,
  // rcond(R) < 1e-12, or X not stabilizing).
  double rcond = 0.0;
  // First-order estimate of ||X - X*||_F / ||X||_F: the Newton correction
  // ||Omega^-1(Res)||_F / ||X||_F plus the rounding floor eps / rcond or (CARE) where smaller
  // the componentwise floor of SLICOT SB02QD's FERR, which is invariant under diagonal
  // scaling (NaN with rcond). Status ill_conditioned when it is >= 1.
  double forward_error_bound = 0.0;
  // First-order estimate of max_i ||K_i - K*_i|| / ||K_i|| over the rows of K (each row
  // drives one input): the gain change of the Newton correction, row by row, plus the
  // rounding floor of forward_error_bound. A normwise bound on X is dominated by X's largest
  // entries and can be small while a row of K that they do not touch is wrong. NaN with
  // rcond, and in the G form. Status ill_conditioned when it is >= 1.
  double gain_error_bound = 0.0;
  // CARE: -max Re lambda(Ac); DARE: 1 - max |lambda(Ac)|. Positive means stabilizing.
  double closed_loop_margin = 0.0;
  double symmetry_defect = 0.0;  // ||X - X'||_F / ||X||_F before symmetrization
  // Solved in the coordinates x = D x_s of a symplectic diagonal balancing D (powers of 2:
  // exact) because the data span more than 2^4 between states; X and K are returned in the
  // original coordinates, the residual, rcond and bound are those of the balanced equation.
  bool balanced = false;
  Vector balancing;  // the diagonal of that D (x = D x_s); empty when not balanced
  // The path taken: the backend ("schur", "gschur", ...), "+newton" when a refinement
  // improved it, "->gschur" when automatic fell back.
  std::string method;
  int iterations = 0;
  double seconds = 0.0;

  bool ok() const { return status == Status::ok; }
};

// Backends other than generalized_schur work on B R^-1 B' and need rcond(R) >= 1e-12
// (else status invalid_input suggesting gschur); newton needs options.initial_gain unless
// A - B R^-1 S' is already stable; sign is CARE only.
// Validates sizes, symmetry of Q, R (and G), finiteness; invalid input returns
// status invalid_input with the message naming the argument (never throws).
RiccatiResult solve_care(const RiccatiProblem& problem, const RiccatiOptions& options = {});
RiccatiResult solve_dare(const RiccatiProblem& problem, const RiccatiOptions& options = {});

}  // namespace kestrel::solvers
