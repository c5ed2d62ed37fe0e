#include "riccati_sda_start.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>

#include "schur_kernels.hpp"

namespace kestrel::solvers::detail {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// Ag and V with a reciprocal condition number below this make the transform inaccurate.
constexpr double kShiftRcond = 1e-8;

// [F1, F2] [0 c I; c I 0] [F1, F2]' = c (F1 F2' + F2 F1'): the symmetric part of 2 c F1 F2'
// (F1, F2 n x k), as a factor and core for compress_symmetric.
std::pair<Matrix, Matrix> symmetric_pair(const Matrix& F1, const Matrix& F2, const Matrix& c) {
  const Index k = F1.cols();
  Matrix F(F1.rows(), 2 * k);
  F.leftCols(k) = F1;
  F.rightCols(k) = F2;
  Matrix M = Matrix::Zero(2 * k, 2 * k);
  M.topRightCorner(k, k) = c;
  M.bottomLeftCorner(k, k) = c;
  return {std::move(F), std::move(M)};
}

// With Gt = Bt R^-1 Bt' and Qt = L L' of low rank, ||H_w^-1||_1 is estimated without the
// 2n x 2n LU: H_w = D + P N' with D = diag(At, -At'), P = -[Bt 0; 0 L] and
// N' = [0 R^-1 Bt' / w; w L' 0], so H_w^-1 = D^-1 - D^-1 P K^-1 N' D^-1 with K = I + N' D^-1 P,
// applied to the estimator's vectors (dlacn2) at O(n^2) each after one LU of At (random
// systems at n = 400: 4 ms instead of 10, CAREX 4.2 2 ms instead of 9; the same gamma). Nullopt
// where At or K is too ill conditioned for the formula to keep the estimate's order of magnitude;
// the LU of H_w then decides.
std::optional<double> inverse_norm_low_rank(const RiccatiData& d, const InputFactor& input,
                                            const StateFactor& state, double w) {
  constexpr double kWoodburyRcond = 1e-8;
  if (!input.usable || !state.usable) return std::nullopt;
  const Index n = d.n, m = input.Bt.cols(), p = state.L.cols(), k = m + p;
  const DenseLU a_lu(d.At);
  if (!(a_lu.rcond() > kWoodburyRcond)) return std::nullopt;
  // D^-1 P = -[At^-1 Bt 0; 0 -At^-T L] and D^-T N = [0 At^-T L w; -At^-1 Bt R^-1 / w 0].
  const Matrix AiB = a_lu.solve(input.Bt), AitL = a_lu.solve(state.L, true);
  const Matrix BtRinv = input.Bt * input.Rinv / w;
  Matrix K = Matrix::Identity(k, k);  // I + N' D^-1 P
  K.topRightCorner(m, p) = input.Rinv * product(input.Bt, true, AitL, false) / w;
  K.bottomLeftCorner(p, m) = -w * product(state.L, true, AiB, false);
  const Eigen::PartialPivLU<Matrix> k_lu(K);
  if (!(lu_rcond(k_lu) > kWoodburyRcond)) return std::nullopt;
  const Matrix AiBRinv = a_lu.solve(BtRinv);
  // x <- H_w^-1 x or H_w^-T x, by halves x = [x1; x2].
  auto apply = [&](Matrix& x, bool transposed) {
    Matrix y1 = x.topRows(n), y2 = x.bottomRows(n);
    a_lu.solve_in_place(y1, transposed);
    a_lu.solve_in_place(y2, !transposed);
    y2 = -y2;  // y = D^-1 x or D^-T x
    Vector t(k);
    if (!transposed) {  // t = N' y, y -= D^-1 P K^-1 t
      t.head(m) = input.Rinv * (input.Bt.transpose() * y2) / w;
      t.tail(p) = w * (state.L.transpose() * y1);
      const Vector u = k_lu.solve(t);
      y1 += AiB * u.head(m);
      y2 -= AitL * u.tail(p);
    } else {  // t = P' y, y -= D^-T N K^-T t
      t.head(m) = -(input.Bt.transpose() * y1);
      t.tail(p) = -(state.L.transpose() * y2);
      const Vector u = k_lu.transpose().solve(t);
      y1 -= w * (AitL * u.tail(p));
      y2 += AiBRinv * u.head(m);
    }
    x.topRows(n) = y1;
    x.bottomRows(n) = y2;
  };
  return estimate_operator_norm1(2 * n, 1, apply);
}

}  // namespace

// Y -> H Y, Y -> F M F' Y and Y -> U S U' Y, as the partners of compress_symmetric.
SymmetricApply apply_of(const Matrix& H) {
  return [&H](const Matrix& Y) { return product(H, false, Y, false); };
}
SymmetricApply apply_of(const Matrix& F, const Matrix& M) {
  return [&F, &M](const Matrix& Y) {
    return product(F, false, product(M, false, product(F, true, Y, false), false), false);
  };
}
SymmetricApply apply_of(const SymmetricFactor& f) {
  return [&f](const Matrix& Y) { return f.apply(Y); };
}

InputFactor input_factor(const RiccatiData& d) {
  InputFactor f;
  if (d.g_form || d.m == 0 || !keep_factored(d.m, d.n)) return f;
  f.Bt = d.has_e ? Matrix(d.E_lu.solve(d.B)) : d.B;
  f.Rinv = d.R.partialPivLu().solve(Matrix::Identity(d.m, d.m));
  symmetrize_in_place(f.Rinv);
  f.usable = true;
  return f;
}

StateFactor state_factor(const RiccatiData& d, const InputFactor& input) {
  StateFactor f;
  if (!input.usable) return f;
  if (std::optional<Matrix> L = low_rank_psd_factor(d.Qt, d.n / 4)) {
    f.L = std::move(*L);
    f.usable = true;
  }
  return f;
}

// The Cayley-transformed CARE with shift gamma; false when At - gamma I or V is too ill
// conditioned for the transform to keep its digits. With a usable input factor, G0 =
// 2 gamma (Ag^-1 Bt) R^-1 (V^-1 Bt)' is kept factored (symmetrized over the 2m columns
// [Ag^-1 Bt, V^-1 Bt], whose span has rank m); with a usable state factor, H0 = 2 gamma
// (V^-T L)(Ag^-T L)' likewise.
bool cayley_transform(const RiccatiData& d, double gamma, const InputFactor& input,
                      const StateFactor& state, Doubling& s) {
  Matrix V = d.At;  // Ag = At - gamma I, then V = Ag + Gt Ag^-T Qt
  V.diagonal().array() -= gamma;
  const DenseLU ag_lu(V);
  if (!(ag_lu.rcond() > kShiftRcond)) return false;
  Matrix AgtQ = state.usable ? state.L : d.Qt;  // Ag^-T Qt, or Ag^-T L for Qt = L L'
  ag_lu.solve_in_place(AgtQ, true);
  if (input.usable) {
    Matrix core = product(input.Rinv, false, product(input.Bt, true, AgtQ, false), false);
    if (state.usable) core = product(core, false, state.L, true);
    gemm(1.0, input.Bt, false, core, false, 1.0, V);
  } else {
    gemm(1.0, d.Gt, false, AgtQ, false, 1.0, V);
  }
  const DenseLU v_lu(std::move(V));
  if (!(v_lu.rcond() > kShiftRcond)) return false;
  const Matrix V_inv = v_lu.inverse();
  s.A = (2.0 * gamma) * V_inv;
  s.A.diagonal().array() += 1.0;  // I + 2 gamma V^-1
  // H0 = 2 gamma V^-T (Ag^-T Qt)' (Qt symmetric): a product with the inverse at hand, which
  // is cheaper than a solve with n right-hand sides.
  if (!state.usable) gemm(2.0 * gamma, V_inv, true, AgtQ, true, 0.0, s.H);
  s.h_factored = false;
  if (!input.usable) {
    // G0 = 2 gamma Ag^-1 (V^-1 Gt)' (Gt symmetric).
    s.G = v_lu.solve(d.Gt).transpose();
    ag_lu.solve_in_place(s.G);
    s.G *= 2.0 * gamma;
    s.g_factored = false;
    return true;
  }
  const auto [FG, MG] =
      symmetric_pair(ag_lu.solve(input.Bt), v_lu.solve(input.Bt), gamma * input.Rinv);
  if (state.usable) {
    const Index r = state.L.cols();
    const auto [FH, MH] =
        symmetric_pair(product(V_inv, true, state.L, false), AgtQ, gamma * Matrix::Identity(r, r));
    s.h = compress_symmetric(FH, MH, apply_of(FG, MG));
    s.g = compress_symmetric(FG, MG, apply_of(s.h));
    s.h_factored = true;
    s.H.resize(0, 0);
  } else {
    s.g = compress_symmetric(FG, MG, apply_of(s.H));
  }
  s.g_factored = true;
  s.G.resize(0, 0);
  return true;
}

// The DARE's doubling starts from (At, Gt, Qt), factored where the factors are usable.
void dare_start(const RiccatiData& d, const InputFactor& input, const StateFactor& state,
                Doubling& s) {
  s.A = d.At;
  s.g_factored = input.usable;
  s.h_factored = state.usable;
  if (!input.usable) {
    s.G = d.Gt;
    s.H = d.Qt;
  } else if (state.usable) {
    const Matrix I = Matrix::Identity(state.L.cols(), state.L.cols());
    s.h = compress_symmetric(state.L, I, apply_of(input.Bt, input.Rinv));
    s.g = compress_symmetric(input.Bt, input.Rinv, apply_of(s.h));
  } else {
    s.H = d.Qt;
    s.g = compress_symmetric(input.Bt, input.Rinv, apply_of(s.H));
  }
}

// The Cayley shift. An eigenvalue t of the closed loop maps to (t + gamma) / (t - gamma), and
// the doubling error falls like max |(t + gamma) / (t - gamma)|^(2^k): for closed-loop
// eigenvalues of moduli in [t_min, t_max] the best real shift is near sqrt(t_min t_max).
// The Hamiltonian H = [At -Gt; -Qt -At'] has the eigenvalues +-t, so 1 / ||H^-1|| <= t_min
// and t_max <= ||H||, in the 1-norm to within the estimator's factor: one LU of H and a
// condition estimate (dgecon). On random systems with n = 400 this takes 11 doubling steps
// where a norm-only shift takes 18.
// Every symplectic scaling H_w = [At -Gt/w; -Qt w -At'] has the same eigenvalues; where Gt
// and Qt differ much in size (w = sqrt(||Gt||_F / ||Qt||_F) outside [1/4, 4]) the bounds are
// taken from the balanced one, whose 1-norm condition is not inflated by the imbalance
// (CAREX 4.3 scaled, n = 400: 18 -> 16 steps).
double initial_shift(const RiccatiData& d, const InputFactor& input, const StateFactor& state) {
  const Index n = d.n;
  const double g_norm = d.Gt.norm(), q_norm = d.Qt.norm();
  double w = (g_norm > 0.0 && q_norm > 0.0) ? std::sqrt(g_norm / q_norm) : 1.0;
  if (w <= 4.0 && w >= 0.25) w = 1.0;
  // ||H_w||_1 from the column sums of its blocks.
  const Vector left =
      d.At.cwiseAbs().colwise().sum().transpose() + w * d.Qt.cwiseAbs().colwise().sum().transpose();
  const Vector right =
      d.Gt.cwiseAbs().colwise().sum().transpose() / w + d.At.cwiseAbs().rowwise().sum();
  const double upper = n > 0 ? std::max(left.maxCoeff(), right.maxCoeff()) : 0.0;
  if (!(upper > 0.0)) return 1.0;
  double inverse_norm = 0.0;
  if (const std::optional<double> low_rank = inverse_norm_low_rank(d, input, state, w)) {
    inverse_norm = *low_rank;
  } else {
    Matrix H(2 * n, 2 * n);
    H << d.At, -d.Gt / w, -d.Qt * w, -d.At.transpose();
    const double rc = DenseLU(std::move(H)).rcond();
    inverse_norm = rc > 0.0 ? 1.0 / (rc * upper) : std::numeric_limits<double>::infinity();
  }
  const double lower = std::max(1.0 / inverse_norm, kEps * upper);
  return std::sqrt(lower * upper);
}

}  // namespace kestrel::solvers::detail
