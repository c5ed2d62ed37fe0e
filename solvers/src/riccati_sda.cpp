// Structure-preserving doubling (Chu, Fan, Lin 2005) on the reduced form.
// DARE  Y = At'Y (I + Gt Y)^-1 At + Qt directly from (A0, G0, H0) = (At, Gt, Qt);
// CARE  through the Cayley transform with shift gamma > 0 (Chu, Fan, Lin, LAA 396, 2005):
//   Ag = At - gamma I,  V = Ag + Gt Ag^-T Qt,
//   A0 = I + 2 gamma V^-1,  G0 = 2 gamma Ag^-1 Gt V^-T,  H0 = 2 gamma V^-T Qt Ag^-1.
// Doubling step, W = I + G H:
//   A <- A W^-1 A,  G <- G + A W^-1 G A',  H <- H + A' H W^-1 A;  H -> Y quadratically.
// Every product and factorization is a level-3 BLAS / LAPACK call (dense_kernels.hpp).
// While G has low rank (G0 has the rank m of B R^-1 B', and the rank at most doubles per
// step) it is carried as G = U S U' (U orthonormal, S diagonal), and with
// C = I_r + S U'HU, Z = A'HU (Woodbury on W = I + U S U'H):
//   A <- A A - (A U) C^-1 S Z',  H <- H + A'H A - Z C^-1 S Z',
//   G <- [U, AU] diag(S, C^-1 S) [U, AU]' (recompressed);
// a step then costs three n x n products plus O(n^2 r) instead of an LU, two solves and six
// products. When Qt is also semidefinite of low rank (C'C of a few outputs), H = V T V' is
// carried the same way: with Phi = U'V, HU = V T Phi', Z = (A'V) T Phi' and
//   H <- [V, A'V] diag(T, T - T Phi' C^-1 S Phi T) [V, A'V]' (recompressed),
// which leaves one n x n product (A A) per step. Recompression drops the numerically
// negligible part, so the ranks saturate on single-input chains (CAREX 4.2 at n = 400: about
// 30) and every step stays factored; random systems with m = n / 10 take two factored steps
// before G fills (docs/riccati.md).
// Late in the iteration A itself is numerically of low rank: A_k behaves like the 2^k-th power
// of the Cayley-transformed closed-loop matrix, whose eigenvalues lie inside the unit disc, so
// its singular values fall off steeply (random n = 400: ranks 136, 92, 53, 34 in the last four
// steps). Once a random sketch finds A = Q R (Q n x r orthonormal) with ||A - Q R|| at
// rounding level (2 sqrt(n) eps ||A||_F, no more than the dense product that formed A rounds
// it), with W = I + G H:
//   H <- H + R' (Q' H W^-1 Q) R,  G <- G + Q (R W^-1 G R') Q',  R <- (R W^-1 Q) R,
// A stays in the range of Q, and a step costs W, its LU and O(n^2 r).
// A step is done in two halves, H first: the step that converges skips the A, G half.
// The factors, the shift and the Cayley transform are in riccati_sda_start.cpp.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "dense_kernels.hpp"
#include "riccati_backends.hpp"
#include "riccati_sda_start.hpp"

namespace kestrel::solvers::detail {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// Dense steps look for a low-rank A once the relative change of H falls below this.
constexpr double kLookForLowRankA = 0.25;

// G goes dense once its rank passes n / 4, where factored steps stop paying off; H likewise,
// and H also goes dense with G (a dense step needs both dense).
void densify_when_full(Doubling& s) {
  const Index n = s.A.rows();
  if (s.g_factored && !keep_factored(s.g.rank(), n)) {
    s.G = s.g.dense();
    s.g_factored = false;
  }
  if (s.h_factored && !(s.g_factored && keep_factored(s.h.rank(), n))) {
    s.H = s.h.dense();
    s.h_factored = false;
  }
}

// ||F M F'||_F = ||R M R'||_F for F = Q R (QR of F, n x k): O(n k^2).
double factored_norm(const Matrix& F, const Matrix& M) {
  const Index k = F.cols();
  if (k == 0 || F.rows() == 0) return 0.0;
  const Matrix R = qr_triangular_factor(F);
  return product(R, false, product(M, false, R, true), false).norm();
}

// What the H half of a step leaves for its A, G half, and buffers kept across steps: each
// fresh n x n temporary costs its page faults again (about a quarter of a step at n = 400 on
// the machines measured).
// Dense: WAG = [A G] and then W^-1 [A G]: one dgetrs with 2n right-hand sides is about 30 %
// faster than two with n, and A W^-1 [A G] is one product; a step expected to be the last
// solves for W^-1 A only. Factored: C^-1 S, C^-1 S Z' and, with H factored, the new H as
// FH MH FH' before recompression.
// Low-rank A: G R' and (Q' H W^-1 Q) R, kept for the next W, which a step with A = Q R
// updates by its rank-r changes rather than forming it again.
struct StepBuffers {
  Matrix W, WAG, AWAG, T, Hnew;
  DenseLU w_lu;
  bool solved_g = false;   // WAG holds W^-1 G too
  bool w_updated = false;  // W already holds I + G H for the current G and H
  Matrix CS, CSZ, FH, MH;
  Matrix GR, CR;
};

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

// W = I + G H with G and H dense (symmetrized first), unless a low-rank A step has already
// updated it, and its LU; false when W is singular to working precision.
bool factor_w(Doubling& s, StepBuffers& b, double& rcond) {
  if (!b.w_updated) {
    symmetrize_in_place(s.G);
    symmetrize_in_place(s.H);
    gemm(1.0, s.G, false, s.H, false, 0.0, b.W);
    b.W.diagonal().array() += 1.0;
  }
  b.w_updated = false;
  b.w_lu.compute(b.W);
  rcond = b.w_lu.rcond();
  return rcond > kEps;
}

// H half with G and H dense: W = I + G H, W^-1 A (and W^-1 G when with_g), and
// Hnew = H + A' H W^-1 A (s.H keeps the old H).
bool dense_h_half(Doubling& s, StepBuffers& b, bool with_g, double& rcond) {
  const Index n = s.A.rows();
  if (!factor_w(s, b, rcond)) return false;
  b.WAG.resize(n, with_g ? 2 * n : n);  // no-op after the first step
  b.T.resize(n, n);
  b.WAG.leftCols(n) = s.A;
  if (with_g) b.WAG.rightCols(n) = s.G;
  b.w_lu.solve_in_place(b.WAG);  // W^-1 [A G]
  b.solved_g = with_g;
  gemm_blocks(1.0, s.H, false, b.WAG.leftCols(n), false, 0.0, b.T);  // H W^-1 A
  b.Hnew = s.H;
  add_symmetric_product(s.A, true, b.T, false, b.Hnew);  // H + A' H W^-1 A
  return true;
}

// A, G half with G dense: A <- A W^-1 A, G <- G + A W^-1 G A'.
void dense_ag_half(Doubling& s, StepBuffers& b) {
  const Index n = s.A.rows();
  if (!b.solved_g) {
    Matrix WG = s.G;
    b.w_lu.solve_in_place(WG);
    b.WAG.conservativeResize(n, 2 * n);
    b.WAG.rightCols(n) = WG;
  }
  gemm(1.0, s.A, false, b.WAG, false, 0.0, b.AWAG);                   // A W^-1 [A G]
  add_symmetric_product(b.AWAG.rightCols(n), false, s.A, true, s.G);  // G + A W^-1 G A'
  s.A = b.AWAG.leftCols(n);                                           // A W^-1 A
}

// H half with A = Q R (G, H dense): W^-1 Q (and W^-1 G R' when with_g) into b.WAG, and
// Hnew = H + R' (Q' H W^-1 Q) R.
bool low_rank_a_h_half(Doubling& s, StepBuffers& b, bool with_g, double& rcond) {
  if (!factor_w(s, b, rcond)) return false;
  const Index n = s.AQ.rows(), r = s.AQ.cols();
  b.WAG.resize(n, with_g ? 2 * r : r);
  b.WAG.leftCols(r) = s.AQ;
  if (with_g) {
    b.GR = product(s.G, false, s.AR, true);
    b.WAG.rightCols(r) = b.GR;
  }
  b.w_lu.solve_in_place(b.WAG);
  b.solved_g = with_g;
  Matrix HWQ(n, r);
  gemm_blocks(1.0, s.H, false, b.WAG.leftCols(r), false, 0.0, HWQ);  // H W^-1 Q
  Matrix core = product(s.AQ, true, HWQ, false);                      // Q' H W^-1 Q
  symmetrize_in_place(core);
  b.CR = product(core, false, s.AR, false);
  b.Hnew = s.H;
  add_symmetric_product(s.AR, true, b.CR, false, b.Hnew);
  return true;
}

// A, G half with A = Q R: G <- G + Q (R W^-1 G R') Q', R <- (R W^-1 Q) R, then R cut to
// its numerical rank (Q <- Q Z, R <- Z'R) where it has fallen.
void low_rank_a_ag_half(Doubling& s, StepBuffers& b, double tol) {
  const Index n = s.AQ.rows(), r = s.AQ.cols();
  if (!b.solved_g) {
    b.GR = product(s.G, false, s.AR, true);
    Matrix WGR = b.GR;
    b.w_lu.solve_in_place(WGR);
    b.WAG.conservativeResize(n, 2 * r);
    b.WAG.rightCols(r) = WGR;
  }
  const Matrix RW = product(s.AR, false, b.WAG, false);  // [R W^-1 Q, R W^-1 G R']
  Matrix core = RW.rightCols(r);
  symmetrize_in_place(core);
  const Matrix QM = product(s.AQ, false, core, false);
  add_symmetric_product(QM, false, s.AQ, true, s.G);
  // The next W = I + (G + dG)(H + dH) = W + G dH + dG Hnew, with dH = R' CR and
  // dG = QM Q': 6 n^2 r instead of 2 n^3, when r < n / 3.
  if (3 * r < n) {
    gemm(1.0, b.GR, false, b.CR, false, 1.0, b.W);
    gemm(1.0, QM, false, product(s.AQ, true, b.Hnew, false), false, 1.0, b.W);
    b.w_updated = true;
  }
  s.AR = product(Matrix(RW.leftCols(r)), false, s.AR, false);
  if (auto range = low_rank_range(s.AR, r, tol)) {
    s.AQ = product(s.AQ, false, range->Z, false);
    s.AR = std::move(range->P);
  }
}

// A = Q R when the sketch finds A of numerical rank below n / 3: a step with the factors
// then costs W, its LU and at most about as much again (a dense step: five times W).
// Returns the number of steps to wait before looking again: the doubling about squares A,
// so the share rho of the sketch's last direction goes to rho^2, rho^4, ...; the next look
// is due when that reaches the tolerance (CAREX 3.2 keeps A at full rank, rho = 1e-2: every
// third step).
int factor_a_when_low_rank(Doubling& s, double tol) {
  double last_share = 1.0;
  auto range = low_rank_range(s.A, s.A.rows() / 3, tol, &last_share);
  if (!range) {
    if (!(last_share > 0.0 && last_share < 1.0)) return 1;
    const double squarings = std::log2(std::log(0.25 * tol) / std::log(last_share));
    return std::clamp(static_cast<int>(std::ceil(squarings)), 1, 8);
  }
  s.AQ = std::move(range->Z);
  s.AR = std::move(range->P);
  s.A.resize(0, 0);
  s.a_factored = true;
  return 0;
}

// C = I + S U'HU from U'HU, its LU and C^-1 S (symmetric in exact arithmetic) into b.CS;
// false when C is singular to working precision.
bool woodbury_core(const SymmetricFactor& g, Matrix UHU, StepBuffers& b, double& rcond) {
  symmetrize_in_place(UHU);
  Matrix C = g.S.asDiagonal() * UHU;
  C.diagonal().array() += 1.0;
  const Eigen::PartialPivLU<Matrix> c_lu(C);
  rcond = lu_rcond(c_lu);
  if (!(rcond > kEps)) return false;
  b.CS = c_lu.solve(Matrix(g.S.asDiagonal()));
  symmetrize_in_place(b.CS);
  return true;
}

// H half with G = U S U' and H dense: Hnew = H + A'H A - Z C^-1 S Z' (Z = A'HU).
bool g_factored_h_half(Doubling& s, StepBuffers& b, double& rcond) {
  symmetrize_in_place(s.H);
  const Matrix HU = product(s.H, false, s.g.U, false);
  if (!woodbury_core(s.g, product(s.g.U, true, HU, false), b, rcond)) return false;
  const Matrix Z = product(s.A, true, HU, false);  // A'HU
  b.CSZ = product(b.CS, false, Z, true);           // C^-1 S Z'
  gemm(1.0, s.H, false, s.A, false, 0.0, b.T);     // H A
  b.Hnew = s.H;
  add_symmetric_product(s.A, true, b.T, false, b.Hnew);  // H + A'H A
  gemm(-1.0, Z, false, b.CSZ, false, 1.0, b.Hnew);       // - Z C^-1 S Z'
  return true;
}

// H half with G = U S U' and H = V T V': the new H as FH MH FH' (see the header comment),
// and its relative change.
bool factored_h_half(Doubling& s, StepBuffers& b, double& rcond, double& change) {
  const Matrix& V = s.h.U;
  const Index rh = V.cols();
  const Matrix TPhit = s.h.S.asDiagonal() * product(V, true, s.g.U, false);  // T Phi'
  const Matrix UV = product(s.g.U, true, V, false);                          // Phi
  if (!woodbury_core(s.g, product(UV, false, TPhit, false), b, rcond)) return false;
  const Matrix AtV = product(s.A, true, V, false);
  b.CSZ = product(product(b.CS, false, TPhit, true), false, AtV, true);  // C^-1 S Z'
  Matrix M2 = product(TPhit, false, product(b.CS, false, TPhit, true), false);
  M2 = Matrix(s.h.S.asDiagonal()) - M2;  // T - T Phi' C^-1 S Phi T
  symmetrize_in_place(M2);
  b.FH.resize(V.rows(), 2 * rh);
  b.FH.leftCols(rh) = V;
  b.FH.rightCols(rh) = AtV;
  b.MH = Matrix::Zero(2 * rh, 2 * rh);
  b.MH.topLeftCorner(rh, rh) = s.h.S.asDiagonal();
  b.MH.bottomRightCorner(rh, rh) = M2;
  change = factored_norm(AtV, M2) / std::max(factored_norm(b.FH, b.MH), 1e-300);
  return true;
}

// F M F' as a dense matrix.
Matrix dense_of(const Matrix& F, const Matrix& M) {
  Matrix D = product(F, false, product(M, false, F, true), false);
  symmetrize_in_place(D);
  return D;
}

// F M F' recompressed, unless its rank after recompression, predicted from the share the
// last one kept, would pass n / 4: then F M F' goes dense as it is (a recompression of
// 2r = 160 columns costs as much as a dense doubling step's LU and solve, and random
// systems keep about all of them). Returns whether it stayed factored.
bool recompress_or_densify(const Matrix& F, const Matrix& M, const SymmetricApply& partner,
                           SymmetricFactor& factor, Matrix& dense, double& kept) {
  const Index n = F.rows(), k = F.cols();
  if (!keep_factored(static_cast<Index>(kept * double(k)), n)) {
    dense = dense_of(F, M);
    return false;
  }
  factor = compress_symmetric(F, M, partner);
  kept = k > 0 ? double(factor.rank()) / double(k) : 1.0;
  return true;
}


// A, G half with G factored: A <- A A - (A U) C^-1 S Z', G <- [U, AU] diag(S, C^-1 S)
// [U, AU]', and with H factored the new H from FH MH FH'; each recompressed against the
// other. Whatever goes dense here leaves its factor; H goes dense with G, and a dense H
// is left in b.Hnew as in the other steps.
void factored_ag_half(Doubling& s, StepBuffers& b) {
  const Matrix& U = s.g.U;
  const Index n = U.rows(), r = U.cols();
  const Matrix AU = product(s.A, false, U, false);
  gemm(1.0, s.A, false, s.A, false, 0.0, b.T);    // A A
  gemm(-1.0, AU, false, b.CSZ, false, 1.0, b.T);  // - A U C^-1 S Z'
  std::swap(s.A, b.T);
  Matrix F(n, 2 * r);
  F.leftCols(r) = U;
  F.rightCols(r) = AU;
  Matrix M = Matrix::Zero(2 * r, 2 * r);
  M.topLeftCorner(r, r) = s.g.S.asDiagonal();
  M.bottomRightCorner(r, r) = b.CS;
  // Whether G stays factored decides first: H goes dense with it.
  if (!keep_factored(static_cast<Index>(s.g_kept * double(2 * r)), n)) {
    s.G = dense_of(F, M);
    s.g_factored = false;
    if (s.h_factored) b.Hnew = dense_of(b.FH, b.MH);
    s.h_factored = false;
    return;
  }
  if (!s.h_factored) {
    s.g_factored = recompress_or_densify(F, M, apply_of(b.Hnew), s.g, s.G, s.g_kept);
    return;
  }
  s.h_factored = recompress_or_densify(b.FH, b.MH, apply_of(F, M), s.h, b.Hnew, s.h_kept);
  s.g_factored = s.h_factored ? recompress_or_densify(F, M, apply_of(s.h), s.g, s.G, s.g_kept)
                              : recompress_or_densify(F, M, apply_of(b.Hnew), s.g, s.G, s.g_kept);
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
      stepped = !dense        ? g_factored_h_half(s, b, rcond)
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
