// Private to kestrel_solvers: does a stabilizing solution exist, independently of whether a
// backend could compute it? Used to keep refusals true: a backend that fails on a singular
// basis (U11, I + G H, the sign function's rank) reports "no stabilizing solution", which is
// also what an X too ill-conditioned for double precision looks like (CAREX 4.1, the n-fold
// integrator, at n = 64: rcond(U11) = 1e-18 although (A, B) is controllable).
//
// For a CARE with Gt >= 0 (R > 0, or a positive semidefinite G) the stabilizing solution
// exists iff (At, Gt) is stabilizable and the Hamiltonian has no eigenvalue on the imaginary
// axis (Lancaster & Rodman 1995, Thm. 7.9.3 / Kucera 1972).
#pragma once

#include <string>

#include "riccati_backends.hpp"
#include "kestrel/solvers/status.hpp"

namespace kestrel::solvers::detail {

struct ExistenceEvidence {
  enum class Verdict { exists, does_not_exist, undecided };
  Verdict verdict = Verdict::undecided;
  std::string reason;  // the numbers behind the verdict
};

// PBH test at each eigenvalue of At with Re >= -sqrt(eps) ||At||: the smallest singular value
// of [At - lambda I, Bt ||At|| / ||Bt||] relative to ||At|| + |lambda|: at least
// kClearlyControllable for every such lambda: stabilizable; at most kClearlyUncontrollable
// for one: not (that lambda named); in between: undecided. Then (stabilizable) the balanced
// Hamiltonian's eigenvalues: none within sqrt(eps) ||H|| of the axis: the solution exists.
// CARE with the reduced form only; DAREs and indefinite Gt (H-inf equations, where a singular
// basis is a genuine infeasibility) are undecided.
ExistenceEvidence care_existence(const RiccatiData& data);

inline constexpr double kClearlyControllable = 1e-8;
inline constexpr double kClearlyUncontrollable = 1e3 * 2.220446049250313e-16;

}  // namespace kestrel::solvers::detail
