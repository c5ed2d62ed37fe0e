// H-infinity norm (and L-infinity norm) of an LTI model,
//
//   ||G||_inf = sup_w sigma_max(G(jw))        (continuous, G(s) = C (sI - A)^-1 B + D)
//   ||G||_inf = sup_theta sigma_max(G(e^jtheta))  (discrete, theta in [0, pi])
//
// by the two-step level-set iteration of Bruinsma & Steinbuch (1990) / Boyd &
// Balakrishnan (1990). For a level gamma, gamma is a singular value of G(jw) iff jw
// is an eigenvalue of the (2n + m + p) pencil s E - M(gamma) below (the extended,
// even-pencil form of Benner, Sima & Voigt 2012, which never forms
// (gamma^2 I - D'D)^-1). With Bs = B / sqrt(gamma), Cs = C / sqrt(gamma),
// Ds = D / gamma and the unknowns [x; z; u; v]:
//
//   continuous   s [I 0 0 0; 0 I 0 0; 0 0 0 0; 0 0 0 0] - [A 0 Bs 0; 0 -A' 0 -Cs';
//                                                          Cs 0 Ds -I; 0 Bs' -I Ds']
//   discrete     z [I 0 0 0; 0 A' 0 0; 0 0 0 0; 0 Bs' 0 0] - [A 0 Bs 0; 0 I 0 -Cs';
//                                                            Cs 0 Ds -I; 0 0 I -Ds']
//
// (the discrete one is the symplectic pencil: its eigenvalues on the unit circle
// e^jtheta are the theta with gamma a singular value of G(e^jtheta); no bilinear
// transform is used). The m + p columns of u and v are removed exactly by an
// orthogonal left transformation (QR of those columns of M, E is zero there),
// which leaves a 2n x 2n pencil s Er - Mr. Er is a block of an orthogonal matrix; when
// rcond(Er) >= 1e-4 the eigenvalues are those of Er^-1 Mr (LAPACK dgehrd + dhseqr, at most
// 4 digits lost), otherwise (gamma close to sigma_max(D), where the explicit Hamiltonian
// would need an ill-conditioned (gamma^2 I - D'D)^-1) QZ on the pencil (LAPACK dggev).
#pragma once

#include <string>
#include <vector>

#include "kestrel/lti/state_space.hpp"

namespace kestrel::lti {

enum class HinfNormStatus {
  ok,                // norm is finite; lower_bound <= ||G|| <= upper_bound
  unstable,          // a pole is unstable (and allow_unstable is false): norm = +inf
  pole_on_boundary,  // a pole on the imaginary axis / unit circle: norm = +inf
  not_converged,     // max_iterations reached, or the final check failed (see message)
};

struct HinfNormOptions {
  // Relative gap between the certified bounds: upper_bound = (1 + 2 tol) lower_bound.
  // Must lie in [1e-15, 0.5].
  double relative_tolerance = 1e-10;
  // false: the H-inf norm (unstable poles give +inf). true: the L-inf norm
  // sup_w sigma_max(G(jw)), finite as long as no pole lies on the boundary.
  bool allow_unstable = false;
  // Number of pencil eigenvalue solves allowed (>= 1).
  int max_iterations = 50;
};

// One level of the iteration.
struct HinfNormIteration {
  double gamma = 0.0;               // the level tested
  std::vector<double> frequencies;  // rad/s (>= 0) of the boundary eigenvalues found at gamma
  double lower_bound = 0.0;         // the lower bound after this level
  bool used_qz = false;             // true: QZ on the reduced pencil; false: Er^-1 Mr
};

struct HinfNormResult {
  HinfNormStatus status = HinfNormStatus::not_converged;
  std::string message;
  // (lower_bound + upper_bound) / 2 when ok; +inf when unstable / pole_on_boundary;
  // the lower bound when not converged.
  double norm = 0.0;
  // Where sigma_max(G) attains lower_bound, in rad/s (0 at DC; +inf for a continuous
  // system whose supremum sigma_max(D) is reached only as w -> inf; discrete: theta / Ts
  // with theta in [0, pi]). For a static gain 0. NaN when the norm is infinite; for an
  // unstable / on-boundary system the message names the pole instead.
  double peak_frequency = 0.0;
  double lower_bound = 0.0;  // sigma_max of G at peak_frequency (an attained value)
  double upper_bound = 0.0;  // certified: no boundary eigenvalue at this level (+inf if unknown)
  int iterations = 0;        // pencil eigenvalue solves
  std::vector<HinfNormIteration> log;
};

// ||sys||_inf (or the L-inf norm with options.allow_unstable) by the Bruinsma-Steinbuch
// iteration on the pencil above. sys: any n >= 0, m, p (n = 0, B = 0 or C = 0 give
// sigma_max(D)); continuous or discrete. Stability is decided from the eigenvalues of A
// (uncontrollable / unobservable modes count): a pole with |Re| (continuous) or
// ||lambda| - 1| (discrete) within 100 eps ||A_c||_F (resp. 100 eps max(1, ||A_c||_F)) of
// the boundary is on the boundary, A_c the balanced block of A that LAPACK dgebal does not
// isolate; an isolated eigenvalue (a diagonal entry of a triangular part) is exact and
// counts its own rounding, 100 eps |lambda| (resp. 100 eps max(1, |lambda|)).
//
// Scale-safe: the iteration runs on G(2^k s) / 2^e (continuous A / 2^k, B and C to unit
// entries, then balance(); all exact), so data anywhere in the double range works; a norm
// outside the normal double range throws InvalidInput naming it.
//
// Lower bound initialisation: sigma_max at w = 0, at w = inf (continuous: sigma_max(D)),
// theta = pi (discrete), and at w = |lambda| (theta = |arg lambda|) for the most lightly
// damped poles. Then gamma = (1 + 2 tol) lower_bound; the boundary eigenvalues jw_i of
// the pencil give sigma_max at the midpoints of consecutive w_i (and at 0, pi); their
// maximum is the new lower bound; no boundary eigenvalue (or no midpoint above gamma)
// certifies upper_bound = gamma. Boundary eigenvalues are detected generously
// (|Re lambda| <= 1e-6 |lambda| + 1e-6 ||A||_F, ||lambda| - 1| <= 1e-6): a false one only
// costs an evaluation, a missed one would under-estimate.
//
// The returned lower bound is re-evaluated at peak_frequency on the unbalanced model by an
// independent dense complex QR solve; a disagreement beyond tol + 100 eps cond(jwI - A)
// is reported as not_converged. Throws InvalidInput for out-of-range options.
HinfNormResult hinf_norm(const StateSpace& sys, const HinfNormOptions& options = {});

// Name of a status ("ok", "unstable", "pole_on_boundary", "not_converged").
const char* to_string(HinfNormStatus status);

}  // namespace kestrel::lti
