// Low-rank Newton-ADI with exact line search for the sparse CARE (sparse_riccati.hpp has the
// method; M.E.S.S. mess_lrnm / mess_lradi are the reference implementation).
//
// Notation: Kt = K' = E'XB (n x m) as in RADI; A_k = A - B Kt_k'. A symmetric low-rank matrix is
// P P' - N N' (LowRank). With N_k = X_new - X_k the Newton correction and L the ADI residual,
//   R(X_k + lambda N_k) = (1 - lambda) R(X_k) + lambda L - lambda^2 dK dK',  dK = Kt_new - Kt_k,
// which is what the line search minimizes and what the residual factors carry.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include "sparse_riccati_detail.hpp"

namespace kestrel::solvers::sparse_detail {
namespace {

struct LowRank {
  Matrix P, N;  // the matrix P P' - N N'
};

// An upper-triangular T with U = Q T (thin QR; T is min(n, s) x s), so that the Gram-based
// quantities of U's column groups are those of T's.
Matrix triangular_factor(const Matrix& U) {
  if (U.cols() == 0) return Matrix(0, 0);
  Eigen::HouseholderQR<Matrix> qr(U);
  const Index k = std::min(U.rows(), U.cols());
  return qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
}

// ||P P' - N N'||_F by one thin QR of [P, N]: O(n (columns)^2).
double frobenius(const LowRank& S) {
  const Index a = S.P.cols(), b = S.N.cols();
  if (a + b == 0) return 0.0;
  Matrix U(S.P.rows(), a + b);
  U << S.P, S.N;
  const Matrix T = triangular_factor(U);
  const Matrix core =
      T.leftCols(a) * T.leftCols(a).transpose() - T.rightCols(b) * T.rightCols(b).transpose();
  return core.norm();
}

LowRank compressed(LowRank S) {
  constexpr double kTolerance = 1e-28;  // on eigenvalues of G G': 1e-14 relative on the factor
  S.P = compress(S.P, kTolerance);
  S.N = compress(S.N, kTolerance);
  return S;
}

// argmin over lambda in (0, 2] of ||(1 - l) R_old + l L - l^2 V||_F, R_old = old.P old.P' -
// old.N old.N', L = W W', V = dK dK'. All three in one basis (QR of the stacked factors), then
// the quartic in lambda; its stationary points are the roots of a cubic (companion matrix).
double exact_line_search(const LowRank& old, const Matrix& W, const Matrix& dK) {
  const Index a = old.P.cols(), b = old.N.cols(), c = W.cols(), e = dK.cols();
  Matrix U(W.rows(), a + b + c + e);
  U << old.P, old.N, W, dK;
  const Matrix T = triangular_factor(U);
  auto gram = [&](Index at, Index cols) {
    return Matrix(T.middleCols(at, cols) * T.middleCols(at, cols).transpose());
  };
  const Matrix S0 = gram(0, a) - gram(a, b), SL = gram(a + b, c), SV = gram(a + b + c, e);
  const Matrix& P0 = S0;
  const Matrix P1 = SL - S0, P2 = -SV;
  auto dot = [](const Matrix& X, const Matrix& Y) { return X.cwiseProduct(Y).sum(); };
  const double c0 = dot(P0, P0), c1 = 2 * dot(P0, P1), c2 = dot(P1, P1) + 2 * dot(P0, P2),
               c3 = 2 * dot(P1, P2), c4 = dot(P2, P2);
  auto f = [&](double l) { return c0 + l * (c1 + l * (c2 + l * (c3 + l * c4))); };
  // f'(l) = c1 + 2 c2 l + 3 c3 l^2 + 4 c4 l^3.
  std::vector<double> candidates{2.0};
  const double d3 = 4 * c4, d2 = 3 * c3, d1 = 2 * c2, d0 = c1;
  const double scale = std::max({std::abs(d3), std::abs(d2), std::abs(d1), std::abs(d0)});
  if (std::abs(d3) > 1e-14 * scale) {
    Eigen::Matrix3d companion = Eigen::Matrix3d::Zero();
    companion(1, 0) = companion(2, 1) = 1.0;
    companion(0, 2) = -d0 / d3;
    companion(1, 2) = -d1 / d3;
    companion(2, 2) = -d2 / d3;
    const Eigen::Vector3cd roots = companion.eigenvalues();
    for (Index i = 0; i < 3; ++i)
      if (std::abs(roots(i).imag()) <= 1e-10 * std::max(1.0, std::abs(roots(i))))
        candidates.push_back(roots(i).real());
  } else if (std::abs(d2) > 1e-14 * scale) {
    const double disc = d1 * d1 - 4 * d2 * d0;
    if (disc >= 0) {
      candidates.push_back((-d1 + std::sqrt(disc)) / (2 * d2));
      candidates.push_back((-d1 - std::sqrt(disc)) / (2 * d2));
    }
  } else if (std::abs(d1) > 0) {
    candidates.push_back(-d0 / d1);
  }
  double best = 1.0, value = f(1.0);
  for (const double l : candidates)
    if (l > 0 && l <= 2 && f(l) < value) {
      value = f(l);
      best = l;
    }
  return best;
}

// X_old (1 - lambda) + X_new lambda as one factor. For lambda > 1 the combination is indefinite
// in form; its (negligible, near the solution) negative part is dropped.
Matrix combined_factor(const Matrix& Z_old, const Matrix& Z_new, double lambda) {
  if (lambda <= 1.0) {
    Matrix G(Z_new.rows(), Z_old.cols() + Z_new.cols());
    G << std::sqrt(1.0 - lambda) * Z_old, std::sqrt(lambda) * Z_new;
    return compress(G, 1e-28);
  }
  Matrix U(Z_new.rows(), Z_old.cols() + Z_new.cols());
  U << Z_old, Z_new;
  Eigen::HouseholderQR<Matrix> qr(U);
  const Index k = std::min(U.rows(), U.cols());
  const Matrix T = qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
  const Index a = Z_old.cols();
  const Matrix core = (1.0 - lambda) * T.leftCols(a) * T.leftCols(a).transpose() +
                      lambda * T.rightCols(U.cols() - a) * T.rightCols(U.cols() - a).transpose();
  Eigen::SelfAdjointEigenSolver<Matrix> eig(core);
  const Vector& mu = eig.eigenvalues();
  const double top = std::max(mu.maxCoeff(), 0.0);
  Index keep = 0;
  for (Index i = 0; i < k; ++i)
    if (mu(i) > 1e-28 * top) ++keep;
  Matrix small = eig.eigenvectors().rightCols(keep) * mu.tail(keep).cwiseSqrt().asDiagonal();
  Matrix padded = Matrix::Zero(U.rows(), keep);
  padded.topRows(k) = small;
  return qr.householderQ() * padded;
}

struct AdiResult {
  std::deque<Matrix> blocks;  // Z = [blocks...] (only the last few unless kept)
  Index columns = 0;          // of the whole Z
  Matrix Kt;                  // E' Z Z' B
  Matrix W;                   // residual factor: the Lyapunov residual is W W'
  double residual = 0.0;      // ||W'W||_F / ||C C'||_F
  std::string failure;        // set when the ADI could not reach the target
  Status status = Status::ok;
};

// LU factors of A' + p E' by shift. They do not depend on the feedback (B K enters by
// Sherman-Morrison-Woodbury), so a cycled shift set costs one numeric LU per shift for all
// Newton steps. Oldest entries go first beyond `capacity` (memory: nnz(L + U) per entry).
class FactorCache {
 public:
  FactorCache(const SparsePencil& pencil, std::size_t capacity)
      : pencil_(pencil), capacity_(capacity) {}
  const PencilFactorization& get(Complex p) {
    for (const auto& [shift, factor] : entries_)
      if (shift == p) return factor;
    if (capacity_ == 0 || entries_.size() >= capacity_) {
      if (!entries_.empty()) entries_.pop_front();
    }
    entries_.emplace_back(p, pencil_.factor(std::conj(p)));  // (A + conj(p) E)^H = A' + p E'
    return entries_.back().second;
  }

 private:
  const SparsePencil& pencil_;
  std::size_t capacity_;
  std::deque<std::pair<Complex, PencilFactorization>> entries_;
};

// (A_k' + p E')^-1 Y by the LU of A' + p E' and Sherman-Morrison-Woodbury for A_k' = A' - Kt B'.
template <typename S>
bool shifted_solve(const Data& d, FactorCache& factors, const Matrix& Kt, Complex p,
                   Eigen::Matrix<S, -1, -1>& Y, std::string& failure) {
  using M = Eigen::Matrix<S, -1, -1>;
  const PencilFactorization& f = factors.get(p);
  if (!f.ok()) {
    failure = "A' + p E' with p = " + format_complex(p) + " is " + f.message();
    return false;
  }
  const Index q = Y.cols(), m = d.m;
  M rhs(d.n, q + m);
  rhs << Y, Kt.template cast<S>();
  f.solve_adjoint(rhs);
  Y = rhs.leftCols(q);
  if (m > 0) {
    const M BS = d.p.B.template cast<S>();
    const M YK = rhs.rightCols(m);
    const M capacitance = M::Identity(m, m) - BS.adjoint() * YK;
    Y += YK * capacitance.partialPivLu().solve(BS.adjoint() * Y);
  }
  return true;
}

// Low-rank ADI for A_k' X E + E' X A_k + W W' = 0 (Kt: the current feedback) to
// ||residual||_F <= target ||C C'||_F. Projection: shifts from projecting onto the last blocks
// whenever the list runs out; heuristic: the given Penzl set `cycle`, used in turn (so the
// cached factorizations are reused). `basis` carries the projection space to the next step.
AdiResult lyapunov_adi(const Data& d, FactorCache& factors, const Matrix& Kt, Matrix W,
                       double target, double cc_norm, const SparseRiccatiOptions& options,
                       std::vector<Complex>& cycle, bool keep_blocks, Matrix& basis,
                       std::vector<Complex>& shifts_used) {
  AdiResult out;
  out.Kt = Matrix::Zero(d.n, d.m);
  const double w0 = (W.transpose() * W).norm();
  out.residual = (W.transpose() * W).norm() / cc_norm;
  std::deque<Complex> queue;
  int steps = 0;
  double cycle_start = out.residual;
  while (out.residual > target) {
    if (steps >= options.max_iterations) {
      out.status = Status::not_converged;
      out.failure = "the Lyapunov ADI reached " + std::to_string(steps) +
                    " steps at normalized residual " + num(out.residual) + " > " + num(target);
      break;
    }
    if (queue.empty()) {
      // A pass over the cycle that did not halve the residual: a new set from the latest blocks.
      if (!cycle.empty() && steps > 0 && out.residual > 0.5 * cycle_start)
        cycle = penzl_selection(projected_shifts(d, basis, Kt, W, ShiftStrategy::projection),
                                options.heuristic_shifts);
      cycle_start = out.residual;
      const std::vector<Complex> next =
          cycle.empty() ? projected_shifts(d, basis, Kt, W, ShiftStrategy::projection) : cycle;
      if (next.empty()) {
        out.status = Status::not_converged;
        out.failure = "no stable shift found in the projected closed loop";
        break;
      }
      queue.assign(next.begin(), next.end());
    }
    const Complex p = queue.front();
    queue.pop_front();
    Matrix block;
    if (std::abs(p.imag()) <= 1e-12 * std::abs(p)) {
      const double s = p.real();
      Matrix V = W;
      if (!shifted_solve<double>(d, factors, Kt, s, V, out.failure)) break;
      W -= 2.0 * s * d.e_transpose_times(V);
      block = std::sqrt(-2.0 * s) * V;
      shifts_used.push_back(Complex(s, 0.0));
      steps += 1;
    } else {
      // The pair p, conj(p) in one real update (Benner-Kuerschner-Saak 2013, Alg. 3).
      ComplexMatrix V = W.cast<Complex>();
      if (!shifted_solve<Complex>(d, factors, Kt, p, V, out.failure)) break;
      const double gamma = 2.0 * std::sqrt(-p.real()), delta = p.real() / p.imag();
      const Matrix Vr = V.real() + delta * V.imag();
      W += gamma * gamma * d.e_transpose_times(Vr);
      block.resize(d.n, 2 * V.cols());
      block << gamma * Vr, gamma * std::sqrt(delta * delta + 1.0) * V.imag();
      shifts_used.push_back(p);
      shifts_used.push_back(std::conj(p));
      steps += 2;
    }
    out.Kt += d.e_transpose_times(block) * (block.transpose() * d.p.B);
    out.columns += block.cols();
    out.blocks.push_back(std::move(block));
    // Without Z only the projection space is needed: memory O(n (p + m)) per kept block.
    if (!keep_blocks && static_cast<int>(out.blocks.size()) > options.shift_blocks)
      out.blocks.pop_front();
    const double w = (W.transpose() * W).norm();
    out.residual = w / cc_norm;
    if (!std::isfinite(w) || w > 1e8 * w0) {
      out.status = Status::unstable;
      out.failure = "the Lyapunov ADI diverged (residual grew from " + num(w0 / cc_norm) + " to " +
                    num(out.residual) + "): A - B K is probably not stable";
      break;
    }
    if (queue.empty()) {
      Index columns = 0, used = 0;
      for (auto it = out.blocks.rbegin(); it != out.blocks.rend() && used < options.shift_blocks;
           ++it, ++used)
        columns += it->cols();
      Matrix span(d.n, columns);
      Index at = columns;
      used = 0;
      for (auto it = out.blocks.rbegin(); it != out.blocks.rend() && used < options.shift_blocks;
           ++it, ++used) {
        at -= it->cols();
        span.middleCols(at, it->cols()) = *it;
      }
      basis = orthonormal_basis(span);
    }
  }
  if (!out.failure.empty() && out.status == Status::ok) out.status = Status::singular;
  out.W = std::move(W);
  return out;
}

Matrix stacked(const std::deque<Matrix>& blocks, Index n) {
  Index columns = 0;
  for (const Matrix& b : blocks) columns += b.cols();
  Matrix Z(n, columns);
  Index at = 0;
  for (const Matrix& b : blocks) {
    Z.middleCols(at, b.cols()) = b;
    at += b.cols();
  }
  return Z;
}

}  // namespace

void solve_newton_adi(const Data& d, const SparsePencil& pencil,
                      const SparseRiccatiOptions& options, SparseRiccatiResult& r) {
  const SparseRiccatiProblem& p = d.p;
  r.method = "newton-adi";
  r.status = Status::ok;
  const bool given_k0 = options.initial_feedback.size() != 0;
  Matrix Kt = given_k0 ? Matrix(options.initial_feedback.transpose()) : Matrix::Zero(d.n, d.m);
  // Newton-ADI (unlike RADI) needs a stable A - B K_0: check it first where it is affordable.
  {
    std::string how;
    const double margin = closed_loop_margin(d, pencil, Kt.transpose(), options, &how);
    if (margin <= 0) {
      r.status = Status::unstable;
      r.message = std::string("Newton-ADI needs a stable A - B K0") +
                  (given_k0 ? "" : " (K0 = 0: A itself)") +
                  ": max Re lambda(A - B K0, E) = " + num(-margin) + " >= 0 (" + how +
                  "); give a stabilizing initial_feedback or use radi";
      return;
    }
  }
  const double cc_norm = (p.C * p.C.transpose()).norm();
  if (cc_norm == 0) {
    // C = 0: X = 0 solves the equation and K = 0 (A - B K0 stable needs no more).
    r.K = Matrix::Zero(d.m, d.n);
    r.relative_residual = 0.0;
    return;
  }
  const bool need_factor = options.keep_factor || options.verify_residual;
  // R(X_0): X_0 = 0 gives C'C; with a given K_0 there is no X_0, so no line search on step 1.
  LowRank residual_factors{p.C.transpose(), Matrix(d.n, 0)};
  double residual = given_k0 ? std::numeric_limits<double>::infinity() : 1.0;
  Matrix Z(d.n, 0);
  Matrix basis = orthonormal_basis(Matrix(p.C.transpose()));
  bool inexact = options.inexact_newton;
  // Heuristic shifts: a Penzl set from the projection onto the last ADI blocks, chosen at Newton
  // steps 1 and 2 (step 1 only sees span C') and kept while each pass over it halves the ADI
  // residual, so its factorizations are reused. Projection (the default): new Ritz values
  // whenever they run out (measured faster on rail: the kept sets stagnate).
  const bool heuristic = options.shifts == ShiftStrategy::heuristic;
  FactorCache factors(pencil, heuristic ? static_cast<std::size_t>(options.heuristic_shifts) : 1);
  std::vector<Complex> cycle;
  Index last_rank = 0;  // columns of the last Lyapunov solution (the rank when Z is not kept)
  constexpr double kForcing = 0.1, kDecrease = 1e-4;  // eta_k = 0.1 min(1, res_k); Armijo alpha
  while (residual > options.tolerance) {
    if (r.newton_steps >= options.max_newton_steps) {
      r.status = Status::not_converged;
      r.message = "Newton-ADI: normalized residual " + num(residual) + " > tolerance " +
                  num(options.tolerance) + " after " + std::to_string(r.newton_steps) +
                  " Newton steps";
      break;
    }
    // Unknown residual (step 1 from a given K_0): the forcing of a residual 1.
    const double known = std::isfinite(residual) ? residual : 1.0;
    const double target =
        inexact ? std::max(0.1 * options.tolerance, kForcing * std::min(1.0, known) * known)
                : 0.1 * options.tolerance;
    Matrix W(d.n, d.q + d.m);
    W << p.C.transpose(), Kt;
    if (heuristic && (r.newton_steps < 2 || cycle.empty()))
      cycle = penzl_selection(projected_shifts(d, basis, Kt, W, ShiftStrategy::projection),
                              options.heuristic_shifts);
    AdiResult adi = lyapunov_adi(d, factors, Kt, std::move(W), target, cc_norm, options, cycle,
                                 need_factor, basis, r.shifts);
    ++r.newton_steps;
    r.iterations = static_cast<int>(r.shifts.size());
    if (!adi.failure.empty()) {
      r.status = adi.status;
      r.message = "Newton-ADI step " + std::to_string(r.newton_steps) + ": " + adi.failure;
      break;
    }
    const Matrix dK = adi.Kt - Kt;
    LowRank next{adi.W, dK};
    double next_residual = frobenius(next) / cc_norm;
    double lambda = 1.0;
    const bool increased = r.newton_steps == 1 ? next_residual > 1.0 : next_residual > residual;
    if (increased && std::isfinite(residual)) {
      lambda = exact_line_search(residual_factors, adi.W, dK);
      // (1 - l) R_old + l L - l^2 V as P P' - N N'.
      const double s = std::sqrt(std::abs(1.0 - lambda)), t = std::sqrt(lambda);
      const LowRank& o = residual_factors;
      Matrix P(d.n, 0), N(d.n, 0);
      if (lambda <= 1.0) {
        P.resize(d.n, o.P.cols() + adi.W.cols());
        P << s * o.P, t * adi.W;
        N.resize(d.n, o.N.cols() + dK.cols());
        N << s * o.N, lambda * dK;
      } else {
        P.resize(d.n, o.N.cols() + adi.W.cols());
        P << s * o.N, t * adi.W;
        N.resize(d.n, o.P.cols() + dK.cols());
        N << s * o.P, lambda * dK;
      }
      next = compressed(LowRank{std::move(P), std::move(N)});
      next_residual = frobenius(next) / cc_norm;
      if (!(next_residual < (1.0 - kDecrease * lambda) * residual)) {
        if (!inexact) {
          r.status = Status::not_converged;
          r.message = "Newton-ADI: insufficient decrease with line search at step " +
                      std::to_string(r.newton_steps) + " (residual " + num(next_residual) +
                      " after " + num(residual) + ")";
          break;
        }
        inexact = false;  // as M.E.S.S.: continue with exact ADI solves
      }
    }
    r.step_sizes.push_back(lambda);
    Kt += lambda * dK;
    last_rank = adi.columns;
    if (need_factor) {
      Matrix Z_new = stacked(adi.blocks, d.n);
      Z = lambda == 1.0 ? std::move(Z_new) : combined_factor(Z, Z_new, lambda);
    }
    residual_factors = compressed(std::move(next));
    residual = next_residual;
    r.residual_history.push_back(residual);
    if (!std::isfinite(residual) || !Kt.allFinite()) {
      r.status = Status::not_converged;
      r.message = "Newton-ADI: the iteration diverged (non-finite residual at Newton step " +
                  std::to_string(r.newton_steps) + ")";
      break;
    }
  }
  r.relative_residual = residual;
  r.K = Kt.transpose();
  if (need_factor) {
    // The ADI factor has (p + m) columns per step, more than its numerical rank: compress once.
    r.Z = compress(Z, 1e-28);
    r.rank = r.Z.cols();
  } else {
    r.rank = last_rank;
  }
}

}  // namespace kestrel::solvers::sparse_detail
