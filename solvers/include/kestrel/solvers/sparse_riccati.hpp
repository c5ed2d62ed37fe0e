// Large sparse continuous-time Riccati equations with a low-rank solution,
//
//   A'X E + E'X A - E'X B B'X E + C'C = 0,   X ~ Z Z',   K = B'X E,
//
// A, E sparse n x n (E nonsingular), B n x m and C p x n dense with m, p << n.
//
// RADI (Benner, Bujanovic, Kuerschner, Saak 2018, Numer. Math. 138:301, Algorithm 2 with E):
// from X_0 = 0 with residual R_0 R_0' = C'C, each step with a shift sigma (Re < 0) solves
// (A_k' + sigma E') V = R_k by one sparse LU (KLU) and Sherman-Morrison-Woodbury for the
// low-rank closed loop A_k = A - B K_k, and updates X, the residual factor R_k (n x p) and
// K_k = B'X_k E without forming X. The residual of X_k is exactly R_k R_k', so
// ||R_k'R_k||_F / ||C C'||_F is the stopping criterion at O(n p^2) per step. Complex shifts come
// in conjugate pairs; the pair's update is real and is stored in real arithmetic.
//
// Low-rank Newton-ADI (Benner-Li-Penzl 2008; inexact with exact line search: Benner,
// Heinkenschloss, Saak, Weichelt 2016, Appl. Numer. Math. 108:125; as M.E.S.S. mess_lrnm): Newton
// on the feedback K_k, each step the Lyapunov equation
//   A_k' X E + E' X A_k + W W' = 0,   A_k = A - B K_k,   W = [C', K_k'],
// by the low-rank ADI with residual factor (Benner-Kuerschner-Saak 2013/14: real arithmetic for
// conjugate pairs), same KLU + Sherman-Morrison-Woodbury solves as RADI. The Riccati residual of
// the new iterate is exactly L - dK'dK (L = W_adi W_adi' the ADI residual, dK = K_{k+1} - K_k),
// whose Frobenius norm costs O(n (p + 2m)^2): the stopping criterion. When it does not decrease,
// the exact line search minimizes ||R(X_k + lambda N_k)||_F over lambda in (0, 2] (a quartic in
// lambda, computed from the low-rank factors). Inexact: the ADI of step k stops at
// 0.1 min(1, res_k) res_k (superlinear forcing), and turns exact on insufficient decrease.
// Newton-ADI needs A - B K_0 stable (K_0 = options.initial_feedback, zero by default).
//
// Shifts (automatic): residual-Hamiltonian shifts (ibid., Sec. 4.5): project the Hamiltonian of
// the residual equation onto the span of the last blocks of Z and take the stable eigenvalue
// whose eigenvector weighs most in its lower half; projection shifts (Ritz values of the
// projected closed loop, Benner-Kuerschner-Saak 2014) as the alternative; heuristic: Penzl's
// min-max selection among those Ritz values. Newton-ADI's Lyapunov steps have no Hamiltonian
// shifts: there hamiltonian means projection; heuristic cycles a Penzl set (renewed when a pass
// does not halve the ADI residual) with one cached LU per shift.
#pragma once

#include <string>
#include <vector>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "kestrel/solvers/sparse_pencil.hpp"
#include "kestrel/solvers/status.hpp"

namespace kestrel::solvers {

struct SparseRiccatiProblem {
  SparseMatrix A;  // n x n
  SparseMatrix E;  // n x n nonsingular, or empty (0 x 0) for the identity
  Matrix B;        // n x m
  Matrix C;        // p x n
};

enum class SparseRiccatiMethod {
  radi,        // low-rank RADI
  newton_adi,  // low-rank Newton-ADI with exact line search
  dense,       // densify and call solve_care (O(n^3); small n only)
  automatic,   // dense below options.dense_crossover, radi from there on
};

enum class ShiftStrategy {
  hamiltonian,  // residual-Hamiltonian shifts, one (or one conjugate pair) per step
  projection,   // Ritz values of the closed loop projected on the last block, used in turn
  heuristic,    // Penzl's min-max selection among those Ritz values
};

std::string_view to_string(SparseRiccatiMethod method);
// "radi", "newton-adi", "dense", "auto"; throws InvalidInput otherwise.
SparseRiccatiMethod sparse_riccati_method_from_string(std::string_view name);
std::string_view to_string(ShiftStrategy strategy);
ShiftStrategy shift_strategy_from_string(std::string_view name);

// Measured (benchmarks/sparse_benchmark.cpp, docs/architecture.md "Sparse path"): RADI was
// faster than the dense solve_care at every size measured, n >= 100 (heat n = 100: 1.0 ms vs
// 36 ms; rail_371: 0.4 s vs 2.2 s CPU). Below 100 the dense solver costs under 40 ms and needs
// no shifts, so auto keeps it there.
inline constexpr Index kDefaultDenseCrossover = 100;

struct SparseRiccatiOptions {
  SparseRiccatiMethod method = SparseRiccatiMethod::automatic;
  ShiftStrategy shifts = ShiftStrategy::hamiltonian;
  double tolerance = 1e-10;  // on the normalized residual ||Res||_F / ||C'C||_F
  int max_iterations = 500;  // RADI steps; Newton-ADI: ADI steps per Newton step (pairs: two)
  Index dense_crossover = kDefaultDenseCrossover;
  // Blocks of Z spanning the Hamiltonian-shift projection space.
  int shift_blocks = 2;
  // Also compute the residual of Z Z' from scratch (QR of [A'Z, E'Z, C'], O(n r^2)), an
  // independent check on the recurrence; stored in verified_residual.
  bool verify_residual = false;
  bool keep_factor = true;  // store Z (n x rank); K is always returned
  // Closed-loop check max Re lambda(A - B K, E) < 0 by dense QZ (LAPACK dggev, O(n^3)) up to
  // this size; above it by shift-invert Arnoldi (ARPACK dnaupd) on (A - B K)^-1 E with the KLU
  // factorization of A and Sherman-Morrison-Woodbury for B K: the closed_loop_eigenvalues
  // eigenvalues nearest 0, which are the rightmost ones for the FE models this path is for
  // (real spectra, as rail) but need not be in general (see closed_loop_method).
  Index stability_check_max_n = 1000;
  int closed_loop_eigenvalues = 6;
  bool check_closed_loop = true;  // false: closed_loop_margin NaN (skipped)
  // Newton-ADI: at most this many Newton steps; K_0 (m x n, empty for zero) with A - B K_0
  // stable; inexact ADI solves (see above) or all to 0.1 tolerance.
  int max_newton_steps = 30;
  Matrix initial_feedback;
  bool inexact_newton = true;
  int heuristic_shifts = 10;  // shifts per heuristic selection (pairs count two)
};

struct SparseRiccatiResult {
  Status status = Status::invalid_input;
  std::string message;  // names the violated condition when status != ok
  Matrix Z;             // n x rank, X = Z Z' (empty unless options.keep_factor)
  Matrix K;             // m x n feedback B'X E, accumulated without forming X
  // Normalized residual ||A'XE + E'XA - E'XBB'XE + C'C||_F / ||C'C||_F of the returned
  // solution: the RADI recurrence's ||R'R||_F, Newton-ADI's ||L - dK'dK||_F (dense method:
  // computed from X).
  double relative_residual = 0.0;
  // The same residual recomputed from Z (NaN unless options.verify_residual).
  double verified_residual = 0.0;
  // -max Re lambda(A - B K, E): positive means stabilizing (as RiccatiResult). NaN when
  // (options.check_closed_loop) or not computable (closed_loop_method says why); a value <= 0 makes
  // the status no_stabilizing_solution.
  double closed_loop_margin = 0.0;
  // "qz" (all eigenvalues, dense), "arnoldi(k nearest 0)", or why there is no margin.
  std::string closed_loop_method;
  // RADI: after each real shift or conjugate pair; Newton-ADI: after each Newton step.
  std::vector<double> residual_history;
  std::vector<Complex> shifts;     // the shifts used, in order (Newton-ADI: all ADI steps)
  Index rank = 0;                  // columns of Z
  std::string method;              // "radi", "newton-adi" or "dense(...)" (the path taken)
  int iterations = 0;              // RADI or ADI steps (= shifts.size())
  int newton_steps = 0;            // Newton-ADI: outer steps
  std::vector<double> step_sizes;  // Newton-ADI: lambda of each Newton step (1: no line search)
  double seconds = 0.0;

  bool ok() const { return status == Status::ok; }
};

// Validates sizes, finiteness, and that E is nonsingular (one KLU factorization): invalid
// input returns status invalid_input with the message naming the argument (never throws).
// RADI starts from X_0 = 0 and needs no stabilizing initial feedback when A - sigma E is
// nonsingular for the shifts used; it converges to the stabilizing solution when (E^-1 A, B)
// is stabilizable and (C, E^-1 A) detectable with A stable (the rail models).
SparseRiccatiResult solve_sparse_care(const SparseRiccatiProblem& problem,
                                      const SparseRiccatiOptions& options = {});

// ||A'ZZ'E + E'ZZ'A - E'ZZ'BB'ZZ'E + C'C||_F / ||C'C||_F computed from Z alone, without
// forming an n x n matrix: thin QR of U = [A'Z, E'Z, C'], then the small core R M R'.
double low_rank_care_residual(const SparseRiccatiProblem& problem, const Matrix& Z);

}  // namespace kestrel::solvers
