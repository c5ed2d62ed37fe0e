// Lyapunov and Stein equations, dense, by Bartels-Stewart (1972), and their
// Cholesky factors by Hammarling (1982).
//
//                    standard form             transposed form
//   continuous:   A X + X A' + Q = 0          A' X + X A + Q = 0
//   discrete:     A X A' - X + Q = 0          A' X A - X + Q = 0
//
// The standard form gives controllability Gramians (Q = B B'), the transposed one
// observability Gramians (Q = C' C).
#pragma once

#include <string>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "kestrel/solvers/status.hpp"

namespace kestrel::solvers {

enum class LyapunovForm { standard, transposed };

struct LyapunovOptions {
  LyapunovForm form = LyapunovForm::standard;
  // 1-norm estimate of the inverse Lyapunov operator (about five extra triangular solves).
  bool estimate_separation = true;
};

struct LyapunovResult {
  Status status = Status::ok;
  std::string message;
  Matrix X;  // n x n, symmetric
  // continuous: ||A X + X A' + Q||_F / (2 ||A||_F ||X||_F + ||Q||_F)
  // discrete:   ||A X A' - X + Q||_F / ((||A||_F^2 + 1) ||X||_F + ||Q||_F)   (forms alike)
  double relative_residual = 0.0;
  // Estimate of sep = 1 / ||Omega^-1|| for the Lyapunov operator Omega (1-norm estimate in
  // Schur coordinates); NaN when not estimated.
  double sep_estimate = 0.0;
  // sep_estimate / ||Omega|| with ||Omega|| taken as 2 ||A||_F (continuous) or
  // ||A||_F^2 + 1 (discrete). The relative forward error is roughly eps / rcond.
  double rcond = 0.0;
  double scale = 1.0;         // dtrsyl's overflow guard; X is already divided by it
  ComplexVector eigenvalues;  // of A, from its real Schur form (n)
  double seconds = 0.0;
  bool ok() const { return status == Status::ok; }
};

// Solves the continuous Lyapunov equation (form per options) for X; A and Q are n x n, Q
// symmetric. Unique iff lambda_i + lambda_j != 0 over all eigenvalue pairs of A; a pair at
// rounding level gives Status::singular with a message naming it, an estimated rcond below
// 1e-12 gives Status::ill_conditioned (X returned in both cases).
// Throws InvalidInput for wrong shapes, non-finite entries or a non-symmetric Q.
LyapunovResult solve_continuous_lyapunov(const Matrix& A, const Matrix& Q,
                                         const LyapunovOptions& options = {});

// Discrete Lyapunov (Stein) equation; unique iff lambda_i lambda_j != 1. The quasi-triangular
// equation is solved by the Kitagawa (1977) / Barraud (1977) block-column recursion.
LyapunovResult solve_discrete_lyapunov(const Matrix& A, const Matrix& Q,
                                       const LyapunovOptions& options = {});

// Keeps the real Schur form A = U T U' so that each further right-hand side costs one
// quasi-triangular solve and two similarity products, no new Schur factorization; e.g.
// both Gramians of one system or many Q for one A.
class LyapunovSolver {
 public:
  // Computes the Schur form of A (n x n); discrete selects the Stein equation.
  // Throws InvalidInput for a non-square or non-finite A.
  LyapunovSolver(const Matrix& A, bool discrete);

  // Same contract as solve_continuous_lyapunov / solve_discrete_lyapunov for this A.
  // seconds counts this solve only (see schur_seconds()).
  LyapunovResult solve(const Matrix& Q, const LyapunovOptions& options = {}) const;

  bool is_discrete() const { return discrete_; }
  const ComplexVector& eigenvalues() const { return eigenvalues_; }
  double schur_seconds() const { return schur_seconds_; }

 private:
  Matrix A_, T_, U_;
  ComplexVector eigenvalues_;
  bool discrete_ = false;
  int schur_info_ = 0;
  double schur_seconds_ = 0.0;
};

struct LyapunovFactorResult {
  Status status = Status::ok;
  std::string message;
  // Upper triangular n x n with nonnegative diagonal and X = R' R (MATLAB lyapchol convention).
  Matrix R;
  // Relative residual of X = R' R in the equation, as in LyapunovResult (evaluated with R and B
  // scaled by a power of 2, so that it stays finite where R'R would overflow). Above 1e-8, or
  // not finite: Status::ill_conditioned.
  double relative_residual = 0.0;
  ComplexVector eigenvalues;  // of A, from its complex Schur form (n)
  double seconds = 0.0;
  bool ok() const { return status == Status::ok; }
};

// Hammarling's method: the Cholesky factor of the solution of
//   standard:    A X + X A' + B B' = 0    (B is n x m)
//   transposed:  A' X + X A + B' B = 0    (B is p x n)
// with A stable (Re lambda < 0), computed from the complex Schur form of A column by column
// without forming X. A non-stable A gives Status::unstable naming the eigenvalue.
LyapunovFactorResult solve_continuous_lyapunov_factor(const Matrix& A, const Matrix& B,
                                                      LyapunovForm form = LyapunovForm::standard);

// Discrete analogue: A X A' - X + B B' = 0 (standard) or A' X A - X + B' B = 0 (transposed),
// A Schur stable (|lambda| < 1).
LyapunovFactorResult solve_discrete_lyapunov_factor(const Matrix& A, const Matrix& B,
                                                    LyapunovForm form = LyapunovForm::standard);

}  // namespace kestrel::solvers
