// Structure-preserving doubling (Chu, Fan, Lin 2005) on the reduced form.
// DARE  Y = At'Y (I + Gt Y)^-1 At + Qt directly from (A0, G0, H0) = (At, Gt, Qt);
// CARE  through the Cayley transform with shift gamma > 0 (Chu, Fan, Lin, LAA 396, 2005):
//   Ag = At - gamma I,  V = Ag + Gt Ag^-T Qt,
//   A0 = I + 2 gamma V^-1,  G0 = 2 gamma Ag^-1 Gt V^-T,  H0 = 2 gamma V^-T Qt Ag^-1.
// Doubling step, W = I + G H:
//   A <- A W^-1 A,  G <- G + A W^-1 G A',  H <- H + A' H W^-1 A;  H -> Y quadratically.
// Every product and factorization is a level-3 BLAS / LAPACK call (dense_kernels.hpp).
// The kinds of step (G and H dense, A of low rank, G and H factored) are in
// riccati_sda_steps.cpp; the factors, the shift and the Cayley transform in
// riccati_sda_start.cpp.
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "dense_kernels.hpp"
#include "riccati_backends.hpp"
#include "riccati_sda_start.hpp"
#include "riccati_sda_steps.hpp"

namespace kestrel::solvers::detail {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// Dense steps look for a low-rank A once the relative change of H falls below this.
constexpr double kLookForLowRankA = 0.25;

// Whether the reduced residual at Y is below target. With the input factor (CARE) the
// quadratic term Y Gt Y = (Y Bt) R^-1 (Y Bt)' costs O(n^2 m) instead of two products.
bool residual_meets(const RiccatiData& d, const InputFactor& factor, const Matrix& Y,
                    double target) {
  if (d.discrete || !factor.usable)
    return reduced_relative_residual(d, Y, reduced_residual(d, Y)) <= target;
  const Matrix AY = product(d.At, true, Y, false);
  Matrix res = AY + AY.transpose();
  res += d.Qt;
  const Matrix YB = product(Y, false, factor.Bt, false);
  gemm(-1.0, YB, false, product(factor.Rinv, false, YB, true), false, 1.0, res);
  symmetrize_in_place(res);
  return reduced_relative_residual(d, Y, res) <= target;
}

// The failure of a step: I + G H singular to working precision (rcond of W, or of C in the
// factored form, which has the same determinant).
BackendOutput singular_step(int step, double rcond) {
  BackendOutput out;
  out.status = Status::no_stabilizing_solution;
  out.message = "sda: I + G H singular to working precision at step " + std::to_string(step) +
                " (rcond " + message_number(rcond) + ")";
  return out;
}

}  // namespace

BackendOutput riccati_sda(const RiccatiData& d, const RiccatiOptions& options) {
  if (!d.has_reduced) return needs_reduced(d, "sda");
  BackendOutput out;
  const Index n = d.n;
  const InputFactor input = input_factor(d);
  const StateFactor state = state_factor(d, input);
  Doubling s;
  if (!d.discrete) {
    double gamma = initial_shift(d, input, state);
    bool found = false;
    for (int attempt = 0; attempt < 20 && !found; ++attempt, gamma *= 1.5)
      found = cayley_transform(d, gamma, input, state, s);
    if (!found) {
      out.status = Status::not_converged;
      out.message = "sda: no Cayley shift gamma with At - gamma I and V well conditioned";
      return out;
    }
  } else {
    dare_start(d, input, state, s);
  }
  densify_when_full(s);
  const double tolerance = 10.0 * double(n) * kEps;
  const double a_tolerance = 2.0 * std::sqrt(double(n)) * kEps;
  double change = std::numeric_limits<double>::infinity();
  double previous = change;
  bool converged = false;
  int steps_to_look = 0;  // dense steps until the next look for a low-rank A
  StepBuffers b;
  for (int k = 0; k < options.max_iterations; ++k) {
    // Quadratic convergence predicts the next change as change^3 / previous^2. A dense step
    // predicted to end the iteration (its change, or the next one's, below the tolerance)
    // solves for W^-1 A alone, since its A, G half will most likely not be needed.
    const bool dense = !s.g_factored;
    const double predicted = change * (change / previous) * (change / previous);
    const bool likely_last = std::isfinite(previous) &&
                             (predicted <= tolerance ||
                              predicted * (predicted / change) * (predicted / change) <= tolerance);
    double rcond = 0.0, new_change = 0.0;
    bool stepped = false;
    if (s.h_factored) {
      stepped = factored_h_half(s, b, rcond, new_change);
    } else {
      stepped = !dense         ? g_factored_h_half(s, b, rcond)
                : s.a_factored ? low_rank_a_h_half(s, b, !likely_last, rcond)
                               : dense_h_half(s, b, !likely_last, rcond);
      if (stepped) new_change = (b.Hnew - s.H).norm() / std::max(b.Hnew.norm(), 1e-300);
    }
    if (!stepped) return singular_step(k + 1, rcond);
    ++out.iterations;
    if (!std::isfinite(new_change)) break;
    // Converged: the change is below the tolerance, or has stopped falling near it. A dense
    // step also stops when the quadratic prediction of the next change is below the
    // tolerance and the residual meets the target: a dense step costs about three residual
    // evaluations (a factored one about one).
    converged = new_change <= tolerance || (new_change >= change && change < 1e-8) ||
                (dense && std::isfinite(change) &&
                 new_change * (new_change / change) * (new_change / change) <= tolerance &&
                 residual_meets(d, input, b.Hnew, options.target_residual));
    if (converged) {
      if (s.h_factored) {
        s.H = product(b.FH, false, product(b.MH, false, b.FH, true), false);
        s.h_factored = false;
      } else {
        std::swap(s.H, b.Hnew);
      }
      break;
    }
    if (dense && s.a_factored) {
      low_rank_a_ag_half(s, b, a_tolerance);
    } else if (dense) {
      dense_ag_half(s, b);
      // A's rank falls late in the iteration; a failed look costs a tenth of a step.
      if (new_change <= kLookForLowRankA && --steps_to_look <= 0)
        steps_to_look = factor_a_when_low_rank(s, a_tolerance);
    } else {
      factored_ag_half(s, b);
    }
    if (!s.h_factored) std::swap(s.H, b.Hnew);
    densify_when_full(s);
    previous = change;
    change = new_change;
  }
  if (!converged) {
    out.status = Status::not_converged;
    out.message = "sda: no convergence in " + std::to_string(out.iterations) +
                  " doubling steps (relative change " + message_number(change) + ")" +
                  (d.discrete ? "; eigenvalues on or near the unit circle?"
                              : "; eigenvalues on or near the imaginary axis?");
    return out;
  }
  symmetrize_in_place(s.H);
  out.X = x_from_reduced(d, s.H);
  return out;
}

}  // namespace kestrel::solvers::detail
