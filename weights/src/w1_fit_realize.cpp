// W1 fit, realization: theta to the factored power spectrum (for the certificate) and to a
// balanced state-space cascade of first/second-order stages.
#include <cmath>
#include <vector>

#include "kestrel/lti/interconnect.hpp"
#include "w1_fit_backends.hpp"

namespace kestrel::weights::w1 {

// Physical weight from normalized theta: roots times w0, gain r_ref g w0^(n - m).
detail::PowerSpectrum physical_spectrum(const Problem& problem, const Layout& layout,
                                        const std::vector<double>& theta) {
  detail::PowerSpectrum s;
  const double w0 = std::exp(problem.log_w0);
  s.log_gain2 =
      2.0 * (problem.log_r_ref + theta[0] + (layout.poles() - layout.zeros()) * problem.log_w0);
  int at = 1;
  const auto quads = [&](int count, std::vector<detail::PowerFactor>& out) {
    for (int i = 0; i < count; ++i, at += 2) {
      const double wn = w0 * std::exp(theta[at]), zeta = std::exp(theta[at + 1]);
      out.push_back({true, wn * wn, 4.0 * zeta * zeta * wn * wn});
    }
  };
  const auto reals = [&](int count, std::vector<detail::PowerFactor>& out) {
    for (int i = 0; i < count; ++i, ++at) {
      const double p = w0 * std::exp(theta[at]);
      out.push_back({false, p * p, 0.0});
    }
  };
  quads(layout.zero_quads, s.num);
  reals(layout.zero_reals, s.num);
  quads(layout.pole_quads, s.den);
  reals(layout.pole_reals, s.den);
  return s;
}

namespace {

struct Section {
  bool quadratic;
  double wn, zeta;  // real: wn = p
};

std::vector<Section> sections(const Problem& problem, const std::vector<double>& theta, int& at,
                              int quads, int reals) {
  const double w0 = std::exp(problem.log_w0);
  std::vector<Section> out;
  for (int i = 0; i < quads; ++i, at += 2)
    out.push_back({true, w0 * std::exp(theta[at]), std::exp(theta[at + 1])});
  for (int i = 0; i < reals; ++i, ++at) out.push_back({false, w0 * std::exp(theta[at]), 0.0});
  return out;
}

void append_roots(const std::vector<Section>& list, std::vector<Complex>& out) {
  for (const Section& s : list) {
    if (!s.quadratic) {
      out.emplace_back(-s.wn, 0.0);
    } else if (s.zeta < 1.0) {
      const double im = s.wn * std::sqrt(1.0 - s.zeta * s.zeta);
      out.emplace_back(-s.zeta * s.wn, im);
      out.emplace_back(-s.zeta * s.wn, -im);
    } else {
      // Two real roots -wn (zeta -+ sqrt(zeta^2 - 1)); the small one as wn / (zeta + sqrt(.)).
      const double root = std::sqrt(s.zeta * s.zeta - 1.0);
      out.emplace_back(-s.wn / (s.zeta + root), 0.0);
      out.emplace_back(-s.wn * (s.zeta + root), 0.0);
    }
  }
}

// One stage num(s)/den(s), den monic of degree 1 or 2, deg num <= deg den; the quadratic stage in
// the scaled companion form z1 = wn x1 (A = [0 wn; -wn -2 zeta wn]) so that A is balanced.
lti::StateSpace realize_stage(const Section& pole, const std::vector<double>& num) {
  if (!pole.quadratic) {
    const double p = pole.wn;
    const double b1 = num.size() > 1 ? num[1] : 0.0, b0 = num[0];
    return lti::StateSpace(Matrix::Constant(1, 1, -p), Matrix::Ones(1, 1),
                           Matrix::Constant(1, 1, b0 - b1 * p), Matrix::Constant(1, 1, b1));
  }
  const double wn = pole.wn, a1 = 2.0 * pole.zeta * wn, a0 = wn * wn;
  const double b2 = num.size() > 2 ? num[2] : 0.0, b1 = num.size() > 1 ? num[1] : 0.0, b0 = num[0];
  const double r0 = b0 - b2 * a0, r1 = b1 - b2 * a1;
  Matrix A(2, 2), B(2, 1), C(1, 2);
  A << 0.0, wn, -wn, -a1;
  B << 0.0, 1.0;
  C << r0 / wn, r1;
  return lti::StateSpace(A, B, C, Matrix::Constant(1, 1, b2));
}

}  // namespace

lti::StateSpace realize(const Problem& problem, const Layout& layout,
                        const std::vector<double>& theta, ComplexVector& poles,
                        ComplexVector& zeros) {
  int at = 1;
  std::vector<Section> zero_list =
      sections(problem, theta, at, layout.zero_quads, layout.zero_reals);
  std::vector<Section> pole_list =
      sections(problem, theta, at, layout.pole_quads, layout.pole_reals);
  std::vector<Complex> p, z;
  append_roots(pole_list, p);
  append_roots(zero_list, z);
  poles = Eigen::Map<ComplexVector>(p.data(), static_cast<Index>(p.size()));
  zeros = Eigen::Map<ComplexVector>(z.data(), static_cast<Index>(z.size()));
  const double gain =
      std::exp(problem.log_r_ref + theta[0] + (layout.poles() - layout.zeros()) * problem.log_w0);
  if (pole_list.empty()) return lti::StateSpace::gain(Matrix::Constant(1, 1, gain));
  // Zero sections to pole stages: quadratic zeros to quadratic stages first, then the real zero
  // to the first stage with room (there are never more zero quads than pole quads).
  std::vector<std::vector<double>> nums(pole_list.size(), std::vector<double>{1.0});
  std::vector<int> room(pole_list.size());
  for (std::size_t i = 0; i < pole_list.size(); ++i) room[i] = pole_list[i].quadratic ? 2 : 1;
  const auto assign = [&](const Section& zs) {
    const int degree = zs.quadratic ? 2 : 1;
    for (std::size_t i = 0; i < pole_list.size(); ++i) {
      if (room[i] < degree) continue;
      std::vector<double> factor =
          zs.quadratic ? std::vector<double>{zs.wn * zs.wn, 2.0 * zs.zeta * zs.wn, 1.0}
                       : std::vector<double>{zs.wn, 1.0};
      std::vector<double> product(nums[i].size() + factor.size() - 1, 0.0);
      for (std::size_t a = 0; a < nums[i].size(); ++a)
        for (std::size_t b = 0; b < factor.size(); ++b) product[a + b] += nums[i][a] * factor[b];
      nums[i] = product;
      room[i] -= degree;
      return;
    }
  };
  for (const Section& zs : zero_list) assign(zs);
  lti::StateSpace system = realize_stage(pole_list[0], nums[0]);
  for (std::size_t i = 1; i < pole_list.size(); ++i)
    system = lti::series(system, realize_stage(pole_list[i], nums[i]));
  return lti::StateSpace(system.A(), system.B(), gain * system.C(), gain * system.D());
}

}  // namespace kestrel::weights::w1
