// W1 fit, polish starts that need no solver: the neutral start, the warm start of order n + 1
// from order n, the notch start of order n + 2 from order n, and the start from the data's
// resonances and antiresonances.
#include <algorithm>
#include <cmath>
#include <vector>

#include "w1_fit_backends.hpp"

namespace kestrel::weights::w1 {

// Neutral start: sections spread log-uniformly over the band (zeta = 0.7), zeros a factor 1.5
// above the poles, so W is nearly flat and every section has a gradient.
std::vector<double> neutral_start(const Problem& problem, const Layout& layout) {
  const double lo = std::log(problem.w(0)), hi = std::log(problem.w(problem.w.size() - 1));
  std::vector<double> theta{0.0};
  const auto place = [&](int quads, int reals, double offset) {
    const int sections = quads + reals;
    for (int i = 0; i < sections; ++i) {
      const double at = lo + (hi - lo) * (i + 0.5) / sections + offset;
      theta.push_back(at);
      if (i < quads) theta.push_back(std::log(0.7));
    }
  };
  place(layout.zero_quads, layout.zero_reals, std::log(1.5));
  place(layout.pole_quads, layout.pole_reals, 0.0);
  return theta;
}

// theta of order n + 1 with the same W as theta of order n: one pole and one zero added at the
// same frequency (the band centre, w_hat = 1), merged with an existing real section into a
// quadratic one (zeta >= 1) when the count becomes even. Warm start for the next order, so that
// the polished excess does not grow with the order.
std::vector<double> extend_by_one(const std::vector<double>& theta, const Layout& from,
                                  const Layout& to) {
  std::vector<double> out{theta[0]};
  int at = 1;
  const auto extend = [&](int quads, int reals, int new_quads) {
    for (int i = 0; i < 2 * quads; ++i) out.push_back(theta[at++]);
    if (reals == 1 && new_quads > quads) {  // (s + p)(s + 1) as wn = sqrt(p), zeta = (p+1)/(2 wn)
      const double p = std::exp(theta[at++]);
      const double wn = std::sqrt(p);
      out.push_back(std::log(wn));
      out.push_back(std::log((p + 1.0) / (2.0 * wn)));
    } else {
      for (int i = 0; i < reals; ++i) out.push_back(theta[at++]);
      out.push_back(0.0);  // new real section at w_hat = 1
    }
  };
  extend(from.zero_quads, from.zero_reals, to.zero_quads);
  extend(from.pole_quads, from.pole_reals, to.pole_quads);
  return out;
}

namespace {

// A second-order section pair at the same natural frequency: (s^2 + 2 zz wn s + wn^2) /
// (s^2 + 2 zp wn s + wn^2) is 1 far from wn and zz/zp at wn, so it adds a bump (zz > zp) or a
// notch (zz < zp) of that height without moving the rest of W.
struct Feature {
  double log_wn = 0.0, log_zeta_zero = 0.0, log_zeta_pole = 0.0;
};

// Topographic prominence of every local maximum of v (in v's units), largest first:
// v_k minus the higher of the lowest values between k and the nearest higher point on each side.
std::vector<std::pair<double, Index>> prominent_maxima(const Vector& v) {
  const Index n = v.size();
  std::vector<std::pair<double, Index>> out;
  for (Index k = 0; k < n; ++k) {
    if ((k > 0 && v(k - 1) >= v(k)) || (k + 1 < n && v(k + 1) > v(k))) continue;
    double left = v(k), right = v(k);
    for (Index j = k - 1; j >= 0 && v(j) <= v(k); --j) left = std::min(left, v(j));
    for (Index j = k + 1; j < n && v(j) <= v(k); ++j) right = std::min(right, v(j));
    out.emplace_back(v(k) - std::max(left, right), k);
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  return out;
}

// Damping of the section that reproduces a feature of prominence p (nepers) at w_k: zeta of the
// wider section from the width of the feature at half its prominence.
Feature make_feature(const Vector& w, const Vector& v, Index k, double prominence, bool bump,
                     double min_damping) {
  const Index n = v.size();
  const double level = v(k) - 0.5 * prominence;
  Index lo = k, hi = k;
  while (lo > 0 && v(lo) > level) --lo;
  while (hi + 1 < n && v(hi) > level) ++hi;
  const double width = std::max(w(hi) - w(lo), 1e-3 * w(k));
  const double wide = std::clamp(width / (2.0 * w(k)), 2.0 * min_damping, 0.5);
  const double narrow = std::max(wide * std::exp(-prominence), min_damping);
  Feature f;
  f.log_wn = std::log(w(k));
  f.log_zeta_zero = std::log(bump ? wide : narrow);
  f.log_zeta_pole = std::log(bump ? narrow : wide);
  return f;
}

constexpr double kMinProminence = 0.35;  // nepers (3 dB): smaller wiggles are noise

}  // namespace

std::vector<double> notch_start(const Problem& problem, const std::vector<double>& theta,
                                const Layout& from, double log_excess_at_peak, Index at) {
  // Depth: half the excess there, so the polish can move it either way.
  const double wide = 0.3;
  const double narrow =
      std::max(wide * std::exp(-0.5 * std::max(log_excess_at_peak, 0.0)), problem.min_damping);
  std::vector<double> out(theta.begin(), theta.begin() + 1 + 2 * from.zero_quads);
  out.push_back(std::log(problem.w(at)));
  out.push_back(std::log(narrow));
  int next = 1 + 2 * from.zero_quads;
  for (int i = 0; i < from.zero_reals; ++i) out.push_back(theta[next++]);
  for (int i = 0; i < 2 * from.pole_quads; ++i) out.push_back(theta[next++]);
  out.push_back(std::log(problem.w(at)));
  out.push_back(std::log(wide));
  for (int i = 0; i < from.pole_reals; ++i) out.push_back(theta[next++]);
  return out;
}

std::vector<double> resonance_start(const Problem& problem, const Layout& layout) {
  std::vector<double> theta = neutral_start(problem, layout);
  const int pairs = std::min(layout.zero_quads, layout.pole_quads);
  if (pairs == 0) return theta;
  // Peaks of the envelope (the bound W must clear) and notches of the radius (where the excess
  // binds), by prominence; the strongest `pairs` of them, in frequency order.
  std::vector<std::pair<double, Feature>> features;
  for (const auto& [p, k] : prominent_maxima(problem.log_e))
    if (p >= kMinProminence)
      features.emplace_back(p, make_feature(problem.w, problem.log_e, k, p, true,
                                            problem.min_damping));
  const Vector negated = -problem.log_r;
  for (const auto& [p, k] : prominent_maxima(negated))
    if (p >= kMinProminence)
      features.emplace_back(p, make_feature(problem.w, negated, k, p, false, problem.min_damping));
  std::stable_sort(features.begin(), features.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  if (features.size() > static_cast<std::size_t>(pairs)) features.resize(pairs);
  std::sort(features.begin(), features.end(),
            [](const auto& a, const auto& b) { return a.second.log_wn < b.second.log_wn; });
  const int zero_at = 1, pole_at = 1 + 2 * layout.zero_quads + layout.zero_reals;
  for (std::size_t i = 0; i < features.size(); ++i) {
    const Feature& f = features[i].second;
    const int z = zero_at + 2 * static_cast<int>(i), p = pole_at + 2 * static_cast<int>(i);
    theta[z] = theta[p] = f.log_wn;
    theta[z + 1] = f.log_zeta_zero;
    theta[p + 1] = f.log_zeta_pole;
  }
  return theta;
}

}  // namespace kestrel::weights::w1
