// Structural analysis of an LTI model: poles, stability, DC gain, invariant and
// transmission zeros, controllability/observability staircase forms with PBH
// cross-checks, and minimal realization.
//
// Every rank decision uses a tolerance relative to the data; 0 selects the
// documented default, a negative or non-finite tolerance is InvalidInput.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "kestrel/lti/state_space.hpp"

namespace kestrel::lti {

// Eigenvalues of the square matrix A (LAPACK dgeev), sorted by ascending real
// part, then ascending imaginary part. Conjugate pairs come out exactly
// conjugate. If the QR iteration fails, the unconverged entries are NaN.
ComplexVector sorted_eigenvalues(const Matrix& A);

// Error bounds of computed eigenvalues (or generalized eigenvalues) of a matrix of norm `norm`
// computed with the absolute backward error backward_error: the first-order bounds (backward
// error over the reciprocal condition number), except in a cluster of m >= 2 values within the
// order-2 Hoelder radius 2 sqrt(backward_error norm) of each other. There the first-order
// bound of a (nearly) defective eigenvalue is meaningless, but the cluster's mean is well
// conditioned (a perturbed Jordan block splits around its eigenvalue), so the bound is
// 2 max |lambda_j - mean| + 10 m backward_error where smaller: a computed double integrator
// (+-1e-8 around 0) stays on the axis, a Jordan block at -1e-3 beside a pole at -1e6 is stable.
Vector eigenvalue_error_bounds(const ComplexVector& values, const Vector& first_order,
                               double backward_error, double norm);

// Poles of sys: eigenvalues of A (n x n), sorted as in sorted_eigenvalues.
// A static gain has none.
ComplexVector poles(const StateSpace& sys);

// Continuous: max Re(lambda_i(A)) (-inf when n = 0). Discrete: max |lambda_i(A)| (0 when n = 0).
double stability_margin(const StateSpace& sys);

// Asymptotic stability: stability_margin < 0 (continuous) or < 1 (discrete).
bool is_stable(const StateSpace& sys);

enum class DcGainStatus {
  kFinite,    // every entry finite
  kInfinite,  // some channels have a pole at s = 0 (z = 1); their entries are +inf
};

struct DcGainResult {
  Matrix gain;  // p x m; +inf marks a channel whose minimal realization has a pole at s=0 / z=1
  DcGainStatus status = DcGainStatus::kFinite;
  std::string message;
  // sigma_min / sigma_max of M = lambda0 I - A (lambda0 = 0 or 1); 1 for a static gain.
  double reciprocal_condition = 1.0;
  std::vector<std::pair<Index, Index>> infinite_channels;  // (output, input) pairs
};

// DC gain G(lambda0) = D + C (lambda0 I - A)^-1 B with lambda0 = 0 (continuous,
// i.e. D - C A^-1 B) or 1 (discrete, D + C (I - A)^-1 B).
// When M = lambda0 I - A is singular (sigma_min(M) <= 10 n eps (||A||_F + lambda0 sqrt(n))),
// each channel (i, j) is reduced to its minimal realization: if that still has a pole
// at lambda0 the entry is +inf (status kInfinite, channel listed), otherwise it is the
// finite limit. The sign of an unbounded entry is not reported.
DcGainResult dc_gain(const StateSpace& sys);

struct ZerosOptions {
  // Absolute tolerance for the rank decisions of the reduction. 0 selects
  // 10 (n + p) (n + m) eps ||[A B; C D]||_F (rounding of the O(n) orthogonal steps, margin 10).
  double rank_tolerance = 0.0;
};

enum class ZerosStatus {
  kSuccess,
  kQzFailed,  // LAPACK dggev did not converge; zeros is empty
};

struct ZerosResult {
  ComplexVector zeros;  // finite zeros, sorted as in sorted_eigenvalues
  // Bound on |computed - exact| of each zero (eigenvalue_error_bounds): 10 times the backward
  // error of the reduction, (n + p) eps ||[A B; C D]||_F, over the zero's reciprocal condition
  // number in the reduced pencil (LAPACK dggevx RCONDE, chordal, mapped to the absolute
  // distance), or the cluster bound; inf where neither says anything.
  Vector error_bounds;
  ZerosStatus status = ZerosStatus::kSuccess;
  std::string message;
  Index normal_rank = 0;        // normal rank of G(s) = rank of the final invertible D block
  Index reduced_order = 0;      // order of the final regular pencil Af - lambda Bf
  Index num_infinite = 0;       // eigenvalues of that pencil discarded as infinite
  double rank_tolerance = 0.0;  // the tolerance actually used
};

// Invariant zeros: the finite lambda where the Rosenbrock pencil
//   P(lambda) = [A - lambda I, B; C, D]   ((n+p) x (n+m))
// loses rank below its normal rank. The pencil is reduced by orthogonal SVD
// compressions (Emami-Naeini & Van Dooren 1982) first on (A, B, C, D) until D has
// full row rank, then on the dual until D is square and invertible; finally the
// columns of [C D] are compressed, [C D] Z = [0 Df], leaving the square regular
// pencil Af - lambda Bf whose generalized eigenvalues (LAPACK dggev) are the zeros.
// Eigenvalues with |beta| <= 100 nf eps ||Bf||_F are infinite and dropped.
// For a non-minimal model these include input/output decoupling zeros.
ZerosResult invariant_zeros(const StateSpace& sys, const ZerosOptions& options = {});

// Transmission zeros: invariant zeros of the minimal realization (the zeros of
// the Smith-McMillan form of G). The rank tolerance is used for both steps.
ZerosResult transmission_zeros(const StateSpace& sys, const ZerosOptions& options = {});

struct StructureOptions {
  // Absolute rank tolerance of the staircase. 0 selects 10 n^2 eps ||[A B]||_F
  // (controllability) or 10 n^2 eps ||[A; C]||_F (observability): the backward error of
  // n orthogonal steps, with a margin of 10 (MATLAB's ctrbf uses 10 n eps ||A||_1).
  double tolerance = 0.0;
  // Relative threshold of the PBH test sigma_min([A - lambda I, B]) / ||[A B]||_F.
  // 0 selects sqrt(eps): a computed multiple eigenvalue is only accurate to O(sqrt(eps)).
  double pbh_tolerance = 0.0;
};

// One PBH (Popov-Belevitch-Hautus) rank test at a computed eigenvalue of A.
struct PbhCheck {
  Complex eigenvalue;
  double relative_sigma_min = 0.0;  // sigma_min([A - lambda I, B]) / ||[A B]||_F (dual: [A; C])
  bool full_rank = true;            // relative_sigma_min > pbh_tolerance
};

// Orthogonal staircase form of (A, B) (controllability) or of (A', C') (observability).
//  controllability:  Q' A Q = [Ac A12; 0 Au],  Q' B = [Bc; 0],  C Q = [Cc Cu]
//    with Ac (nc x nc) block upper Hessenberg: Bc = [B1; 0] with B1 of full row rank
//    block_sizes[0] and each sub-diagonal block A(k+1, k) of full row rank block_sizes[k+1].
//  observability:    Q' A Q = [Ao 0; A21 Ano],  C Q = [Co 0],  Q' B = [Bo; Bno]
//    (the transpose of the controllability form of the dual pair).
struct StructureForm {
  Index dimension = 0;             // nc (controllable) or no (observable)
  std::vector<Index> block_sizes;  // staircase block sizes, summing to dimension
  Matrix Q;                        // n x n orthogonal
  Matrix A, B, C;                  // the transformed Q' A Q, Q' B, C Q
  ComplexVector hidden_modes;      // eigenvalues of Au (uncontrollable) or Ano (unobservable)
  std::vector<PbhCheck> pbh;       // one per eigenvalue of A, in sorted_eigenvalues order
  // PBH agrees with the staircase: every rank-deficient PBH eigenvalue is within
  // sqrt(eps) max(1, ||A||_F) of a hidden mode and every hidden mode of such an eigenvalue.
  bool pbh_consistent = true;
  double tolerance = 0.0;      // staircase tolerance actually used
  double pbh_tolerance = 0.0;  // PBH threshold actually used
};

StructureForm controllability(const StateSpace& sys, const StructureOptions& options = {});
StructureForm observability(const StateSpace& sys, const StructureOptions& options = {});

// Stabilizable: every uncontrollable mode is stable (Re < 0, or |z| < 1 if discrete), decided by
// lti::check_stabilizable (assumptions.hpp: modes against their eigenvalue error bounds, the
// staircase on the part that is not stable; options.tolerance is the staircase tolerance).
bool is_stabilizable(const StateSpace& sys, const StructureOptions& options = {});
// Detectable: every unobservable mode is stable.
bool is_detectable(const StateSpace& sys, const StructureOptions& options = {});

// Minimal realization: the controllable part of the staircase form, then the observable part
// of that, repeated until the order stops falling. tolerance 0 selects 10 n^2 eps
// ||[A B; C 0]||_F for both steps, and also tries sqrt(eps) ||[A B; C 0]||_F (MATLAB minreal's
// default), whose cut is kept only where PBH confirms every mode it removes
// (sigma_min([A - lambda I, B]) <= sqrt(eps) ||[A B]||_F, dually for C): rounding amplified
// through a small staircase block can otherwise keep an exactly hidden part (two copies of G
// driven by one input). A tolerance > 0 is used alone. Keeps D, the sample time and the names.
StateSpace minimal_realization(const StateSpace& sys, double tolerance = 0.0);

}  // namespace kestrel::lti
