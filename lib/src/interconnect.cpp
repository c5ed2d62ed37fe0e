#include "kestrel/lti/interconnect.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace kestrel::lti {

namespace {

// diag(X, Y) for arbitrary (possibly empty) blocks.
Matrix block_diagonal(const Matrix& X, const Matrix& Y) {
  Matrix M = Matrix::Zero(X.rows() + Y.rows(), X.cols() + Y.cols());
  M.topLeftCorner(X.rows(), X.cols()) = X;
  M.bottomRightCorner(Y.rows(), Y.cols()) = Y;
  return M;
}

Matrix stack_rows(const Matrix& X, const Matrix& Y) {
  Matrix M(X.rows() + Y.rows(), X.cols());
  M << X, Y;
  return M;
}

Matrix stack_cols(const Matrix& X, const Matrix& Y) {
  Matrix M(X.rows(), X.cols() + Y.cols());
  M << X, Y;
  return M;
}

bool are_default_names(const std::vector<std::string>& names, const std::string& prefix) {
  return names == default_names(prefix, static_cast<Index>(names.size()));
}

// Names of a stacked signal [a; b]: defaults are renumbered, anything else is kept.
std::vector<std::string> concat_names(const std::vector<std::string>& a,
                                      const std::vector<std::string>& b,
                                      const std::string& prefix) {
  if (are_default_names(a, prefix) && are_default_names(b, prefix)) {
    return default_names(prefix, static_cast<Index>(a.size() + b.size()));
  }
  std::vector<std::string> names = a;
  names.insert(names.end(), b.begin(), b.end());
  return names;
}

std::vector<std::string> head(const std::vector<std::string>& names, Index count) {
  return {names.begin(), names.begin() + count};
}

// "<what>: expected <quantity> = <expected> (<reason>), got <actual>".
[[noreturn]] void throw_size_mismatch(std::string_view what, std::string_view quantity,
                                      Index expected, std::string_view reason, Index actual) {
  std::ostringstream os;
  os << "expected " << quantity << " = " << expected << " (" << reason << "), got " << actual;
  throw_invalid(what, os.str());
}

double norm1(const Matrix& M) {
  return M.size() == 0 ? 0.0 : M.cwiseAbs().colwise().sum().maxCoeff();
}

// LU of a square matrix that must be well conditioned; `fail` formats the
// error. The reciprocal condition is measured against `term_scale`, the
// 1-norm of the terms M is formed from (default ||M||_1, i.e. the plain
// rcond): for a loop matrix L = I - D1 D2 this is 1 / (||L^-1|| (1 + ||D1 D2||)),
// the relative perturbation of D1 D2 that makes L singular. (The plain rcond
// of a 1 x 1 L is always 1, however close D1 D2 is to 1.)
template <typename FailMessage>
Eigen::PartialPivLU<Matrix> require_invertible(const Matrix& M, std::string_view what,
                                               FailMessage fail, double term_scale = -1.0) {
  Eigen::PartialPivLU<Matrix> lu;
  if (M.rows() == 0) return lu;
  lu.compute(M);
  const double norm = norm1(M);
  if (term_scale < 0.0) term_scale = norm;
  // rcond = 1 / (||M|| ||M^-1||); an exactly singular M gives rcond = 0.
  const double rcond = term_scale > 0.0 ? lu.rcond() * norm / term_scale : 0.0;
  if (!(rcond >= kWellPosedRcond)) {
    std::ostringstream os;
    os << fail() << " (rcond " << rcond << " < " << kWellPosedRcond << ")";
    throw_invalid(what, os.str());
  }
  return lu;
}

// lu.solve(rhs); empty right-hand sides (static gains, no inputs) are returned
// as they are, since Eigen's triangular solve dereferences their null data.
Matrix solve_or_empty(const Eigen::PartialPivLU<Matrix>& lu, const Matrix& rhs) {
  if (rhs.size() == 0) return rhs;
  return lu.solve(rhs);
}

// Closes u = K y around the last ncon inputs u and last nmeas outputs y of P:
//   y = C2 x + D21 w + D22 u,  u = CK xK + DK y
// => y = E (C2 x + D22 CK xK + D21 w), E = (I - D22 DK)^-1.
// `loop_label` names the loop matrix in the ill-posedness message.
StateSpace close_lower_loop(const StateSpace& P, const StateSpace& K, Index nmeas, Index ncon,
                            std::string_view what, std::string_view loop_label) {
  const Index n = P.num_states(), nk = K.num_states();
  const Index nw = P.num_inputs() - ncon, nz = P.num_outputs() - nmeas;
  const Matrix& A = P.A();
  const auto B1 = P.B().leftCols(nw), B2 = P.B().rightCols(ncon);
  const auto C1 = P.C().topRows(nz), C2 = P.C().bottomRows(nmeas);
  const auto D11 = P.D().topLeftCorner(nz, nw), D12 = P.D().topRightCorner(nz, ncon);
  const auto D21 = P.D().bottomLeftCorner(nmeas, nw);
  const auto D22 = P.D().bottomRightCorner(nmeas, ncon);

  const Matrix D22_DK = D22 * K.D();
  const Matrix loop = Matrix::Identity(nmeas, nmeas) - D22_DK;
  const auto lu = require_invertible(
      loop, what,
      [&] { return "ill-posed algebraic loop: " + std::string(loop_label) + " is singular"; },
      1.0 + norm1(D22_DK));

  // y = Yx [x; xK] + Yw w and u = Ux [x; xK] + Uw w.
  Matrix y_rhs_x(nmeas, n + nk);
  y_rhs_x << C2, D22 * K.C();
  const Matrix Yx = solve_or_empty(lu, y_rhs_x);
  const Matrix Yw = solve_or_empty(lu, Matrix(D21));
  Matrix Ux = K.D() * Yx;
  Ux.rightCols(nk) += K.C();
  const Matrix Uw = K.D() * Yw;

  Matrix Acl = block_diagonal(A, K.A());
  Acl.topRows(n) += B2 * Ux;
  Acl.bottomRows(nk) += K.B() * Yx;
  Matrix Bcl(n + nk, nw);
  Bcl << B1 + B2 * Uw, K.B() * Yw;
  Matrix Ccl = D12 * Ux;
  Ccl.leftCols(n) += C1;
  const Matrix Dcl = D11 + D12 * Uw;
  return StateSpace(std::move(Acl), std::move(Bcl), std::move(Ccl), Dcl, P.sample_time(),
                    head(P.input_names(), nw), head(P.output_names(), nz));
}

// Index of `name` in `names`; unknown or repeated names are rejected.
Index find_unique(const std::vector<std::string>& names, const std::string& name,
                  std::string_view what) {
  Index found = -1;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] != name) continue;
    if (found >= 0) throw_invalid(what, "name '" + name + "' is ambiguous (occurs twice)");
    found = static_cast<Index>(i);
  }
  if (found < 0) throw_invalid(what, "no signal named '" + name + "'");
  return found;
}

void require_index_range(const std::vector<Index>& indices, Index count, std::string_view what) {
  for (const Index i : indices) {
    if (i >= 0 && i < count) continue;
    std::ostringstream os;
    os << "expected indices in [0, " << count << "), got " << i;
    throw_invalid(what, os.str());
  }
}

}  // namespace

double loop_rcond(const Matrix& loop_gain) {
  require_square(loop_gain, "loop_gain");
  if (loop_gain.rows() == 0) return 1.0;
  const Matrix loop = Matrix::Identity(loop_gain.rows(), loop_gain.rows()) - loop_gain;
  const Eigen::PartialPivLU<Matrix> lu(loop);
  // Same measure as require_invertible with term_scale 1 + ||G||_1.
  const double rcond = lu.rcond() * norm1(loop) / (1.0 + norm1(loop_gain));
  return std::isfinite(rcond) ? rcond : 0.0;
}

StateSpace series(const StateSpace& g1, const StateSpace& g2) {
  require_same_sample_time(g1, g2, "series");
  if (g2.num_inputs() != g1.num_outputs()) {
    throw_size_mismatch("series", "inputs of g2", g1.num_outputs(), "outputs of g1",
                        g2.num_inputs());
  }
  const Index n1 = g1.num_states();
  Matrix A = block_diagonal(g1.A(), g2.A());
  A.bottomLeftCorner(g2.num_states(), n1) = g2.B() * g1.C();
  const Matrix B = stack_rows(g1.B(), g2.B() * g1.D());
  const Matrix C = stack_cols(g2.D() * g1.C(), g2.C());
  return StateSpace(std::move(A), B, C, g2.D() * g1.D(), g1.sample_time(), g1.input_names(),
                    g2.output_names());
}

StateSpace operator*(const StateSpace& g2, const StateSpace& g1) { return series(g1, g2); }

StateSpace parallel(const StateSpace& g1, const StateSpace& g2) {
  require_same_sample_time(g1, g2, "parallel");
  if (g1.num_inputs() != g2.num_inputs()) {
    throw_size_mismatch("parallel", "inputs of g2", g1.num_inputs(), "inputs of g1",
                        g2.num_inputs());
  }
  if (g1.num_outputs() != g2.num_outputs()) {
    throw_size_mismatch("parallel", "outputs of g2", g1.num_outputs(), "outputs of g1",
                        g2.num_outputs());
  }
  return StateSpace(block_diagonal(g1.A(), g2.A()), stack_rows(g1.B(), g2.B()),
                    stack_cols(g1.C(), g2.C()), g1.D() + g2.D(), g1.sample_time(), g1.input_names(),
                    g1.output_names());
}

StateSpace operator+(const StateSpace& g1, const StateSpace& g2) { return parallel(g1, g2); }

StateSpace operator-(const StateSpace& g1, const StateSpace& g2) { return parallel(g1, -g2); }

StateSpace operator-(const StateSpace& g) {
  return StateSpace(g.A(), g.B(), -g.C(), -g.D(), g.sample_time(), g.input_names(),
                    g.output_names());
}

StateSpace feedback(const StateSpace& g, const StateSpace& k, int sign) {
  if (sign != -1 && sign != 1) {
    throw_invalid("feedback", "expected sign -1 or +1, got " + std::to_string(sign));
  }
  require_same_sample_time(g, k, "feedback");
  const Index m = g.num_inputs(), p = g.num_outputs();
  if (k.num_inputs() != p) {
    throw_size_mismatch("feedback", "inputs of k", p, "outputs of g", k.num_inputs());
  }
  if (k.num_outputs() != m) {
    throw_size_mismatch("feedback", "outputs of k", m, "inputs of g", k.num_outputs());
  }
  // As a lower LFT: P maps [r; v] to [y; y] with u = r + sign v, v = k y. Its
  // D22 = sign Dg, so the loop matrix is I - sign Dg Dk.
  const double s = static_cast<double>(sign);
  const StateSpace P(g.A(), stack_cols(g.B(), s * g.B()), stack_rows(g.C(), g.C()),
                     stack_rows(stack_cols(g.D(), s * g.D()), stack_cols(g.D(), s * g.D())),
                     g.sample_time());
  StateSpace closed = close_lower_loop(P, k, p, m, "feedback", "I - sign*D1*D2");
  closed.set_input_names(g.input_names());
  closed.set_output_names(g.output_names());
  return closed;
}

StateSpace append(const StateSpace& g1, const StateSpace& g2) {
  require_same_sample_time(g1, g2, "append");
  return StateSpace(block_diagonal(g1.A(), g2.A()), block_diagonal(g1.B(), g2.B()),
                    block_diagonal(g1.C(), g2.C()), block_diagonal(g1.D(), g2.D()),
                    g1.sample_time(), concat_names(g1.input_names(), g2.input_names(), "u"),
                    concat_names(g1.output_names(), g2.output_names(), "y"));
}

StateSpace horzcat(const StateSpace& g1, const StateSpace& g2) {
  require_same_sample_time(g1, g2, "horzcat");
  if (g1.num_outputs() != g2.num_outputs()) {
    throw_size_mismatch("horzcat", "outputs of g2", g1.num_outputs(), "outputs of g1",
                        g2.num_outputs());
  }
  return StateSpace(block_diagonal(g1.A(), g2.A()), block_diagonal(g1.B(), g2.B()),
                    stack_cols(g1.C(), g2.C()), stack_cols(g1.D(), g2.D()), g1.sample_time(),
                    concat_names(g1.input_names(), g2.input_names(), "u"), g1.output_names());
}

StateSpace vertcat(const StateSpace& g1, const StateSpace& g2) {
  require_same_sample_time(g1, g2, "vertcat");
  if (g1.num_inputs() != g2.num_inputs()) {
    throw_size_mismatch("vertcat", "inputs of g2", g1.num_inputs(), "inputs of g1",
                        g2.num_inputs());
  }
  return StateSpace(block_diagonal(g1.A(), g2.A()), stack_rows(g1.B(), g2.B()),
                    block_diagonal(g1.C(), g2.C()), stack_rows(g1.D(), g2.D()), g1.sample_time(),
                    g1.input_names(), concat_names(g1.output_names(), g2.output_names(), "y"));
}

StateSpace lft_lower(const StateSpace& P, const StateSpace& K, Index nmeas, Index ncon) {
  require_same_sample_time(P, K, "lft_lower");
  if (nmeas < 0 || nmeas > P.num_outputs()) {
    std::ostringstream os;
    os << "expected nmeas in [0, " << P.num_outputs() << "] (outputs of P), got " << nmeas;
    throw_invalid("lft_lower", os.str());
  }
  if (ncon < 0 || ncon > P.num_inputs()) {
    std::ostringstream os;
    os << "expected ncon in [0, " << P.num_inputs() << "] (inputs of P), got " << ncon;
    throw_invalid("lft_lower", os.str());
  }
  if (K.num_inputs() != nmeas) {
    throw_size_mismatch("lft_lower", "inputs of K", nmeas, "nmeas", K.num_inputs());
  }
  if (K.num_outputs() != ncon) {
    throw_size_mismatch("lft_lower", "outputs of K", ncon, "ncon", K.num_outputs());
  }
  return close_lower_loop(P, K, nmeas, ncon, "lft_lower", "I - D22*DK");
}

StateSpace lft_upper(const StateSpace& P, const StateSpace& Delta, Index nz_delta, Index nw_delta) {
  require_same_sample_time(P, Delta, "lft_upper");
  const Index p = P.num_outputs(), m = P.num_inputs();
  if (nz_delta < 0 || nz_delta > p) {
    std::ostringstream os;
    os << "expected nz_delta in [0, " << p << "] (outputs of P), got " << nz_delta;
    throw_invalid("lft_upper", os.str());
  }
  if (nw_delta < 0 || nw_delta > m) {
    std::ostringstream os;
    os << "expected nw_delta in [0, " << m << "] (inputs of P), got " << nw_delta;
    throw_invalid("lft_upper", os.str());
  }
  if (Delta.num_inputs() != nz_delta) {
    throw_size_mismatch("lft_upper", "inputs of Delta", nz_delta, "nz_delta", Delta.num_inputs());
  }
  if (Delta.num_outputs() != nw_delta) {
    throw_size_mismatch("lft_upper", "outputs of Delta", nw_delta, "nw_delta", Delta.num_outputs());
  }
  // F_u(P, Delta) = F_l(P~, Delta) with P~ = P with its input and output
  // blocks swapped: inputs [w; w_delta], outputs [z; z_delta].
  std::vector<Index> outputs, inputs;
  for (Index i = nz_delta; i < p; ++i) outputs.push_back(i);
  for (Index i = 0; i < nz_delta; ++i) outputs.push_back(i);
  for (Index j = nw_delta; j < m; ++j) inputs.push_back(j);
  for (Index j = 0; j < nw_delta; ++j) inputs.push_back(j);
  return close_lower_loop(select(P, outputs, inputs), Delta, nz_delta, nw_delta, "lft_upper",
                          "I - D11*DDelta");
}

StateSpace inverse(const StateSpace& g) {
  const Index m = g.num_inputs(), p = g.num_outputs();
  if (m != p) {
    std::ostringstream os;
    os << "expected a square system (inputs = outputs), got " << p << " outputs x " << m
       << " inputs";
    throw_invalid("inverse", os.str());
  }
  const auto lu = require_invertible(g.D(), "inverse", [] { return std::string("D is singular"); });
  // u = D^-1 (y - C x)  =>  x' = (A - B D^-1 C) x + B D^-1 y.
  const Matrix Dinv_C = solve_or_empty(lu, g.C());
  const Matrix Dinv = solve_or_empty(lu, Matrix::Identity(m, m));
  return StateSpace(g.A() - g.B() * Dinv_C, g.B() * Dinv, -Dinv_C, Dinv, g.sample_time(),
                    g.output_names(), g.input_names());
}

StateSpace transpose(const StateSpace& g) {
  return StateSpace(g.A().transpose(), g.C().transpose(), g.B().transpose(), g.D().transpose(),
                    g.sample_time(), g.output_names(), g.input_names());
}

StateSpace similarity_transform(const StateSpace& g, const Matrix& T) {
  const Index n = g.num_states();
  require_shape(T, n, n, "T");
  require_finite(T, "T");
  const auto lu =
      require_invertible(T, "similarity_transform", [] { return std::string("T is singular"); });
  return StateSpace(solve_or_empty(lu, g.A() * T), solve_or_empty(lu, g.B()), g.C() * T, g.D(),
                    g.sample_time(), g.input_names(), g.output_names());
}

namespace {
// Bounds on the magnitude of an entry balance() creates: LAPACK dgebal's SFMIN2 = 2 SFMIN / eps
// and SFMAX2 = 1 / SFMIN2, far enough inside the normal range that a scaled entry keeps all
// its digits and later arithmetic on it has room.
constexpr double kSmallEntry =
    2.0 * std::numeric_limits<double>::min() / std::numeric_limits<double>::epsilon();
constexpr double kLargeEntry = 1.0 / kSmallEntry;
}  // namespace

BalanceResult balance(const StateSpace& g) {
  const Index n = g.num_states(), m = g.num_inputs(), p = g.num_outputs();
  // S = [A B; C 0]; only its first n rows and columns are scaled.
  Matrix S = Matrix::Zero(n + p, n + m);
  S.topLeftCorner(n, n) = g.A();
  S.topRightCorner(n, m) = g.B();
  S.bottomLeftCorner(p, n) = g.C();
  Vector scaling = Vector::Ones(n);

  // Off-diagonal 1-norms of column i of [A; C] and row i of [A B], summed directly (not as
  // ||col||_1 - |S_ii|: a diagonal entry 1e300 would cancel every off-diagonal one).
  const auto off_diagonal_norms = [&](Index i, double& c, double& r) {
    c = S.col(i).head(i).lpNorm<1>() + S.col(i).tail(n + p - i - 1).lpNorm<1>();
    r = S.row(i).head(i).lpNorm<1>() + S.row(i).tail(n + m - i - 1).lpNorm<1>();
  };
  // Smallest and largest nonzero magnitude off the diagonal of column i and row i.
  struct Range {
    double smallest = kLargeEntry, largest = 0.0;
  };
  const auto magnitude_range = [&](const auto& entries, Index skip) {
    Range range;
    for (Index k = 0; k < entries.size(); ++k) {
      const double x = std::abs(entries(k));
      if (k == skip || x == 0.0) continue;
      range.smallest = std::min(range.smallest, x);
      range.largest = std::max(range.largest, x);
    }
    return range;
  };
  const auto total_norm = [&] {
    double total = 0.0;
    for (Index i = 0; i < n; ++i) {
      double c = 0.0, r = 0.0;
      off_diagonal_norms(i, c, r);
      total += c + r;
    }
    return total;
  };

  BalanceResult result{g, scaling};
  result.norm_before = total_norm();
  // Keep every scaled entry representable: factors stay in [2^-kMaxExponent, 2^kMaxExponent].
  constexpr double kRadix = 2.0;
  constexpr int kMaxExponent = 500;
  const double max_factor = std::ldexp(1.0, kMaxExponent), min_factor = 1.0 / max_factor;
  constexpr int kMaxSweeps = 1000;  // Parlett-Reinsch terminates long before this
  bool changed = n > 0;
  while (changed && result.sweeps < kMaxSweeps) {
    changed = false;
    ++result.sweeps;
    for (Index i = 0; i < n; ++i) {
      double c = 0.0, r = 0.0;
      off_diagonal_norms(i, c, r);
      // A zero row or column cannot be balanced (the state is decoupled one way).
      if (c == 0.0 || r == 0.0) continue;
      // The column is multiplied and the row divided by f: both stay inside
      // [kSmallEntry, kLargeEntry] (as dgebal's SFMIN2/SFMAX2 bounds), so no entry
      // underflows or overflows and the scaling stays exact.
      const Range column = magnitude_range(S.col(i), i), row = magnitude_range(S.row(i), i);
      const double sum = c + r;
      double f = 1.0;
      // Find f = 2^k with r/2 <= c f^2 < 2 r, i.e. c*f and r/f within a factor 2.
      while (c < r / kRadix && scaling(i) * f < max_factor &&
             column.largest * f * kRadix <= kLargeEntry &&
             row.smallest / (f * kRadix) >= kSmallEntry) {
        f *= kRadix;
        c *= kRadix;
        r /= kRadix;
      }
      while (c >= r * kRadix && scaling(i) * f > min_factor &&
             column.smallest * f / kRadix >= kSmallEntry &&
             row.largest / f * kRadix <= kLargeEntry) {
        f /= kRadix;
        c /= kRadix;
        r *= kRadix;
      }
      if (c + r >= 0.95 * sum) continue;
      // x = T z: column i of [A; C] times f, row i of [A B] divided by f; A_ii is invariant
      // and is not scaled twice (A = diag(-1e300, -1) lost its -1 that way).
      const double diagonal = S(i, i);
      scaling(i) *= f;
      S.col(i) *= f;
      S.row(i) /= f;
      S(i, i) = diagonal;
      changed = true;
    }
  }
  result.norm_after = total_norm();
  result.scaling = scaling;
  result.system =
      StateSpace(S.topLeftCorner(n, n), S.topRightCorner(n, m), S.bottomLeftCorner(p, n), g.D(),
                 g.sample_time(), g.input_names(), g.output_names());
  return result;
}

StateSpace select(const StateSpace& g, const std::vector<Index>& output_indices,
                  const std::vector<Index>& input_indices) {
  require_index_range(output_indices, g.num_outputs(), "select: outputs");
  require_index_range(input_indices, g.num_inputs(), "select: inputs");
  const Index n = g.num_states();
  const Index p = static_cast<Index>(output_indices.size());
  const Index m = static_cast<Index>(input_indices.size());
  Matrix B(n, m), C(p, n), D(p, m);
  std::vector<std::string> inputs, outputs;
  for (Index j = 0; j < m; ++j) {
    B.col(j) = g.B().col(input_indices[j]);
    inputs.push_back(g.input_names()[input_indices[j]]);
  }
  for (Index i = 0; i < p; ++i) {
    C.row(i) = g.C().row(output_indices[i]);
    outputs.push_back(g.output_names()[output_indices[i]]);
    for (Index j = 0; j < m; ++j) D(i, j) = g.D()(output_indices[i], input_indices[j]);
  }
  return StateSpace(g.A(), std::move(B), std::move(C), std::move(D), g.sample_time(),
                    std::move(inputs), std::move(outputs));
}

StateSpace select_by_name(const StateSpace& g, const std::vector<std::string>& output_names,
                          const std::vector<std::string>& input_names) {
  std::vector<Index> outputs, inputs;
  for (const auto& name : output_names) {
    outputs.push_back(find_unique(g.output_names(), name, "select: outputs"));
  }
  for (const auto& name : input_names) {
    inputs.push_back(find_unique(g.input_names(), name, "select: inputs"));
  }
  return select(g, outputs, inputs);
}

}  // namespace kestrel::lti
