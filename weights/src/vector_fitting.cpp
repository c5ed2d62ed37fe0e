#include "vector_fitting.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>

namespace kestrel::weights::detail {

namespace {

// |d~| outside [kSigmaLow, kSigmaHigh] makes the relaxed problem near-trivial; it is then re-solved
// with d~ fixed at the bound (Gustavsen 2006, as vectfit3's TOLlow / TOLhigh).
constexpr double kSigmaLow = 1e-18;
constexpr double kSigmaHigh = 1e18;
// Poles relocated beyond kFarPole times the top of the band are pulled back to that modulus: such a
// pole is a constant over the band, and a larger modulus only ruins the realization's
// conditioning (a spare real pole of order 7 on the three-mode data went to -2e19 rad/s and the
// realized model was 6e-4 off where the rational fit was 1e-15 off).
constexpr double kFarPole = 1e3;

// Basis functions at the points, one column per real unknown: 1/(s-a) for a real pole a;
// 1/(s-a) + 1/(s-a*) and j/(s-a) - j/(s-a*) for a pair.
ComplexMatrix basis(const PoleSet& poles, const ComplexVector& s) {
  ComplexMatrix phi(s.size(), poles.order());
  const Complex j(0.0, 1.0);
  for (Index k = 0; k < s.size(); ++k) {
    Index col = 0;
    for (double a : poles.real) phi(k, col++) = 1.0 / (s(k) - a);
    for (const Complex& a : poles.pairs) {
      const Complex u = 1.0 / (s(k) - a), v = 1.0 / (s(k) - std::conj(a));
      phi(k, col++) = u + v;
      phi(k, col++) = j * u - j * v;
    }
  }
  return phi;
}

// Least-squares solution of M x ~ b with unit-norm columns (the basis columns differ by orders
// of magnitude near lightly damped poles), by column-pivoting Householder QR.
Vector solve_scaled(Matrix M, const Vector& b) {
  Vector scale(M.cols());
  for (Index c = 0; c < M.cols(); ++c) {
    const double norm = M.col(c).norm();
    scale(c) = norm > 0.0 ? 1.0 / norm : 1.0;
    M.col(c) *= scale(c);
  }
  const Eigen::ColPivHouseholderQR<Matrix> qr(M);
  return qr.solve(b).cwiseProduct(scale);
}

// Complex rows [row_k] -> real rows [Re; Im] (the DC point's imaginary row is kept: 0 = 0 when
// the data are real there, which costs nothing).
Matrix real_rows(const ComplexMatrix& M) {
  Matrix R(2 * M.rows(), M.cols());
  R.topRows(M.rows()) = M.real();
  R.bottomRows(M.rows()) = M.imag();
  return R;
}

PoleSet sorted(PoleSet p) {
  std::sort(p.real.begin(), p.real.end());
  std::sort(p.pairs.begin(), p.pairs.end(), [](const Complex& a, const Complex& b) {
    return a.imag() != b.imag() ? a.imag() < b.imag() : a.real() < b.real();
  });
  return p;
}

// max_i |new_i - old_i| / |old_i| over the sorted sets; 1 when the structure changed (a pair
// split into two real poles or the converse).
double relative_change(const PoleSet& before, const PoleSet& after) {
  if (before.real.size() != after.real.size() || before.pairs.size() != after.pairs.size())
    return 1.0;
  double change = 0.0;
  const auto relative = [](Complex a, Complex b) {
    return std::abs(a - b) / std::max(std::abs(a), std::numeric_limits<double>::min());
  };
  for (std::size_t i = 0; i < before.real.size(); ++i)
    change = std::max(change, relative(before.real[i], after.real[i]));
  for (std::size_t i = 0; i < before.pairs.size(); ++i)
    change = std::max(change, relative(before.pairs[i], after.pairs[i]));
  return change;
}

// Real modal realization of sum_i c_i phi_i (see basis): A block diagonal, b = 1 or [2; 0].
void modal_blocks(const PoleSet& poles, Matrix& A, Vector& b) {
  const Index n = poles.order();
  A = Matrix::Zero(n, n);
  b = Vector::Zero(n);
  Index i = 0;
  for (double a : poles.real) {
    A(i, i) = a;
    b(i++) = 1.0;
  }
  for (const Complex& a : poles.pairs) {
    A(i, i) = a.real();
    A(i, i + 1) = a.imag();
    A(i + 1, i) = -a.imag();
    A(i + 1, i + 1) = a.real();
    b(i) = 2.0;
    i += 2;
  }
}

// One relocation: the zeros of sigma from the relaxed least-squares problem, unstable ones
// flipped into the left half-plane.
PoleSet relocate(const VectorFitProblem& problem, const PoleSet& poles) {
  const Index K = problem.s.size(), n = poles.order();
  const Index offset = n + (problem.direct_term ? 1 : 0);  // columns of p(s)
  const ComplexMatrix phi = basis(poles, problem.s);
  ComplexMatrix M(K, offset + n + 1);
  for (Index k = 0; k < K; ++k) {
    const double q = problem.weight(k);
    const Complex f = problem.f(k);
    M.row(k).head(n) = q * phi.row(k);
    if (problem.direct_term) M(k, n) = q;
    M.row(k).segment(offset, n) = -q * f * phi.row(k);
    M(k, offset + n) = -q * f;
  }
  // Relaxation: Re sum_k sigma(s_k) = K, scaled like the data rows (vectfit3).
  const double scale = (problem.weight.cwiseProduct(problem.f.cwiseAbs())).norm() / K;
  Matrix R = Matrix::Zero(2 * K + 1, M.cols());
  R.topRows(2 * K) = real_rows(M);
  for (Index c = 0; c < n; ++c) R(2 * K, offset + c) = scale * phi.col(c).sum().real();
  R(2 * K, offset + n) = scale * static_cast<double>(K);
  Vector rhs = Vector::Zero(2 * K + 1);
  rhs(2 * K) = scale * static_cast<double>(K);
  Vector x = solve_scaled(R, rhs);
  Vector sigma_residues = x.segment(offset, n);
  double sigma_direct = x(offset + n);

  if (!(std::abs(sigma_direct) >= kSigmaLow && std::abs(sigma_direct) <= kSigmaHigh)) {
    // Non-relaxed problem with d~ fixed: p - f sum c~ phi = f d~.
    sigma_direct = std::abs(sigma_direct) > kSigmaHigh ? std::copysign(kSigmaHigh, sigma_direct)
                                                       : std::copysign(kSigmaLow, sigma_direct);
    ComplexVector b(K);
    for (Index k = 0; k < K; ++k) b(k) = problem.weight(k) * problem.f(k) * sigma_direct;
    const Matrix fixed = real_rows(M.leftCols(offset + n));
    Vector rb(2 * K);
    rb << b.real(), b.imag();
    x = solve_scaled(fixed, rb);
    sigma_residues = x.segment(offset, n);
  }

  Matrix A;
  Vector b;
  modal_blocks(poles, A, b);
  const Matrix zeros_matrix = A - b * sigma_residues.transpose() / sigma_direct;
  const Eigen::EigenSolver<Matrix> eig(zeros_matrix, false);
  PoleSet next;
  const ComplexVector& values = eig.eigenvalues();
  const double far = kFarPole * problem.s.cwiseAbs().maxCoeff();
  for (Index i = 0; i < values.size(); ++i) {
    Complex z = values(i);
    if (std::abs(z) > far) z *= far / std::abs(z);
    const Complex flipped(-std::abs(z.real()), z.imag());  // pole flipping
    if (z.imag() == 0.0) {
      next.real.push_back(flipped.real());
    } else if (z.imag() > 0.0) {
      next.pairs.push_back(flipped);
    }
  }
  return sorted(next);
}

// Residues with the fit's poles: f ~ sum_i c_i phi_i + d (weighted real least squares).
void fit_residues(const VectorFitProblem& problem, VectorFit& fit) {
  const Index K = problem.s.size(), n = fit.poles.order();
  const ComplexMatrix phi = basis(fit.poles, problem.s);
  ComplexMatrix M(K, n + (problem.direct_term ? 1 : 0));
  ComplexVector b(K);
  for (Index k = 0; k < K; ++k) {
    const double q = problem.weight(k);
    M.row(k).head(n) = q * phi.row(k);
    if (problem.direct_term) M(k, n) = q;
    b(k) = q * problem.f(k);
  }
  Vector rb(2 * K);
  rb << b.real(), b.imag();
  const Vector x = solve_scaled(real_rows(M), rb);
  fit.residues = x.head(n);
  fit.direct = problem.direct_term ? x(n) : 0.0;
}

}  // namespace

PoleSet initial_poles(const VectorFitProblem& problem, int order) {
  const Index K = problem.s.size();
  double low = std::numeric_limits<double>::infinity(), high = 0.0;
  for (Index k = 0; k < K; ++k) {
    const double w = problem.s(k).imag();
    if (w > 0.0) low = std::min(low, w);
    high = std::max(high, w);
  }
  if (!(low < high)) low = high = std::max(high, 1.0);
  const std::size_t pairs = static_cast<std::size_t>(order / 2);

  // Resonance peaks: local maxima of |f| at least 6 dB above the minimum within half a decade on
  // either side, the most prominent first.
  std::vector<std::pair<double, double>> peaks;  // (prominence, w)
  for (Index k = 1; k + 1 < K; ++k) {
    const double m = std::abs(problem.f(k)), w = problem.s(k).imag();
    if (!(m >= std::abs(problem.f(k - 1)) && m > std::abs(problem.f(k + 1)))) continue;
    double floor = m;
    for (Index j = 0; j < K; ++j) {
      const double wj = problem.s(j).imag();
      if (wj >= w / std::sqrt(10.0) && wj <= w * std::sqrt(10.0))
        floor = std::min(floor, std::abs(problem.f(j)));
    }
    if (m >= 2.0 * floor) peaks.emplace_back(m / floor, w);
  }
  std::sort(peaks.begin(), peaks.end(), std::greater<>());
  PoleSet start;
  for (std::size_t i = 0; i < peaks.size() && i < pairs; ++i)
    start.pairs.emplace_back(-0.01 * peaks[i].second, peaks[i].second);
  const std::size_t spread = pairs - start.pairs.size();
  for (std::size_t i = 0; i < spread; ++i) {
    const double t = spread == 1 ? 0.5 : static_cast<double>(i) / static_cast<double>(spread - 1);
    const double w = low * std::pow(high / low, t);
    start.pairs.emplace_back(-0.01 * w, w);
  }
  if (order % 2 == 1) start.real.push_back(-std::sqrt(low * high));
  return sorted(start);
}

VectorFit vector_fit(const VectorFitProblem& problem, PoleSet start, int max_iterations,
                     double tolerance) {
  VectorFit current;
  current.poles = sorted(std::move(start));
  current.pole_change = 1.0;
  fit_residues(problem, current);
  VectorFit best = current;
  double best_error = weighted_error(problem, best);
  while (current.iterations < max_iterations) {
    PoleSet next = relocate(problem, current.poles);
    current.pole_change = relative_change(current.poles, next);
    current.poles = std::move(next);
    ++current.iterations;
    fit_residues(problem, current);
    current.converged = current.pole_change <= tolerance;
    const double error = weighted_error(problem, current);
    // Keep the best iterate: with more poles than the data need the spare ones wander, and the
    // last iterate, even a converged one (order 7 on the three-mode test data: 6e-4 where an
    // earlier iterate had 1e-15), can fit worse than an earlier one.
    if (!(error >= best_error)) {
      best = current;
      best_error = error;
    }
    if (current.converged) break;
  }
  best.iterations = current.iterations;
  best.pole_change = current.pole_change;
  best.converged = current.converged;
  return best;
}

ComplexVector evaluate(const VectorFit& fit, const ComplexVector& s) {
  return basis(fit.poles, s) * fit.residues.cast<Complex>() +
         ComplexVector::Constant(s.size(), fit.direct);
}

double weighted_error(const VectorFitProblem& problem, const VectorFit& fit) {
  return (problem.weight.cast<Complex>().cwiseProduct(evaluate(fit, problem.s) - problem.f)).norm();
}

lti::StateSpace modal_realization(const VectorFit& fit) {
  Matrix A;
  Vector b;
  modal_blocks(fit.poles, A, b);
  return lti::StateSpace(A, b, fit.residues.transpose(), Matrix::Constant(1, 1, fit.direct));
}

}  // namespace kestrel::weights::detail
