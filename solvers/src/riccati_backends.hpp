// Private to kestrel_solvers: the Riccati backends behind solve_care / solve_dare.
// riccati.cpp validates and normalizes the problem into RiccatiData, calls one backend,
// and computes the certificate of whatever X comes back.
#pragma once

#include <Eigen/LU>
#include <sstream>
#include <string>

#include "kestrel/solvers/riccati.hpp"

namespace kestrel::solvers::detail {

// The validated problem. S is n x m zeros when absent, E the identity when absent.
// The reduced form (E = I, S = 0, G = B R^-1 B') of the same equation, for Y = E'XE:
//   CARE: 0 = Qt + At'Y + Y At - Y Gt Y
//   DARE: Y = At'Y (I + Gt Y)^-1 At + Qt
// with At = E^-1 (A - B R^-1 S'), Gt = E^-1 B R^-1 B' E^-T, Qt = Q - S R^-1 S' (G form:
// At = E^-1 A, Gt = E^-1 G E^-T, Qt = Q). Every backend but generalized_schur works on it,
// which needs R well conditioned (has_reduced).
struct RiccatiData {
  bool discrete = false;
  bool g_form = false;
  bool has_e = false;
  Index n = 0, m = 0;
  Matrix A, B, Q, R, S, E, G;
  Eigen::PartialPivLU<Matrix> E_lu, Et_lu;  // of E and E'; not computed when !has_e
  double r_rcond = 1.0;  // estimated reciprocal 1-norm condition number of R (1 in G form)
  bool has_reduced = false;
  std::string no_reduced_reason;  // why has_reduced is false: R singular to working precision
  Matrix At, Gt, Qt;
  Matrix Bt;  // E^-1 B, with Gt = Bt R^-1 Bt' (empty in the G form)
  // The diagonal of the balancing D when these are the data of a balanced problem
  // (riccati_balancing.hpp), else empty: the certificate reports K's rows unbalanced.
  Vector balancing;
};

// X = E^-T Y E^-1 and back.
Matrix x_from_reduced(const RiccatiData& data, const Matrix& Y);
Matrix reduced_from_x(const RiccatiData& data, const Matrix& X);

// (M + M') / 2 into a new matrix (assigning it to M in place would alias M').
inline Matrix symmetric_part(const Matrix& M) { return 0.5 * (M + M.transpose()); }

// A number as the backends print it in status messages (6 significant digits).
inline std::string message_number(double value) {
  std::ostringstream os;
  os.precision(6);
  os << value;
  return os.str();
}

// Eigen's PartialPivLU::rcond() reports 1 for an exactly zero pivot; this reports 0 then
// (and 1 for an empty matrix), else Eigen's 1-norm estimate.
inline double lu_rcond(const Eigen::PartialPivLU<Matrix>& lu) {
  if (lu.rows() == 0) return 1.0;
  const auto pivots = lu.matrixLU().diagonal().array();
  if (!((pivots != 0.0).all() && pivots.isFinite().all())) return 0.0;
  return lu.rcond();
}

// What a backend returns; riccati.cpp adds the certificate.
struct BackendOutput {
  Status status = Status::ok;
  std::string message;
  Matrix X;  // n x n, in the coordinates of the original problem
  int iterations = 0;
};

// Residual of the reduced equation at Y (symmetric n x n); relative as in RiccatiResult.
Matrix reduced_residual(const RiccatiData& data, const Matrix& Y);
// DARE, with Bt: F = Bt'Y At and K = (R + Bt'Y Bt)^-1 F, so that (I + Gt Y)^-1 At = At - Bt K
// and At'Y (I + Gt Y)^-1 At = At'Y At - F'K. The m x m form keeps its digits where I + Gt Y
// is ill conditioned: ||Gt Y|| large, as for random DAREs with ||X|| ~ 1e3, where the n x n
// form left Newton stalled at relres 1e-12.
struct DareGain {
  Matrix F, K;
};
DareGain reduced_dare_gain(const RiccatiData& data, const Matrix& Y);
double reduced_relative_residual(const RiccatiData& data, const Matrix& Y, const Matrix& res);

BackendOutput riccati_schur(const RiccatiData& data, const RiccatiOptions& options);
BackendOutput riccati_generalized_schur(const RiccatiData& data, const RiccatiOptions& options);
// From options.initial_gain, or from K0 = 0 when the (reduced) A is stable.
BackendOutput riccati_newton(const RiccatiData& data, const RiccatiOptions& options);
// Newton (CARE: Kleinman with exact line search; DARE: Hewer) from the symmetric X0 (which
// must be stabilizing), up to max_steps steps, stopping below target relative residual or
// when the residual stops decreasing.
BackendOutput riccati_newton_from(const RiccatiData& data, const Matrix& X0, int max_steps,
                                  double target);
BackendOutput riccati_sign(const RiccatiData& data, const RiccatiOptions& options);
BackendOutput riccati_sda(const RiccatiData& data, const RiccatiOptions& options);

// X = U2 U1^-1 (U1, U2 n x n, solved, not inverted); no_stabilizing_solution naming the
// backend when U1 is singular to working precision.
BackendOutput solution_from_basis(const Matrix& U1, const Matrix& U2, const char* backend);

// The reason the reduced-form backends cannot run, as a BackendOutput (invalid_input).
BackendOutput needs_reduced(const RiccatiData& data, std::string_view backend);

}  // namespace kestrel::solvers::detail
