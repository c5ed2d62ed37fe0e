#include "kestrel/solvers/sparse_riccati.hpp"

#include <lapacke.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <sstream>

#include "kestrel/solvers/riccati.hpp"
#include "sparse_riccati_detail.hpp"

namespace kestrel::solvers {

std::string_view to_string(SparseRiccatiMethod method) {
  switch (method) {
    case SparseRiccatiMethod::radi:
      return "radi";
    case SparseRiccatiMethod::newton_adi:
      return "newton-adi";
    case SparseRiccatiMethod::dense:
      return "dense";
    case SparseRiccatiMethod::automatic:
      return "auto";
  }
  return "?";
}

SparseRiccatiMethod sparse_riccati_method_from_string(std::string_view name) {
  if (name == "radi") return SparseRiccatiMethod::radi;
  if (name == "newton-adi") return SparseRiccatiMethod::newton_adi;
  if (name == "dense") return SparseRiccatiMethod::dense;
  if (name == "auto") return SparseRiccatiMethod::automatic;
  throw_invalid("method",
                "expected radi, newton-adi, dense or auto, got \"" + std::string(name) + "\"");
}

std::string_view to_string(ShiftStrategy strategy) {
  switch (strategy) {
    case ShiftStrategy::hamiltonian:
      return "hamiltonian";
    case ShiftStrategy::projection:
      return "projection";
    case ShiftStrategy::heuristic:
      return "heuristic";
  }
  return "?";
}

ShiftStrategy shift_strategy_from_string(std::string_view name) {
  if (name == "hamiltonian") return ShiftStrategy::hamiltonian;
  if (name == "projection") return ShiftStrategy::projection;
  if (name == "heuristic") return ShiftStrategy::heuristic;
  throw_invalid("shifts",
                "expected hamiltonian, projection or heuristic, got \"" + std::string(name) + "\"");
}

namespace sparse_detail {

std::string num(double v) {
  std::ostringstream os;
  os.precision(3);
  os << v;
  return os.str();
}

Data::Data(const SparseRiccatiProblem& problem)
    : p(problem),
      n(problem.A.rows()),
      m(problem.B.cols()),
      q(problem.C.rows()),
      has_e(problem.E.size() != 0) {
  if (has_e) {
    E = problem.E;
  } else {
    E.resize(n, n);
    E.setIdentity();
  }
}

Matrix compress(const Matrix& G, double relative_tolerance) {
  if (G.cols() == 0) return G;
  Eigen::HouseholderQR<Matrix> qr(G);
  const Index k = std::min(G.rows(), G.cols());
  const Matrix R = qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
  Eigen::SelfAdjointEigenSolver<Matrix> eig(R * R.transpose());
  const Vector& lambda = eig.eigenvalues();  // ascending
  const double top = std::max(lambda(k - 1), 0.0);
  Index keep = 0;
  for (Index i = 0; i < k; ++i)
    if (lambda(i) > relative_tolerance * top) ++keep;
  Matrix small =
      eig.eigenvectors().rightCols(keep) * lambda.tail(keep).cwiseSqrt().asDiagonal();  // k x keep
  Matrix padded = Matrix::Zero(G.rows(), keep);
  padded.topRows(k) = small;
  return qr.householderQ() * padded;
}

Matrix orthonormal_basis(const Matrix& G) {
  if (G.cols() == 0) return G;
  Eigen::HouseholderQR<Matrix> qr(G);
  const Index k = std::min(G.rows(), G.cols());
  // Drop directions the columns barely span (rank-deficient blocks).
  const double top = qr.matrixQR().diagonal().cwiseAbs().maxCoeff();
  Index keep = 0;
  for (Index i = 0; i < k; ++i)
    if (std::abs(qr.matrixQR()(i, i)) > 1e-12 * top) ++keep;
  return qr.householderQ() * Matrix::Identity(G.rows(), k).leftCols(keep);
}

// Shifts from the Hamiltonian of the residual equation, projected onto span(U) (orthonormal):
// A_k' D E + E' D A_k - E' D B B' D E + R R' = 0 with A_k = A - B K'. In reduced coordinates
// (A^ = (U'EU)^-1 U'A_k U, B^ = (U'EU)^-1 U'B, R^ = U'R) its Hamiltonian is
// [A^, -B^B^'; -R^R^', -A^']. hamiltonian: the stable eigenvalue whose eigenvector has the
// largest lower half; projection: the eigenvalues of A^ (unstable ones reflected).
std::vector<Complex> projected_shifts(const Data& d, const Matrix& U, const Matrix& Kt,
                                      const Matrix& R, ShiftStrategy strategy) {
  const Index r = U.cols();
  if (r == 0) return {};
  const Matrix AU = d.p.A * U - d.p.B * (Kt.transpose() * U);
  const Matrix EU = d.has_e ? Matrix(d.E * U) : U;
  const Eigen::PartialPivLU<Matrix> Et(U.transpose() * EU);
  const Matrix Ah = Et.solve(U.transpose() * AU);
  std::vector<Complex> shifts;
  if (strategy != ShiftStrategy::hamiltonian) {
    Eigen::EigenSolver<Matrix> eig(Ah, false);
    if (eig.info() != Eigen::Success) return {};
    for (Index i = 0; i < r; ++i) {
      Complex z = eig.eigenvalues()(i);
      if (!std::isfinite(z.real()) || !std::isfinite(z.imag())) continue;
      if (z.real() > 0) z = Complex(-z.real(), z.imag());
      if (z.real() == 0) continue;
      if (z.imag() < 0) continue;  // the partner of a pair listed with positive imaginary part
      shifts.push_back(z);
    }
    // Largest magnitude first, as the projection sees the fast modes best.
    std::sort(shifts.begin(), shifts.end(),
              [](Complex a, Complex b) { return std::abs(a) > std::abs(b); });
    return shifts;
  }
  const Matrix Bh = Et.solve(U.transpose() * d.p.B);
  const Matrix Rh = U.transpose() * R;
  Matrix H(2 * r, 2 * r);
  H << Ah, -Bh * Bh.transpose(), -Rh * Rh.transpose(), -Ah.transpose();
  Eigen::EigenSolver<Matrix> eig(H, true);
  if (eig.info() != Eigen::Success) return {};
  double best = -1.0;
  Complex choice(0.0, 0.0);
  for (Index i = 0; i < 2 * r; ++i) {
    const Complex z = eig.eigenvalues()(i);
    if (!(z.real() < 0) || !std::isfinite(z.imag())) continue;
    const ComplexVector v = eig.eigenvectors().col(i);
    const double score = v.tail(r).norm() / std::max(v.norm(), 1e-300);
    if (score > best) {
      best = score;
      choice = z;
    }
  }
  if (best < 0) return {};
  if (choice.imag() < 0) choice = std::conj(choice);
  return {choice};
}

std::vector<Complex> penzl_selection(const std::vector<Complex>& candidates, int count) {
  // The whole candidate set, both members of each pair.
  std::vector<Complex> all;
  for (const Complex z : candidates) {
    all.push_back(z);
    if (z.imag() != 0.0) all.push_back(std::conj(z));
  }
  if (all.empty()) return {};
  // Largest |prod_{p in P} (z - p)/(z + p)| over z in all.
  auto worst = [&](const std::vector<Complex>& P, Complex* where) {
    double top = -1.0;
    for (const Complex z : all) {
      double f = 1.0;
      for (const Complex p : P) f *= std::abs((z - p) / (z + p));
      if (f > top) {
        top = f;
        if (where) *where = z;
      }
    }
    return top;
  };
  auto with_pair = [](std::vector<Complex> P, Complex z) {
    P.push_back(z);
    if (z.imag() != 0.0) P.push_back(std::conj(z));
    return P;
  };
  // First: the candidate (with its conjugate) whose worst ratio is smallest.
  Complex first = candidates.front();
  double best = std::numeric_limits<double>::infinity();
  for (const Complex z : candidates) {
    const double f = worst(with_pair({}, z), nullptr);
    if (f < best) {
      best = f;
      first = z;
    }
  }
  std::vector<Complex> chosen{first};
  std::vector<Complex> P = with_pair({}, first);
  // Then repeatedly the candidate where the current product is largest.
  while (static_cast<int>(P.size()) < count && P.size() < all.size()) {
    Complex z;
    if (worst(P, &z) <= 0.0) break;
    if (z.imag() < 0) z = std::conj(z);
    if (std::find(chosen.begin(), chosen.end(), z) != chosen.end()) break;
    chosen.push_back(z);
    P = with_pair(P, z);
  }
  return chosen;
}

}  // namespace sparse_detail

namespace {

using Clock = std::chrono::steady_clock;
using namespace sparse_detail;

// One RADI step with shift sigma on (R, K) in scalar type S (complex for complex shifts).
// Returns the Z block (n x q), false in *ok when the shifted matrix is singular.
template <typename S>
Eigen::Matrix<S, -1, -1> radi_step(const Data& d, const SparsePencil& pencil, Complex sigma,
                                   Eigen::Matrix<S, -1, -1>& R, Eigen::Matrix<S, -1, -1>& K,
                                   std::string& failure) {
  using M = Eigen::Matrix<S, -1, -1>;
  const Index n = d.n, m = d.m, q = R.cols();
  // (A' + sigma E')^-1 = ((A + conj(sigma) E)^H)^-1.
  const PencilFactorization f = pencil.factor(std::conj(sigma));
  if (!f.ok()) {
    failure = "A' + sigma E' with sigma = " + format_complex(sigma) + " is " + f.message();
    return M();
  }
  M rhs(n, q + m);
  rhs << R, K;
  f.solve_adjoint(rhs);
  const M BS = d.p.B.template cast<S>();
  // (A' + sigma E' - K B')^-1 R by Sherman-Morrison-Woodbury.
  M V = rhs.leftCols(q);
  if (m > 0) {
    const M YK = rhs.rightCols(m);
    const M capacitance = M::Identity(m, m) - BS.adjoint() * YK;
    V += YK * capacitance.partialPivLu().solve(BS.adjoint() * V);
  }
  const double two_re = -2.0 * sigma.real();
  V *= std::sqrt(two_re);
  const M VB = V.adjoint() * BS;  // q x m
  M Y = M::Identity(q, q) + (VB * VB.adjoint()) / two_re;
  const Eigen::LLT<M> llt(Y);
  if (llt.info() != Eigen::Success) {
    failure = "the RADI core matrix is not positive definite (shift " + format_complex(sigma) + ")";
    return M();
  }
  const M W = llt.solve(V.adjoint()).adjoint();  // V Y^-1
  const M EW = d.e_transpose_times(W);
  R += std::sqrt(two_re) * EW;
  if (m > 0) K += EW * VB;
  return llt.matrixL().solve(V.adjoint()).adjoint();  // V L^-H: (V L^-H)(V L^-H)^H = V Y^-1 V^H
}

double normalized_residual(const Matrix& R, double cc_norm) {
  return cc_norm > 0 ? (R.transpose() * R).norm() / cc_norm : 0.0;
}

void validate(const SparseRiccatiProblem& p) {
  const Index n = p.A.rows();
  if (p.A.cols() != n) {
    std::ostringstream os;
    os << "expected a square matrix, got " << p.A.rows() << " x " << p.A.cols();
    throw_invalid("A", os.str());
  }
  if (p.E.size() != 0 && (p.E.rows() != n || p.E.cols() != n)) {
    std::ostringstream os;
    os << "expected " << n << " x " << n << " (the size of A), got " << p.E.rows() << " x "
       << p.E.cols();
    throw_invalid("E", os.str());
  }
  if (p.B.rows() != n) {
    std::ostringstream os;
    os << "expected " << n << " rows (the size of A), got " << p.B.rows() << " x " << p.B.cols();
    throw_invalid("B", os.str());
  }
  if (p.C.cols() != n) {
    std::ostringstream os;
    os << "expected " << n << " columns (the size of A), got " << p.C.rows() << " x " << p.C.cols();
    throw_invalid("C", os.str());
  }
  require_finite(p.A, "A");
  require_finite(p.E, "E");
  require_finite(p.B, "B");
  require_finite(p.C, "C");
}

void solve_dense(const SparseRiccatiProblem& p, const Data& d, SparseRiccatiResult& r) {
  RiccatiProblem dense;
  dense.A = Matrix(p.A);
  dense.B = p.B;
  dense.Q = p.C.transpose() * p.C;
  dense.R = Matrix::Identity(d.m, d.m);
  if (d.has_e) dense.E = Matrix(p.E);
  RiccatiOptions options;
  options.estimate_condition = false;
  const RiccatiResult x = solve_care(dense, options);
  r.status = x.status;
  r.message = x.message;
  r.method = "dense(" + x.method + ")";
  r.iterations = x.iterations;
  if (x.X.size() == 0) return;
  r.K = x.K;
  const Matrix E = d.has_e ? Matrix(p.E) : Matrix::Identity(d.n, d.n);
  const Matrix AXE = dense.A.transpose() * x.X * E;
  const Matrix XE = x.X * E;
  const Matrix res = AXE + AXE.transpose() - XE.transpose() * p.B * p.B.transpose() * XE + dense.Q;
  const double cc = (p.C * p.C.transpose()).norm();
  r.relative_residual = cc > 0 ? res.norm() / cc : res.norm();
  // Z with Z Z' = X: eigenvectors of the (positive semidefinite) X.
  Eigen::SelfAdjointEigenSolver<Matrix> eig(x.X);
  const Vector& lambda = eig.eigenvalues();
  const double top = d.n > 0 ? std::max(lambda(d.n - 1), 0.0) : 0.0;
  Index keep = 0;
  for (Index i = 0; i < d.n; ++i)
    if (lambda(i) > 1e-15 * top) ++keep;
  r.rank = keep;
  r.Z = eig.eigenvectors().rightCols(keep) * lambda.tail(keep).cwiseSqrt().asDiagonal();
}

void solve_radi(const SparseRiccatiProblem& p, const Data& d, const SparsePencil& pencil,
                const SparseRiccatiOptions& options, SparseRiccatiResult& r) {
  const Index n = d.n, m = d.m;
  r.method = "radi";
  Matrix R = p.C.transpose();
  Matrix K = Matrix::Zero(n, m);  // E'XB, i.e. the transposed feedback
  std::vector<Matrix> blocks;
  const double cc_norm = (p.C * p.C.transpose()).norm();
  double residual = normalized_residual(R, cc_norm);
  std::deque<Complex> queue;
  Matrix basis = orthonormal_basis(R);  // projection space for the next shifts
  auto fail = [&](Status status, std::string message) {
    r.status = status;
    r.message = std::move(message);
  };
  r.status = Status::ok;
  while (residual > options.tolerance) {
    if (r.iterations >= options.max_iterations) {
      fail(Status::not_converged, "RADI: normalized residual " + num(residual) + " > tolerance " +
                                      num(options.tolerance) + " after " +
                                      std::to_string(r.iterations) + " steps");
      break;
    }
    if (queue.empty()) {
      std::vector<Complex> next = projected_shifts(d, basis, K, R, options.shifts);
      if (next.empty() && options.shifts == ShiftStrategy::hamiltonian)
        next = projected_shifts(d, basis, K, R, ShiftStrategy::projection);
      if (options.shifts == ShiftStrategy::heuristic)
        next = penzl_selection(next, options.heuristic_shifts);
      if (next.empty()) {
        fail(Status::not_converged,
             "RADI: no stable shift found in the projected closed loop (is A - BK stabilizable?)");
        break;
      }
      queue.assign(next.begin(), next.end());
    }
    const Complex sigma = queue.front();
    queue.pop_front();
    std::string failure;
    Matrix block;
    // Shifts this close to real are taken as real.
    if (std::abs(sigma.imag()) <= 1e-12 * std::abs(sigma)) {
      const Complex s(sigma.real(), 0.0);
      block = radi_step<double>(d, pencil, s, R, K, failure);
      r.shifts.push_back(s);
      ++r.iterations;
    } else {
      // The conjugate pair in complex arithmetic; its update of X (and so K) is real, and the
      // residual it leaves is real and of rank q: return to real factors.
      ComplexMatrix Rc = R.cast<Complex>(), Kc = K.cast<Complex>();
      ComplexMatrix b1 = radi_step<Complex>(d, pencil, sigma, Rc, Kc, failure);
      ComplexMatrix b2;
      if (failure.empty()) b2 = radi_step<Complex>(d, pencil, std::conj(sigma), Rc, Kc, failure);
      if (failure.empty()) {
        r.shifts.push_back(sigma);
        r.shifts.push_back(std::conj(sigma));
        r.iterations += 2;
        K = Kc.real();
        Matrix parts(n, 2 * Rc.cols());
        parts << Rc.real(), Rc.imag();
        R = compress(parts, 1e-14 * 1e-14);
        if (R.cols() > p.C.rows()) R = R.rightCols(p.C.rows()).eval();
        Matrix zparts(n, 2 * (b1.cols() + b2.cols()));
        zparts << b1.real(), b2.real(), b1.imag(), b2.imag();
        block = compress(zparts, 1e-14 * 1e-14);
      }
    }
    if (!failure.empty()) {
      fail(Status::singular, "RADI: " + failure);
      break;
    }
    residual = normalized_residual(R, cc_norm);
    r.residual_history.push_back(residual);
    if (!std::isfinite(residual) || !K.allFinite()) {
      fail(Status::not_converged, "RADI: the iteration diverged (non-finite residual at step " +
                                      std::to_string(r.iterations) + ")");
      break;
    }
    blocks.push_back(std::move(block));
    if (queue.empty() || options.shifts == ShiftStrategy::hamiltonian) {
      queue.clear();
      Index columns = 0, used = 0;
      for (auto it = blocks.rbegin(); it != blocks.rend() && used < options.shift_blocks;
           ++it, ++used)
        columns += it->cols();
      Matrix span(n, columns);
      Index at = columns;
      used = 0;
      for (auto it = blocks.rbegin(); it != blocks.rend() && used < options.shift_blocks;
           ++it, ++used) {
        at -= it->cols();
        span.middleCols(at, it->cols()) = *it;
      }
      basis = orthonormal_basis(span);
    }
  }
  r.relative_residual = residual;
  r.K = K.transpose();
  Index rank = 0;
  for (const Matrix& b : blocks) rank += b.cols();
  r.rank = rank;
  if (options.keep_factor || options.verify_residual) {
    r.Z.resize(n, rank);
    Index at = 0;
    for (const Matrix& b : blocks) {
      r.Z.middleCols(at, b.cols()) = b;
      at += b.cols();
    }
  }
}

}  // namespace

double low_rank_care_residual(const SparseRiccatiProblem& problem, const Matrix& Z) {
  validate(problem);
  const Data d(problem);
  require_shape(Z, d.n, Z.cols(), "Z");
  const Index r = Z.cols(), q = d.q, k = 2 * r + q;
  const double cc = (problem.C * problem.C.transpose()).norm();
  // Res = U M U', U = [A'Z, E'Z, C'], M = [0 I 0; I -Z'BB'Z 0; 0 0 I].
  Matrix U(d.n, k);
  U << problem.A.transpose() * Z, d.e_transpose_times(Z), problem.C.transpose();
  Matrix M = Matrix::Zero(k, k);
  const Matrix ZB = Z.transpose() * problem.B;
  M.block(0, r, r, r).setIdentity();
  M.block(r, 0, r, r).setIdentity();
  M.block(r, r, r, r) = -ZB * ZB.transpose();
  M.block(2 * r, 2 * r, q, q).setIdentity();
  const Index rows = std::min(d.n, k);
  Matrix Rf = Matrix::Zero(rows, k);
  if (rows > 0) {
    Vector tau(rows);
    const lapack_int info =
        LAPACKE_dgeqrf(LAPACK_COL_MAJOR, static_cast<lapack_int>(d.n), static_cast<lapack_int>(k),
                       U.data(), static_cast<lapack_int>(d.n), tau.data());
    if (info != 0) throw std::runtime_error("dgeqrf failed (info " + std::to_string(info) + ")");
    Rf = U.topRows(rows).triangularView<Eigen::Upper>();
  }
  const double res = (Rf * M * Rf.transpose()).norm();
  return cc > 0 ? res / cc : res;
}

SparseRiccatiResult solve_sparse_care(const SparseRiccatiProblem& problem,
                                      const SparseRiccatiOptions& options) {
  const auto start = Clock::now();
  SparseRiccatiResult r;
  r.verified_residual = std::numeric_limits<double>::quiet_NaN();
  try {
    validate(problem);
    if (!(options.tolerance > 0)) throw_invalid("tolerance", "expected a value > 0");
    if (options.max_iterations < 1) throw_invalid("max_iterations", "expected a value >= 1");
    if (options.shift_blocks < 1) throw_invalid("shift_blocks", "expected a value >= 1");
    if (options.max_newton_steps < 1) throw_invalid("max_newton_steps", "expected a value >= 1");
    if (options.heuristic_shifts < 1) throw_invalid("heuristic_shifts", "expected a value >= 1");
    if (options.closed_loop_eigenvalues < 1)
      throw_invalid("closed_loop_eigenvalues", "expected a value >= 1");
    if (options.initial_feedback.size() != 0) {
      require_shape(options.initial_feedback, problem.B.cols(), problem.A.rows(),
                    "initial_feedback");
      require_finite(options.initial_feedback, "initial_feedback");
    }
  } catch (const InvalidInput& e) {
    r.status = Status::invalid_input;
    r.message = e.what();
    return r;
  }
  const Data d(problem);
  const SparsePencil pencil(problem.A, problem.E);
  if (d.has_e) {
    const PencilFactorization e = pencil.factor_e();
    if (!e.ok()) {
      r.status = Status::invalid_input;
      r.message = "E: " + e.message() + "; the sparse CARE needs a nonsingular E";
      return r;
    }
  }
  const bool dense =
      options.method == SparseRiccatiMethod::dense ||
      (options.method == SparseRiccatiMethod::automatic && d.n < options.dense_crossover);
  if (dense) {
    solve_dense(problem, d, r);
    if (!options.keep_factor && !options.verify_residual) r.Z.resize(0, 0);
  } else if (options.method == SparseRiccatiMethod::newton_adi) {
    solve_newton_adi(d, pencil, options, r);
  } else {
    solve_radi(problem, d, pencil, options, r);
  }
  if (options.verify_residual && r.Z.rows() == d.n) {
    r.verified_residual = low_rank_care_residual(problem, r.Z);
  }
  r.closed_loop_margin = std::numeric_limits<double>::quiet_NaN();
  if (!options.check_closed_loop) r.closed_loop_method = "not checked";
  if (r.K.rows() == d.m && r.K.cols() == d.n && options.check_closed_loop) {
    r.closed_loop_margin = closed_loop_margin(d, pencil, r.K, options, &r.closed_loop_method);
    if (r.ok() && r.closed_loop_margin <= 0) {
      r.status = Status::no_stabilizing_solution;
      r.message = "the closed loop (A - B K, E) is not stable: max Re lambda = " +
                  num(-r.closed_loop_margin);
    }
  }
  if (!options.keep_factor) r.Z.resize(0, 0);
  r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return r;
}

}  // namespace kestrel::solvers
