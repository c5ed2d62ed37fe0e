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
// Shifts (automatic): residual-Hamiltonian shifts (ibid., Sec. 4.5): project the Hamiltonian of
// the residual equation onto the span of the last blocks of Z and take the stable eigenvalue
// whose eigenvector weighs most in its lower half; projection shifts (Ritz values of the
// projected closed loop, Benner-Kuerschner-Saak 2014) as the alternative.
#pragma once

#include <string>
#include <vector>

#include "kestrel/solvers/common.hpp"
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
  radi,       // low-rank RADI
  dense,      // densify and call solve_care (O(n^3); small n only)
  automatic,  // dense below options.dense_crossover, radi from there on
};

enum class ShiftStrategy {
  hamiltonian,  // residual-Hamiltonian shifts, one (or one conjugate pair) per step
  projection,   // Ritz values of the closed loop projected on the last block, used in turn
};

std::string_view to_string(SparseRiccatiMethod method);
// "radi", "dense", "auto"; throws InvalidInput otherwise.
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
  int max_iterations = 500;  // RADI steps (a conjugate pair counts as two)
  Index dense_crossover = kDefaultDenseCrossover;
  // Blocks of Z spanning the Hamiltonian-shift projection space.
  int shift_blocks = 2;
  // Also compute the residual of Z Z' from scratch (QR of [A'Z, E'Z, C'], O(n r^2)), an
  // independent check on the recurrence; stored in verified_residual.
  bool verify_residual = false;
  bool keep_factor = true;  // store Z (n x rank); K is always returned
  // Closed-loop check max Re lambda(A - B K, E) < 0 by dense QZ (LAPACK dggev, O(n^3)) up to
  // this size; above it closed_loop_margin is NaN (not checked).
  Index stability_check_max_n = 1000;
};

struct SparseRiccatiResult {
  Status status = Status::invalid_input;
  std::string message;  // names the violated condition when status != ok
  Matrix Z;             // n x rank, X = Z Z' (empty unless options.keep_factor)
  Matrix K;             // m x n feedback B'X E, accumulated without forming X
  // Normalized residual ||A'XE + E'XA - E'XBB'XE + C'C||_F / ||C'C||_F of the returned
  // solution: the RADI recurrence's ||R'R||_F (dense method: computed from X).
  double relative_residual = 0.0;
  // The same residual recomputed from Z (NaN unless options.verify_residual).
  double verified_residual = 0.0;
  // -max Re lambda(A - B K, E): positive means stabilizing (as RiccatiResult). NaN when n is
  // above options.stability_check_max_n; a value <= 0 makes the status no_stabilizing_solution.
  double closed_loop_margin = 0.0;
  std::vector<double> residual_history;  // after each real shift or conjugate pair
  std::vector<Complex> shifts;           // the shifts used, in order
  Index rank = 0;                        // columns of Z
  std::string method;                    // "radi" or "dense" (the path taken)
  int iterations = 0;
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
