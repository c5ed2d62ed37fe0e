// W1 fit parameterization: theta = pole-zero sections in normalized units, ln |W(jw)| and its
// Jacobian, box bounds and gain normalization.
#include <algorithm>
#include <cmath>
#include <vector>

#include "w1_fit_backends.hpp"

namespace kestrel::weights::w1 {

// F_k = ln |W_hat(j w_k)| and, when J != nullptr, dF_k/dtheta into row k of J (row stride).
void log_magnitude(const Layout& layout, const double* theta, const Vector& w, double* F, double* J,
                   int stride) {
  const Index count = w.size();
  for (Index k = 0; k < count; ++k) {
    const double wk = w(k);
    double value = theta[0];
    double* row = J != nullptr ? J + k * stride : nullptr;
    if (row != nullptr) row[0] = 1.0;
    int at = 1;
    const auto quad = [&](double sign) {
      const double wn = std::exp(theta[at]), zeta = std::exp(theta[at + 1]);
      const double a = (wn - wk) * (wn + wk), b = 2.0 * zeta * wn * wk;
      const double m2 = a * a + b * b;
      value += sign * 0.5 * std::log(m2);
      if (row != nullptr) {
        row[at] = sign * (2.0 * wn * wn * a + b * b) / m2;
        row[at + 1] = sign * b * b / m2;
      }
      at += 2;
    };
    const auto real = [&](double sign) {
      const double p = std::exp(theta[at]);
      const double m2 = wk * wk + p * p;
      value += sign * 0.5 * std::log(m2);
      if (row != nullptr) row[at] = sign * p * p / m2;
      at += 1;
    };
    for (int i = 0; i < layout.zero_quads; ++i) quad(1.0);
    for (int i = 0; i < layout.zero_reals; ++i) real(1.0);
    for (int i = 0; i < layout.pole_quads; ++i) quad(-1.0);
    for (int i = 0; i < layout.pole_reals; ++i) real(-1.0);
    F[k] = value;
  }
}

// Box bounds on theta (ln g free).
void parameter_bounds(const Layout& layout, const Problem& problem, std::vector<double>& lower,
                      std::vector<double>& upper) {
  const double lw = std::log(problem.w(0) / kFrequencySpread);
  const double uw = std::log(problem.w(problem.w.size() - 1) * kFrequencySpread);
  const double lz = std::log(problem.min_damping), uz = std::log(kMaxDamping);
  lower.assign(static_cast<std::size_t>(layout.size()), -HUGE_VAL);
  upper.assign(static_cast<std::size_t>(layout.size()), HUGE_VAL);
  int at = 1;
  const auto quads = [&](int count) {
    for (int i = 0; i < count; ++i, at += 2) {
      lower[at] = lw;
      upper[at] = uw;
      lower[at + 1] = lz;
      upper[at + 1] = uz;
    }
  };
  const auto reals = [&](int count) {
    for (int i = 0; i < count; ++i, ++at) {
      lower[at] = lw;
      upper[at] = uw;
    }
  };
  quads(layout.zero_quads);
  reals(layout.zero_reals);
  quads(layout.pole_quads);
  reals(layout.pole_reals);
}

void clamp_to_bounds(const Layout& layout, const Problem& problem, std::vector<double>& theta) {
  std::vector<double> lower, upper;
  parameter_bounds(layout, problem, lower, upper);
  for (std::size_t i = 0; i < theta.size(); ++i)
    theta[i] = std::clamp(theta[i], lower[i], upper[i]);
}

// Sets ln g so that the grid constraints ln|W(jw_k)| >= ln e_k hold with kSafetyDb to spare;
// returns the max log excess over r (nepers).
double normalize_gain(const Layout& layout, const Problem& problem, std::vector<double>& theta) {
  const Index count = problem.w.size();
  std::vector<double> F(static_cast<std::size_t>(count));
  log_magnitude(layout, theta.data(), problem.w, F.data(), nullptr, 0);
  double shift = -HUGE_VAL;
  for (Index k = 0; k < count; ++k) shift = std::max(shift, problem.log_e(k) - F[k]);
  shift += kSafetyDb / kDbPerNeper;
  theta[0] += shift;
  double excess = -HUGE_VAL;
  for (Index k = 0; k < count; ++k) excess = std::max(excess, F[k] + shift - problem.log_r(k));
  return excess;
}

}  // namespace kestrel::weights::w1
