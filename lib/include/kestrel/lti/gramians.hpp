// Controllability and observability Gramians, their Cholesky factors, and the
// Hankel singular values of a stable StateSpace model.
//
//   continuous:  A Wc + Wc A' + B B' = 0,     A' Wo + Wo A + C' C = 0
//   discrete:    A Wc A' - Wc + B B' = 0,     A' Wo A - Wo + C' C = 0
#pragma once

#include <string>

#include "kestrel/lti/state_space.hpp"
#include "kestrel/solvers/status.hpp"

namespace kestrel::lti {

using solvers::Status;

enum class GramianType { controllability, observability };

struct GramianResult {
  Status status = Status::ok;
  std::string message;
  Matrix W;                        // n x n, symmetric positive semidefinite
  double relative_residual = 0.0;  // of the Lyapunov equation, see solvers::LyapunovResult
  double rcond = 0.0;              // of the Lyapunov equation
  double seconds = 0.0;
  bool ok() const { return status == Status::ok; }
};

// The Gramian by Bartels-Stewart (solvers::solve_*_lyapunov). Requires A stable
// (Re lambda < 0, or |lambda| < 1 for Ts > 0); otherwise Status::unstable with the pole
// named and W filled with NaN. A static gain (n = 0) gives an empty W.
GramianResult gramian(const StateSpace& sys, GramianType type);

struct GramianFactorResult {
  Status status = Status::ok;
  std::string message;
  Matrix R;  // n x n upper triangular, W = R' R
  double relative_residual = 0.0;
  double seconds = 0.0;
  bool ok() const { return status == Status::ok; }
};

// The Cholesky factor of the Gramian, W = R' R, by Hammarling's method without forming W
// (solvers::solve_*_lyapunov_factor). Requires A stable as for gramian().
GramianFactorResult gramian_factor(const StateSpace& sys, GramianType type);

struct HankelSingularValuesResult {
  Status status = Status::ok;
  std::string message;
  Vector values;  // n, descending: sqrt(lambda(Wc Wo))
  bool ok() const { return status == Status::ok; }
};

// Hankel singular values sigma_i = sigma_i(Ro Rc') with Wc = Rc' Rc, Wo = Ro' Ro
// (square-root method; no product Wc Wo is formed). Requires A stable.
HankelSingularValuesResult hankel_singular_values(const StateSpace& sys);

struct BalancedRealizationResult {
  Status status = Status::ok;
  std::string message;
  StateSpace system = StateSpace::gain(Matrix::Zero(0, 0));  // T^-1 A T, T^-1 B, C T, D
  // n of the input, descending: both Gramians of `system` equal the diagonal of the first
  // system.num_states() of them.
  Vector hankel_singular_values;
  Matrix T, T_inverse;                  // n x r and r x n: x ~ T z, z = T_inverse x (r states kept)
  Index truncated = 0;                  // states removed (sigma_i <= truncation_tolerance sigma_1)
  double truncation_error_bound = 0.0;  // 2 sum of the removed sigma_i, bounds ||G - G_r||_inf
  double gramian_mismatch = 0.0;  // max |Wc - Wo| of `system`, relative to sigma_1 (the check)
  bool ok() const { return status == Status::ok; }
};

// Balanced realization (Laub, Heath, Paige & Ward 1987, square-root form): with Wc = Rc' Rc,
// Wo = Ro' Ro (gramian_factor) and the SVD Ro Rc' = U S V', T = Rc' V S^-1/2 and
// T^-1 = S^-1/2 U' Ro, so that both Gramians of the result are S. Requires A stable
// (Status::unstable otherwise). truncation_tolerance = 0: the model must be minimal, and when
// sigma_n <= 1e-13 sigma_1 (the transform would be singular) status is ill_conditioned and
// system holds the input unchanged. truncation_tolerance > 0 (below 1): the states with
// sigma_i <= truncation_tolerance sigma_1 are removed by balanced truncation (U, V, S cut to the
// kept columns; ||G - G_r||_inf <= 2 sum of the removed sigma_i, Glover 1984), which removes the
// numerically uncontrollable or unobservable part.
BalancedRealizationResult balanced_realization(const StateSpace& sys,
                                               double truncation_tolerance = 0.0);

// "unstable: pole 0.5+0i has Re(p) >= 0" for the first pole outside the stability region
// (open left half-plane, or open unit disc when discrete); empty when all are inside.
std::string unstable_pole(const ComplexVector& poles, bool discrete);

}  // namespace kestrel::lti
