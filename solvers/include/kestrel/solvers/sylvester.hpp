// Continuous Sylvester equation A X + X B = C by Bartels-Stewart (1972).
#pragma once

#include <string>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "kestrel/solvers/status.hpp"

namespace kestrel::solvers {

struct SylvesterResult {
  Status status = Status::ok;
  std::string message;
  Matrix X;  // m x n
  // ||A X + X B - C||_F / ((||A||_F + ||B||_F) ||X||_F + ||C||_F)
  double relative_residual = 0.0;
  // Estimate of sep(A, -B) = min ||A Y + Y B||_F / ||Y||_F, from a 1-norm estimate of the
  // inverse operator in Schur coordinates (Hager/Higham, LAPACK dlacn2); NaN if not estimated.
  double sep_estimate = 0.0;
  // sep_estimate / (||A||_F + ||B||_F): a reciprocal condition number of the equation.
  double rcond = 0.0;
  double scale = 1.0;  // dtrsyl's overflow guard; X is already divided by it
  double seconds = 0.0;
  bool ok() const { return status == Status::ok; }
};

struct SylvesterOptions {
  bool estimate_separation = true;  // costs about five extra triangular solves
};

// Solves A X + X B = C for X (m x n); A is m x m, B n x n, C m x n.
// Real Schur forms of A and B (LAPACK dgees), then the quasi-triangular equation
// (dtrsyl). The solution is unique iff lambda_i(A) + mu_j(B) != 0 for all i, j; a pair at
// rounding level gives Status::singular naming it, an estimated rcond below 1e-12 gives
// Status::ill_conditioned. X is returned in both cases.
// Throws InvalidInput for wrong shapes or non-finite entries.
SylvesterResult solve_sylvester(const Matrix& A, const Matrix& B, const Matrix& C,
                                const SylvesterOptions& options = {});

}  // namespace kestrel::solvers
