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
// products. Recompression drops the numerically negligible part of G, so its rank saturates
// on single-input chains (CAREX 4.2 at n = 400: about 30) and every step stays factored;
// random systems with m = n / 10 take two factored steps before G fills (docs/riccati.md).
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "dense_kernels.hpp"
#include "riccati_backends.hpp"

namespace kestrel::solvers::detail {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// Ag and V with a reciprocal condition number below this make the transform inaccurate.
constexpr double kShiftRcond = 1e-8;

// The doubling iteration from (A, G, H); H converges to Y. While `factored`, G is empty
// and g holds it.
struct Doubling {
  Matrix A, G, H;
  SymmetricFactor g;
  bool factored = false;
};

// Factored steps pay off while the rank r of G stays at most n / 4 (r at most doubles).
bool keep_factored(Index rank, Index n) { return 4 * rank <= n; }

// G goes dense once its rank passes n / 4, where factored steps stop paying off.
void densify_when_full(Doubling& s) {
  if (s.factored && !keep_factored(s.g.rank(), s.A.rows())) {
    s.G = s.g.dense();
    s.factored = false;
  }
}

// Gt = Bt R^-1 Bt' of the reduced form (Bt = E^-1 B) when m is small enough to start the
// doubling with G factored; `usable` is false in the G form and for m > n / 4.
struct InputFactor {
  Matrix Bt, Rinv;
  bool usable = false;
};

InputFactor input_factor(const RiccatiData& d) {
  InputFactor f;
  if (d.g_form || d.m == 0 || !keep_factored(d.m, d.n)) return f;
  f.Bt = d.has_e ? Matrix(d.E_lu.solve(d.B)) : d.B;
  f.Rinv = d.R.partialPivLu().solve(Matrix::Identity(d.m, d.m));
  symmetrize_in_place(f.Rinv);
  f.usable = true;
  return f;
}

// The Cayley-transformed CARE with shift gamma; false when At - gamma I or V is too ill
// conditioned for the transform to keep its digits. With a usable input factor, G0 =
// 2 gamma (Ag^-1 Bt) R^-1 (V^-1 Bt)' is kept factored (symmetrized over the 2m columns
// [Ag^-1 Bt, V^-1 Bt], whose span has rank m).
bool cayley_transform(const RiccatiData& d, double gamma, const InputFactor& factor, Doubling& s) {
  Matrix V = d.At;  // Ag = At - gamma I, then V = Ag + Gt Ag^-T Qt
  V.diagonal().array() -= gamma;
  const DenseLU ag_lu(V);
  if (!(ag_lu.rcond() > kShiftRcond)) return false;
  Matrix AgtQ = d.Qt;
  ag_lu.solve_in_place(AgtQ, true);  // Ag^-T Qt
  if (factor.usable) {
    const Matrix BtAgtQ = product(factor.Bt, true, AgtQ, false);
    gemm(1.0, factor.Bt, false, product(factor.Rinv, false, BtAgtQ, false), false, 1.0, V);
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
  gemm(2.0 * gamma, V_inv, true, AgtQ, true, 0.0, s.H);
  if (factor.usable) {
    const Index m = d.m;
    Matrix F(d.n, 2 * m);
    F.leftCols(m) = ag_lu.solve(factor.Bt);
    F.rightCols(m) = v_lu.solve(factor.Bt);
    Matrix M = Matrix::Zero(2 * m, 2 * m);
    M.topRightCorner(m, m) = gamma * factor.Rinv;
    M.bottomLeftCorner(m, m) = gamma * factor.Rinv;
    s.g = compress_symmetric(F, M, &s.H);
    s.factored = true;
    s.G.resize(0, 0);
  } else {
    // G0 = 2 gamma Ag^-1 (V^-1 Gt)' (Gt symmetric).
    s.G = v_lu.solve(d.Gt).transpose();
    ag_lu.solve_in_place(s.G);
    s.G *= 2.0 * gamma;
    s.factored = false;
  }
  return true;
}

// The Cayley shift. An eigenvalue t of the closed loop maps to (t + gamma) / (t - gamma), and
// the doubling error falls like max |(t + gamma) / (t - gamma)|^(2^k): for closed-loop
// eigenvalues of moduli in [t_min, t_max] the best real shift is near sqrt(t_min t_max).
// The Hamiltonian H = [At -Gt; -Qt -At'] has the eigenvalues +-t, so
// 1 / ||H^-1||_1 <~ t_min and t_max <= ||H||_1: gamma = ||H||_1 sqrt(rcond_1(H)), one LU of
// H and a 1-norm condition estimate (dgecon). On random systems with n = 400 this takes 11
// doubling steps where a norm-only shift takes 18.
double initial_shift(const RiccatiData& d) {
  const Index n = d.n;
  Matrix H(2 * n, 2 * n);
  H << d.At, -d.Gt, -d.Qt, -d.At.transpose();
  const double h1 = H.cwiseAbs().colwise().sum().maxCoeff();
  if (!(h1 > 0.0)) return 1.0;
  const double rc = DenseLU(std::move(H)).rcond();
  return h1 * std::sqrt(std::max(rc, kEps));
}


// Buffers of the dense doubling step, kept across steps: each fresh n x n temporary costs
// its page faults again (about a quarter of a step at n = 400 on the machines measured).
// WAG = [A G] and then W^-1 [A G]: one dgetrs with 2n right-hand sides is about 30 % faster
// than two with n, and A W^-1 [A G] is one product.
struct DenseStepBuffers {
  Matrix W, WAG, AWAG, T, Hnew;
  DenseLU w_lu;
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

// One doubling step with G dense; Hnew receives the new H (s.H keeps the old one).
bool dense_step(Doubling& s, DenseStepBuffers& b, double& rcond) {
  const Index n = s.A.rows();
  symmetrize_in_place(s.G);
  symmetrize_in_place(s.H);
  gemm(1.0, s.G, false, s.H, false, 0.0, b.W);  // W = I + G H
  b.W.diagonal().array() += 1.0;
  b.w_lu.compute(b.W);
  rcond = b.w_lu.rcond();
  if (!(rcond > kEps)) return false;
  b.WAG.resize(n, 2 * n);  // no-ops after the first step
  b.T.resize(n, n);
  b.WAG.leftCols(n) = s.A;
  b.WAG.rightCols(n) = s.G;
  b.w_lu.solve_in_place(b.WAG);                              // W^-1 [A G]
  gemm(1.0, s.A, false, b.WAG, false, 0.0, b.AWAG);          // A W^-1 [A G]
  gemm_blocks(1.0, s.H, false, b.WAG.leftCols(n), false, 0.0, b.T);  // H W^-1 A
  b.Hnew = s.H;
  add_symmetric_product(s.A, true, b.T, false, b.Hnew);                 // H + A' H W^-1 A
  add_symmetric_product(b.AWAG.rightCols(n), false, s.A, true, s.G);  // G + A W^-1 G A'
  s.A = b.AWAG.leftCols(n);                                            // A W^-1 A
  return true;
}

// One doubling step with G = U S U' (see the header comment); Hnew as in dense_step.
bool factored_step(Doubling& s, DenseStepBuffers& b, double& rcond) {
  const Matrix& U = s.g.U;
  const Index r = U.cols();
  symmetrize_in_place(s.H);
  const Matrix HU = product(s.H, false, U, false);
  Matrix C = product(U, true, HU, false);  // U'HU
  symmetrize_in_place(C);
  C = s.g.S.asDiagonal() * C;
  C.diagonal().array() += 1.0;  // I + S U'HU
  const Eigen::PartialPivLU<Matrix> c_lu(C);
  rcond = lu_rcond(c_lu);
  if (!(rcond > kEps)) return false;
  Matrix CS = c_lu.solve(Matrix(s.g.S.asDiagonal()));  // C^-1 S, symmetric in exact arithmetic
  symmetrize_in_place(CS);
  const Matrix Z = product(s.A, true, HU, false);  // A'HU
  const Matrix AU = product(s.A, false, U, false);
  const Matrix CSZ = product(CS, false, Z, true);  // C^-1 S Z'
  gemm(1.0, s.H, false, s.A, false, 0.0, b.T);     // H A
  b.Hnew = s.H;
  add_symmetric_product(s.A, true, b.T, false, b.Hnew);  // H + A'H A
  gemm(-1.0, Z, false, CSZ, false, 1.0, b.Hnew);  // - Z C^-1 S Z'
  gemm(1.0, s.A, false, s.A, false, 0.0, b.T);    // A A
  gemm(-1.0, AU, false, CSZ, false, 1.0, b.T);    // - A U C^-1 S Z'
  std::swap(s.A, b.T);
  Matrix F(U.rows(), 2 * r);
  F.leftCols(r) = U;
  F.rightCols(r) = AU;
  Matrix M = Matrix::Zero(2 * r, 2 * r);
  M.topLeftCorner(r, r) = s.g.S.asDiagonal();
  M.bottomRightCorner(r, r) = CS;
  s.g = compress_symmetric(F, M, &b.Hnew);
  return true;
}

}  // namespace

BackendOutput riccati_sda(const RiccatiData& d, const RiccatiOptions& options) {
  if (!d.has_reduced) return needs_reduced(d, "sda");
  BackendOutput out;
  const Index n = d.n;
  const InputFactor factor = input_factor(d);
  Doubling s;
  s.H = d.Qt;
  if (!d.discrete) {
    double gamma = initial_shift(d);
    bool found = false;
    for (int attempt = 0; attempt < 20 && !found; ++attempt, gamma *= 1.5)
      found = cayley_transform(d, gamma, factor, s);
    if (!found) {
      out.status = Status::not_converged;
      out.message = "sda: no Cayley shift gamma with At - gamma I and V well conditioned";
      return out;
    }
  } else {
    s.A = d.At;
    if (factor.usable) {
      s.g = compress_symmetric(factor.Bt, factor.Rinv, &s.H);
      s.factored = true;
    } else {
      s.G = d.Gt;
    }
  }
  densify_when_full(s);
  const double tolerance = 10.0 * double(n) * kEps;
  double change = std::numeric_limits<double>::infinity();
  bool converged = false;
  DenseStepBuffers buffers;
  for (int k = 0; k < options.max_iterations; ++k) {
    double rcond = 0.0;
    const bool stepped =
        s.factored ? factored_step(s, buffers, rcond) : dense_step(s, buffers, rcond);
    if (!stepped) return singular_step(k + 1, rcond);
    densify_when_full(s);
    const double new_change =
        (buffers.Hnew - s.H).norm() / std::max(buffers.Hnew.norm(), 1e-300);
    std::swap(s.H, buffers.Hnew);
    ++out.iterations;
    if (!std::isfinite(new_change)) break;
    if (new_change <= tolerance || (new_change >= change && change < 1e-8)) {
      converged = true;
      break;
    }
    // Quadratic convergence predicts the next change as new_change^3 / change^2; when that
    // is below the tolerance, the step would only confirm H. A dense step costs about three
    // residual evaluations, so the residual decides instead (a factored step costs about one).
    if (!s.factored && std::isfinite(change) &&
        new_change * (new_change / change) * (new_change / change) <= tolerance &&
        residual_meets(d, factor, s.H, options.target_residual)) {
      converged = true;
      break;
    }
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
