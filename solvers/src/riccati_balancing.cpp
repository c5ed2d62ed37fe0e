#include "riccati_balancing.hpp"

#include <algorithm>
#include <cmath>

namespace kestrel::solvers::detail {
namespace {

// A sweep accepts a new d_i only when it lowers the pair's norm by this factor (dgebal's 0.95).
constexpr double kImprovement = 0.95;
// |log2 d_i| stays below this: D^2 must not overflow X_s = D X D.
constexpr int kMaxExponent = 100;
constexpr int kMaxSweeps = 60;

}  // namespace

Vector symplectic_balancing(const Matrix& At, const Matrix& Gt, const Matrix& Qt) {
  const Index n = At.rows();
  Vector d = Vector::Ones(n);
  if (n == 0) return d;
  std::vector<int> exponent(static_cast<std::size_t>(n), 0);
  // Scaled entries, updated as d changes: A_s = D^-1 A D, G_s = D^-1 G D^-1, Q_s = D Q D.
  Matrix a = At.cwiseAbs(), g = Gt.cwiseAbs(), q = Qt.cwiseAbs();
  for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
    bool changed = false;
    for (Index i = 0; i < n; ++i) {
      // Row i and column n+i of the Hamiltonian scale by 1/f, column i and row n+i by f.
      const double a_col = a.col(i).sum() - a(i, i), a_row = a.row(i).sum() - a(i, i);
      const double q_off = q.col(i).sum() - q(i, i), g_off = g.row(i).sum() - g(i, i);
      const double grow = a_col + q_off, q_ii = q(i, i);      // times f (q_ii: f^2)
      const double shrink = a_row + g_off, g_ii = g(i, i);    // over f (g_ii: f^2)
      const double up = grow + q_ii, down = shrink + g_ii;
      if (!(up > 0.0) || !(down > 0.0)) continue;  // decoupled one way: nothing to balance
      const double before = up + down;
      int k = static_cast<int>(std::lround(0.5 * std::log2(down / up)));
      const int e = exponent[static_cast<std::size_t>(i)];
      k = std::clamp(k, -kMaxExponent - e, kMaxExponent - e);
      while (k != 0) {
        const double f = std::ldexp(1.0, k);
        const double after = grow * f + q_ii * f * f + shrink / f + g_ii / (f * f);
        if (after < kImprovement * before) break;
        k /= 2;
      }
      if (k == 0) continue;
      const double f = std::ldexp(1.0, k);
      exponent[static_cast<std::size_t>(i)] = e + k;
      a.col(i) *= f;
      a.row(i) /= f;
      q.col(i) *= f;
      q.row(i) *= f;
      g.col(i) /= f;
      g.row(i) /= f;
      changed = true;
    }
    if (!changed) break;
  }
  for (Index i = 0; i < n; ++i) d(i) = std::ldexp(1.0, exponent[static_cast<std::size_t>(i)]);
  return d;
}

bool balancing_is_worthwhile(const Vector& d) {
  if (d.size() == 0) return false;
  const double spread = d.maxCoeff() / d.minCoeff();
  return spread > std::ldexp(1.0, kBalanceMinSpreadBits);
}

RiccatiProblem balanced_problem(const RiccatiProblem& p, const Vector& d) {
  const Vector d_inv = d.cwiseInverse();
  RiccatiProblem s;
  s.A = d_inv.asDiagonal() * p.A * d.asDiagonal();
  s.Q = d.asDiagonal() * p.Q * d.asDiagonal();
  if (p.B.size() > 0 || p.B.rows() == p.A.rows()) s.B = d_inv.asDiagonal() * p.B;
  s.R = p.R;
  if (p.S.size() > 0) s.S = d.asDiagonal() * p.S;
  if (p.E.size() > 0) s.E = d_inv.asDiagonal() * p.E * d.asDiagonal();
  if (p.G.size() > 0) s.G = d_inv.asDiagonal() * p.G * d_inv.asDiagonal();
  return s;
}

}  // namespace kestrel::solvers::detail
