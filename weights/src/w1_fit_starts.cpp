// W1 fit, polish starts that need no solver: the neutral start and the warm start of order n + 1
// from order n.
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

}  // namespace kestrel::weights::w1
