// W1 fit, spectral factorization: a polynomial in xi = w^2 with nonnegative values on the axis
// to the LHP sections of its spectral factor.
#include <algorithm>
#include <cmath>
#include <unsupported/Eigen/Polynomials>
#include <vector>

#include "w1_fit_backends.hpp"

namespace kestrel::weights::w1 {

// Roots of sum_i c_i xi^i mapped to the LHP spectral factor: s = -sqrt(-xi) (the LHP root of
// P(-s^2)). Complex pairs become (wn, zeta) sections, real roots real factors p = sqrt(|xi|)
// (xi > 0, a sign change of N on the axis, cannot be factored: the real factor of the same corner
// frequency is the nearest realizable start); reals are then paired up into quadratic sections.
// Missing roots (a negligible leading coefficient) are placed at the upper frequency bound.
void spectral_factor(const Vector& coefficients, int quads, int reals, const Problem& problem,
                     std::vector<double>& out) {
  const int degree = 2 * quads + reals;
  std::vector<double> real_roots;
  std::vector<Complex> pairs;
  int effective = degree;
  const double largest = coefficients.cwiseAbs().maxCoeff();
  while (effective > 0 && std::abs(coefficients(effective)) <= 1e-13 * largest) --effective;
  if (effective > 0) {
    Eigen::PolynomialSolver<double, Eigen::Dynamic> solver;
    solver.compute(coefficients.head(effective + 1));
    const auto& roots = solver.roots();
    for (Index i = 0; i < roots.size(); ++i) {
      const Complex xi = roots(i);
      if (std::abs(xi.imag()) <= 1e-9 * std::abs(xi)) {
        real_roots.push_back(std::sqrt(std::abs(xi.real())));
      } else if (xi.imag() > 0.0) {
        pairs.push_back(-std::sqrt(-xi));
      }
    }
  }
  const double far = problem.w(problem.w.size() - 1) * kFrequencySpread;
  while (static_cast<int>(real_roots.size() + 2 * pairs.size()) < degree) real_roots.push_back(far);
  std::sort(real_roots.begin(), real_roots.end());
  for (const Complex& s : pairs) {
    out.push_back(std::log(std::abs(s)));
    out.push_back(std::log(std::max(-s.real() / std::abs(s), problem.min_damping)));
  }
  std::size_t next = 0;
  for (int i = static_cast<int>(pairs.size()); i < quads; ++i, next += 2) {
    const double p1 = std::max(real_roots[next], 1e-300),
                 p2 = std::max(real_roots[next + 1], 1e-300);
    const double wn = std::sqrt(p1) * std::sqrt(p2);
    out.push_back(std::log(wn));
    out.push_back(std::log(std::max((p1 + p2) / (2.0 * wn), problem.min_damping)));
  }
  for (int i = 0; i < reals; ++i, ++next)
    out.push_back(std::log(std::max(real_roots[next], 1e-300)));
}

}  // namespace kestrel::weights::w1
