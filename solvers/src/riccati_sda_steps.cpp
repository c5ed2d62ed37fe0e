// The doubling steps of riccati_sda.cpp (declared in riccati_sda_steps.hpp).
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
#include "riccati_sda_steps.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace kestrel::solvers::detail {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// ||F M F'||_F = ||R M R'||_F for F = Q R (QR of F, n x k): O(n k^2).
double factored_norm(const Matrix& F, const Matrix& M) {
  const Index k = F.cols();
  if (k == 0 || F.rows() == 0) return 0.0;
  const Matrix R = qr_triangular_factor(F);
  return product(R, false, product(M, false, R, true), false).norm();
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

}  // namespace

void densify_when_full(Doubling& s) {
  const Index n = s.a_factored ? s.AQ.rows() : s.A.rows();
  if (s.g_factored && !keep_factored(s.g.rank(), n)) {
    s.G = s.g.dense();
    s.g_factored = false;
  }
  if (s.h_factored && !(s.g_factored && keep_factored(s.h.rank(), n))) {
    s.H = s.h.dense();
    s.h_factored = false;
  }
}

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
  Matrix core = product(s.AQ, true, HWQ, false);                     // Q' H W^-1 Q
  symmetrize_in_place(core);
  b.CR = product(core, false, s.AR, false);
  b.Hnew = s.H;
  add_symmetric_product(s.AR, true, b.CR, false, b.Hnew);
  return true;
}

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

}  // namespace kestrel::solvers::detail
