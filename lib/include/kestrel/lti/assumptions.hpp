// The structural assumptions of LTI control problems, decided in one place for the H-inf
// syntheses (hinf_state_feedback, hinf_output_feedback) and the analysis commands
// (is_stabilizable, is_detectable, `kestrel info`). Every tolerance is relative to the data:
//
// Mode location. A computed eigenvalue lambda of an n x n matrix M is within
//     delta(lambda) = kModeBoundSafety * n * eps * ||M_b||_1 / s(lambda)
// of an exact eigenvalue of M, to first order (LAPACK Users' Guide, sec. 4.8: EERRBD =
// eps ABNRM / RCONDE), with M_b the diagonally balanced M (dgebal) and s(lambda) = |y'x| /
// (||x|| ||y||) the reciprocal condition number of lambda in M_b (dtrsna); in a cluster of
// computed eigenvalues (a Jordan block, e.g. rigid-body poles moved to -1e-3) twice the
// cluster's spread about its mean plus its rounding, where smaller (lti::
// eigenvalue_error_bounds). The mode is
//     stable       Re lambda < -delta        (discrete: |lambda| < 1 - delta),
//     on the boundary  |Re lambda| <= delta  (discrete: ||lambda| - 1| <= delta),
//     unstable     otherwise.
// Plant damping is therefore told apart from rounding by the eigenvalue's own error bound, not
// by a fixed fraction of ||M||: a well-conditioned pole with |Re| / |lambda| = 1e-7 (a lightly
// damped structural mode) has delta ~ 1e-15 |lambda| and is stable; a pole at rounding distance
// from the axis is on it. A defective eigenvalue (a Jordan block, e.g. a double integrator)
// splits by ~sqrt(eps): it is placed on the boundary unless its cluster is clearly away.
//
// Stabilizability of (A, B): the ordered real Schur form of the balanced A puts the stable
// modes first, Q'AQ = [T11 T12; 0 T22]; (A, B) is stabilizable iff (T22, Q2'B) has no
// uncontrollable mode (Hautus: only the modes that are not stable can make it fail). The
// uncontrollable modes of (T22, Q2'B) are those of the orthogonal staircase (Van Dooren 1981)
// with the rank tolerance 10 k^2 eps ||[T22 B2]||_F of lti::controllability (k = order of T22);
// each is reported with its PBH number sigma_min([A - lambda I, B]) / ||[A B]||_F on the data as
// given, which a user can check independently. Detectability of (C, A) is the dual.
//
// Rank of a feedthrough block D (D12 full column rank, D21 full row rank): rank = number of
// singular values above kRankTolerance * ||[M D]||_2, M the rest of its block row (C1 for D12)
// or column (B1' for D21). Below it the normalization D12 -> [0; I] multiplies B2 by more than
// 1 / kRankTolerance = 1e10 against the other data, so the Riccati data span over 20 decades
// and B2 B2' carries no digits: the problem is singular (regularize it).
//
// Zeros on the imaginary axis of [A - sI, B; C, D]: a finite invariant zero z (lti::
// invariant_zeros of the state-balanced system, lti::balance) is on the axis iff |Re z| <= its error bound (ZerosResult::error_bounds:
// kModeBoundSafety times the reduction's backward error over the zero's reciprocal condition
// number in the reduced pencil, or the cluster bound).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/state_space.hpp"

namespace kestrel::lti {

// A structural assumption checked before iterating ("(A, B2) stabilizable", "D12 full column
// rank", ...). detail names the offending quantity (rank, mode, frequency) when it fails;
// witnesses are the offending modes or zeros (in the coordinates the check ran in).
struct AssumptionCheck {
  std::string name;
  bool holds = false;
  std::string detail;
  std::vector<Complex> witnesses;
};

// kModeBoundSafety of the mode location above: the first-order bound times 10 (it is an
// estimate, not a rigorous bound).
inline constexpr double kModeBoundSafety = 10.0;
// The relative rank tolerance of D12 and D21 (see above).
inline constexpr double kRankTolerance = 1e-10;

enum class ModeLocation { stable, boundary, unstable };
const char* to_string(ModeLocation location);

// An eigenvalue with its first-order error bound delta (see above) and its location.
struct LocatedMode {
  Complex value;
  double error_bound = 0.0;
  ModeLocation location = ModeLocation::stable;
};

// The eigenvalues of M (square, finite) with error bounds and locations, in the order of the
// real Schur form of the balanced M.
std::vector<LocatedMode> located_eigenvalues(const Matrix& M, bool discrete = false);

// Where a value lies against the boundary given its error bound.
ModeLocation locate(Complex value, double error_bound, bool discrete);

// Prints a mode or point for a detail message; the default writes "re + imj".
using PointFormatter = std::function<std::string(Complex)>;

struct StabilizabilityOptions {
  bool discrete = false;
  // Rank tolerance of the staircase on the unstable part; 0 = the default of lti::
  // controllability.
  double staircase_tolerance = 0.0;
  PointFormatter format;  // empty: "re + imj"
};

// (A, B) stabilizable: name is the check's name (e.g. "(A, B2) stabilizable"). witnesses are
// the uncontrollable modes that are not stable.
AssumptionCheck check_stabilizable(const std::string& name, const Matrix& A, const Matrix& B,
                                   const StabilizabilityOptions& options = {});
// (C, A) detectable, the dual.
AssumptionCheck check_detectable(const std::string& name, const Matrix& A, const Matrix& C,
                                 const StabilizabilityOptions& options = {});

// D has rank `required` (full column rank for D12 with M = C1; full row rank for D21 with
// M = B1', pass D21' then) against the scale ||[M D]||_2 (see above).
AssumptionCheck check_full_column_rank(const std::string& name, const Matrix& D, const Matrix& M);

// [A - sI, B; C, D] has no finite invariant zero on the imaginary axis. axis_point(w) names
// the boundary point of frequency w in the message (default "s = jw").
AssumptionCheck check_no_axis_zeros(const std::string& name, const Matrix& A, const Matrix& B,
                                    const Matrix& C, const Matrix& D,
                                    const std::function<std::string(double)>& axis_point = {});

// sigma_min([A - lambda I, B]) / ||[A B]||_F: the PBH (Hautus) number of the pair at lambda,
// 0 when lambda is an uncontrollable mode. For the dual pass A' and C'.
double pbh_number(const Matrix& A, const Matrix& B, Complex lambda);

}  // namespace kestrel::lti
