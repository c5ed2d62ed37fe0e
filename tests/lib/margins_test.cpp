// Stability margins against closed forms, an independent dense sweep on the transfer function's
// polynomials, the frequency-grid path on the model's own response, and MIMO identities.
#include "kestrel/lti/margins.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>

#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/level_crossings.hpp"
#include "kestrel/lti/transfer_function.hpp"
#include "transfer_eval.hpp"

namespace kestrel::lti {
namespace {

constexpr double kPi = std::numbers::pi;

StateSpace tf(std::initializer_list<double> num, std::initializer_list<double> den,
              double ts = 0.0) {
  Vector b(static_cast<Index>(num.size())), a(static_cast<Index>(den.size()));
  Index i = 0;
  for (double v : num) b(i++) = v;
  i = 0;
  for (double v : den) a(i++) = v;
  return transfer_function(b, a, ts);
}

// The polynomial ratio evaluated directly (Horner), independent of the state-space route.
struct Rational {
  std::vector<double> num, den;
  Complex operator()(Complex s) const {
    auto horner = [&](const std::vector<double>& c) {
      Complex v = 0.0;
      for (double x : c) v = v * s + x;
      return v;
    };
    return horner(num) / horner(den);
  }
};

// Every root of f on a dense log grid (2e5 points), bisected to 1e-14 relative.
std::vector<double> dense_roots(const std::function<double(double)>& f, double lo, double hi,
                                const std::function<bool(double)>& accept, int n = 200000) {
  std::vector<double> roots;
  double wa = lo, fa = f(wa);
  for (int k = 1; k <= n; ++k) {
    const double wb = lo * std::pow(hi / lo, static_cast<double>(k) / n), fb = f(wb);
    if ((fa < 0.0) != (fb < 0.0) && std::abs(fa - fb) < kPi) {
      double a = wa, b = wb, fl = fa;
      for (int it = 0; it < 200 && b - a > 1e-14 * b; ++it) {
        const double m = 0.5 * (a + b), fm = f(m);
        if ((fm < 0.0) == (fl < 0.0)) {
          a = m;
          fl = fm;
        } else {
          b = m;
        }
      }
      if (accept(0.5 * (a + b))) roots.push_back(0.5 * (a + b));
    }
    wa = wb;
    fa = fb;
  }
  return roots;
}

void expect_matches_dense_sweep(const StateSpace& L, const Rational& r, double lo, double hi) {
  const LoopMargins m = loop_margins(L);
  ASSERT_EQ(m.channels.size(), 1u);
  const ClassicalMargins& c = m.channels[0].classical;
  auto at = [&](double w) { return r(Complex(0.0, w)); };
  const std::vector<double> gain = dense_roots([&](double w) { return std::log(std::abs(at(w))); },
                                               lo, hi, [](double) { return true; });
  const std::vector<double> phase = dense_roots([&](double w) { return std::arg(-at(w)); }, lo, hi,
                                                [&](double w) { return at(w).real() < 0.0; });
  ASSERT_EQ(c.gain_crossovers.size(), gain.size());
  ASSERT_EQ(c.phase_crossovers.size(), phase.size());
  for (std::size_t i = 0; i < gain.size(); ++i) {
    EXPECT_NEAR(c.gain_crossovers[i].frequency, gain[i], 1e-10 * gain[i]);
    const double pm = 180.0 + std::arg(at(gain[i])) * 180.0 / kPi;
    EXPECT_NEAR(c.gain_crossovers[i].phase_margin_deg, pm > 180.0 ? pm - 360.0 : pm, 1e-8);
  }
  for (std::size_t i = 0; i < phase.size(); ++i) {
    EXPECT_NEAR(c.phase_crossovers[i].frequency, phase[i], 1e-10 * phase[i]);
    EXPECT_NEAR(c.phase_crossovers[i].gain_margin_db, -20.0 * std::log10(std::abs(at(phase[i]))),
                1e-8);
  }
  EXPECT_TRUE(m.channels[0].search.agree) << m.channels[0].search.message;
}

TEST(Margins, ThirdOrderIntegratorLoopClosedForm) {
  // L = 2 / (s (s+1) (s+2)): L(j sqrt 2) = -1/3, so GM = 20 log10 3 at sqrt(2) rad/s.
  const StateSpace L = tf({2.0}, {1.0, 3.0, 2.0, 0.0});
  const LoopMargins m = loop_margins(L);
  EXPECT_TRUE(m.closed_loop_stable);
  ASSERT_EQ(m.worst.phase_crossovers.size(), 1u);
  EXPECT_NEAR(m.worst.gain_margin_frequency, std::sqrt(2.0), 1e-11);
  EXPECT_NEAR(m.worst.gain_margin_db, 20.0 * std::log10(3.0), 1e-10);
  // |L| = 1 where x = w^2 solves x^3 + 5x^2 + 4x - 4 = 0 (bisection here).
  double a = 0.0, b = 1.0;
  for (int i = 0; i < 200; ++i) {
    const double x = 0.5 * (a + b);
    (x * x * x + 5 * x * x + 4 * x - 4 > 0.0 ? b : a) = x;
  }
  const double wc = std::sqrt(0.5 * (a + b));
  ASSERT_EQ(m.worst.gain_crossovers.size(), 1u);
  EXPECT_NEAR(m.worst.phase_margin_frequency, wc, 1e-11);
  const double pm = 90.0 - (std::atan(wc) + std::atan(wc / 2.0)) * 180.0 / kPi;
  EXPECT_NEAR(m.worst.phase_margin_deg, pm, 1e-9);
  expect_matches_dense_sweep(L, {{2.0}, {1.0, 3.0, 2.0, 0.0}}, 1e-3, 1e3);
}

TEST(Margins, SeveralGainCrossoversMatchDenseSweep) {
  // An integrator with a lightly damped resonance at 10 rad/s: |L| crosses 1 three times.
  // L = 100 / (s (s^2 + 0.2 s + 100)).
  const StateSpace L = tf({100.0}, {1.0, 0.2, 100.0, 0.0});
  const LoopMargins m = loop_margins(L);
  EXPECT_EQ(m.worst.gain_crossovers.size(), 3u);
  expect_matches_dense_sweep(L, {{100.0}, {1.0, 0.2, 100.0, 0.0}}, 1e-3, 1e3);
  // Phase crossover at the resonance (arg = -180 at w = 10 exactly): |L| = 100 / (10 * 2) = 5.
  ASSERT_EQ(m.worst.phase_crossovers.size(), 1u);
  EXPECT_NEAR(m.worst.phase_crossovers[0].frequency, 10.0, 1e-10);
  EXPECT_NEAR(m.worst.phase_crossovers[0].gain_margin_db, -20.0 * std::log10(5.0), 1e-9);
}

TEST(Margins, FirstOrderLoopPhaseMargin) {
  // L = k / (s + a): |L| = 1 at w = sqrt(k^2 - a^2), PM = 180 - atan(w / a); no phase crossover.
  const double k = 5.0, a = 2.0;
  const LoopMargins m = loop_margins(tf({k}, {1.0, a}));
  const double wc = std::sqrt(k * k - a * a);
  EXPECT_NEAR(m.worst.phase_margin_frequency, wc, 1e-11 * wc);
  EXPECT_NEAR(m.worst.phase_margin_deg, 180.0 - std::atan(wc / a) * 180.0 / kPi, 1e-9);
  EXPECT_TRUE(m.worst.phase_crossovers.empty());
  EXPECT_TRUE(std::isinf(m.worst.gain_margin_db));
}

// Crossings of any model against the dense sweep, L evaluated by a dense LU (transfer_eval.hpp).
void expect_model_matches_dense_sweep(const StateSpace& L, double lo, double hi, int points) {
  const LoopMargins m = loop_margins(L);
  const ClassicalMargins& c = m.channels[0].classical;
  auto at = [&](double w) { return testing::evaluate_transfer(L, Complex(0.0, w))(0, 0); };
  const std::vector<double> gain = dense_roots([&](double w) { return std::log(std::abs(at(w))); },
                                               lo, hi, [](double) { return true; }, points);
  const std::vector<double> phase =
      dense_roots([&](double w) { return std::arg(-at(w)); }, lo, hi,
                  [&](double w) { return at(w).real() < 0.0; }, points);
  ASSERT_EQ(c.gain_crossovers.size(), gain.size());
  ASSERT_EQ(c.phase_crossovers.size(), phase.size());
  for (std::size_t i = 0; i < gain.size(); ++i)
    EXPECT_NEAR(c.gain_crossovers[i].frequency, gain[i], 1e-9 * gain[i]);
  for (std::size_t i = 0; i < phase.size(); ++i)
    EXPECT_NEAR(c.phase_crossovers[i].frequency, phase[i], 1e-9 * phase[i]);
  EXPECT_TRUE(m.channels[0].search.agree) << m.channels[0].search.message;
}

TEST(Margins, DelayedIntegratorPhaseMargin) {
  // L = k e^{-s tau} / s with the delay as its [10/10] Pade approximant (phase error at
  // w tau = 0.5 far below 1e-12): |L| = 1 at w = k, PM = 90 deg - k tau rad. The all-pass
  // turns the phase through -1800 deg, so there are several phase crossovers.
  const double k = 5.0, tau = 0.1;
  const StateSpace L = pade_delay(tau, 10) * tf({k}, {1.0, 0.0});
  const LoopMargins m = loop_margins(L);
  ASSERT_EQ(m.worst.gain_crossovers.size(), 1u);
  EXPECT_NEAR(m.worst.phase_margin_frequency, k, 1e-10 * k);
  EXPECT_NEAR(m.worst.phase_margin_deg, 90.0 - k * tau * 180.0 / kPi, 1e-8);
  // Phase crossovers of the exact delay loop at w tau = pi/2 + 2 pi j; the first with |L| = k/w.
  EXPECT_GE(m.worst.phase_crossovers.size(), 3u);
  EXPECT_NEAR(m.worst.phase_crossovers[0].frequency, kPi / 2.0 / tau, 1e-9);
  EXPECT_NEAR(m.worst.phase_crossovers[0].gain_margin_db, 20.0 * std::log10(kPi / 2.0 / tau / k),
              1e-8);
  expect_model_matches_dense_sweep(L, 1e-2, 1e4, 60000);
}

TEST(Margins, LightlyDampedResonanceMatchesDenseSweep) {
  // zeta = 1e-4 at 10 rad/s: the phase turns by 180 deg within 1e-3 rad/s.
  expect_model_matches_dense_sweep(tf({100.0}, {1.0, 2e-3, 100.0, 0.0}), 1e-2, 1e3, 200000);
}

TEST(Margins, DiscreteIntegratorWithDelayClosedForm) {
  // L(z) = g Ts / (z - 1) z^-N: |L| = g Ts / (2 sin(theta/2)), arg L = -pi/2 - theta/2 - N theta.
  const double ts = 1e-3, g = 200.0;
  const Index n = 2;
  const StateSpace integrator = tf({g * ts}, {1.0, -1.0}, ts);
  const StateSpace L = sample_delay(1, n, ts) * integrator;
  const LoopMargins m = loop_margins(L);
  EXPECT_TRUE(m.closed_loop_stable);
  const double theta_c = 2.0 * std::asin(g * ts / 2.0);
  EXPECT_NEAR(m.worst.phase_margin_frequency, theta_c / ts, 1e-9 * theta_c / ts);
  EXPECT_NEAR(m.worst.phase_margin_deg, 90.0 - theta_c * (n + 0.5) * 180.0 / kPi, 1e-8);
  const double theta_p = kPi / (2.0 * n + 1.0);
  EXPECT_NEAR(m.worst.gain_margin_frequency, theta_p / ts, 1e-9 * theta_p / ts);
  EXPECT_NEAR(m.worst.gain_margin_db, -20.0 * std::log10(g * ts / (2.0 * std::sin(theta_p / 2.0))),
              1e-8);
  // At theta = pi, L = g Ts / (-2) (-1)^N... real: for N = 2, arg = -pi/2 - pi/2 - 2 pi: negative.
  ASSERT_EQ(m.worst.phase_crossovers.size(), 2u);
  EXPECT_NEAR(m.worst.phase_crossovers[1].frequency, kPi / ts, 1e-9 * kPi / ts);
  // Disk margin against a dense sweep of |1/(1 + L) - 1/2| over the unit circle.
  double peak = 0.0;
  for (int k = 0; k <= 100000; ++k) {
    const double theta = kPi * k / 100000.0;
    const Complex z = std::polar(1.0, theta);
    const Complex l = g * ts / (z - 1.0) / (z * z);
    peak = std::max(peak, std::abs(1.0 / (1.0 + l) - 0.5));
  }
  EXPECT_NEAR(m.disk.alpha, 1.0 / peak, 1e-7);
}

TEST(Margins, UnstableOpenLoopWithLowerGainMarginAndDiskClosedForm) {
  // L = 3 / (s - 1): closed loop pole -2. L(0) = -3: a phase crossover at DC with GM = -9.54 dB
  // (the gain may drop by 3). |L| = 1 at sqrt(8), PM = atan(sqrt 8). M = (s - 4) / (2 (s + 2)),
  // |M| peaks at w = 0 with 1, so alpha = 1: disk GM 20 log10 3, disk PM 2 atan(1/2).
  const LoopMargins m = loop_margins(tf({3.0}, {1.0, -1.0}));
  EXPECT_TRUE(m.closed_loop_stable);
  EXPECT_NEAR(m.worst.gain_margin_db, -20.0 * std::log10(3.0), 1e-10);
  EXPECT_EQ(m.worst.gain_margin_frequency, 0.0);
  EXPECT_NEAR(m.worst.phase_margin_frequency, std::sqrt(8.0), 1e-11);
  EXPECT_NEAR(m.worst.phase_margin_deg, std::atan(std::sqrt(8.0)) * 180.0 / kPi, 1e-9);
  EXPECT_NEAR(m.disk.alpha, 1.0, 1e-9);
  EXPECT_NEAR(m.disk.gain_db, 20.0 * std::log10(3.0), 1e-8);
  EXPECT_NEAR(m.disk.phase_deg, 2.0 * std::atan(0.5) * 180.0 / kPi, 1e-8);
  EXPECT_NEAR(m.disk.frequency, 0.0, 1e-6);
}

TEST(Margins, DiskMarginOfIntegratorIsTwo) {
  // L = k / s: S - T = (s - k) / (s + k) is all-pass, ||(S - T)/2|| = 1/2, alpha = 2: the disk
  // covers every gain in (0, inf) and +-90 deg.
  const LoopMargins m = loop_margins(tf({4.0}, {1.0, 0.0}));
  EXPECT_EQ(m.disk.alpha, 2.0);
  EXPECT_TRUE(std::isinf(m.disk.gain_db));
  EXPECT_NEAR(m.disk.phase_deg, 90.0, 1e-12);
  EXPECT_NEAR(m.worst.phase_margin_deg, 90.0, 1e-9);
}

TEST(Margins, DiskMarginAgreesWithDenseSweep) {
  const Rational r{{2.0}, {1.0, 3.0, 2.0, 0.0}};
  const LoopMargins m = loop_margins(tf({2.0}, {1.0, 3.0, 2.0, 0.0}));
  double peak = 0.0, peak_w = 0.0;
  for (int k = 0; k <= 200000; ++k) {
    const double w = 1e-3 * std::pow(1e6, k / 200000.0);
    const double v = std::abs(1.0 / (1.0 + r(Complex(0.0, w))) - 0.5);
    if (v > peak) {
      peak = v;
      peak_w = w;
    }
  }
  EXPECT_NEAR(m.disk.alpha, 1.0 / peak, 1e-8);
  EXPECT_NEAR(m.disk.frequency, peak_w, 1e-3 * peak_w);
  EXPECT_NEAR(m.disk.gain_db,
              20.0 * std::log10((1.0 + m.disk.alpha / 2.0) / (1.0 - m.disk.alpha / 2.0)), 1e-12);
}

TEST(Margins, UnstableClosedLoopIsReported) {
  // L = 10 / (s (s+1) (s+2)): unstable for gains above 6; GM = 20 log10(6/10) < 0.
  const LoopMargins m = loop_margins(tf({10.0}, {1.0, 3.0, 2.0, 0.0}));
  EXPECT_FALSE(m.closed_loop_stable);
  EXPECT_GT(m.closed_loop_stability_margin, 0.0);
  EXPECT_NEAR(m.worst.gain_margin_db, 20.0 * std::log10(0.6), 1e-10);
  EXPECT_EQ(m.disk.alpha, 0.0);
  EXPECT_EQ(m.multiloop.bound.alpha, 0.0);
}

TEST(Margins, UnstableHiddenModeMakesTheClosedLoopUnstable) {
  // G = 1/(s - 1), K = (s - 1)/(s + 1): L = 1/(s + 1) looks harmless, but the cancelled pole at
  // +1 stays in the closed loop (internal instability).
  const LoopMargins m = loop_margins(tf({1.0}, {1.0, -1.0}), tf({1.0, -1.0}, {1.0, 1.0}));
  EXPECT_FALSE(m.closed_loop_stable);
  EXPECT_NEAR(m.closed_loop_stability_margin, 1.0, 1e-8);
  EXPECT_EQ(m.disk.alpha, 0.0);
  EXPECT_TRUE(loop_margins(tf({1.0}, {1.0, 1.0})).closed_loop_stable);
}

TEST(Margins, GridPathReproducesModelPath) {
  const StateSpace L = tf({2.0}, {1.0, 3.0, 2.0, 0.0});
  const LoopMargins model = loop_margins(L);
  const Vector w = log_frequency_grid(1e-2, 1e2, 40001);
  const FrequencyResponse response = frequency_response(L, w);
  const GridMargins grid =
      grid_margins(w, response.response(), {&response.response(), model.closed_loop_stable});
  ASSERT_EQ(grid.worst.phase_crossovers.size(), 1u);
  ASSERT_EQ(grid.worst.gain_crossovers.size(), 1u);
  // Linear interpolation in log w over 1e-4 decades: errors O(h^2) ~ 1e-8 relative.
  EXPECT_NEAR(grid.worst.gain_margin_frequency, model.worst.gain_margin_frequency, 1e-7);
  EXPECT_NEAR(grid.worst.gain_margin_db, model.worst.gain_margin_db, 1e-6);
  EXPECT_NEAR(grid.worst.phase_margin_frequency, model.worst.phase_margin_frequency, 1e-7);
  EXPECT_NEAR(grid.worst.phase_margin_deg, model.worst.phase_margin_deg, 1e-5);
  EXPECT_NEAR(grid.disk.alpha, model.disk.alpha, 1e-7);
  EXPECT_EQ(grid.winding, 0);
  EXPECT_EQ(grid.closed_loop_stable, true);
  EXPECT_NEAR(grid.resolution_decades, 1e-4, 1e-12);
  EXPECT_FALSE(grid.gain_crossover_may_lie_outside);
  // A measured loop with more gain than the model's stability limit winds once more... twice.
  std::vector<ComplexMatrix> hot = response.response();
  for (ComplexMatrix& h : hot) h *= 5.0;
  const GridMargins unstable = grid_margins(w, hot, {&response.response(), true});
  EXPECT_NE(unstable.winding, 0);
  EXPECT_EQ(unstable.closed_loop_stable, false);
}

TEST(Margins, MeasuredLoopWithDiscreteControllerMatchesSampledLoop) {
  // G = 1/(s (s+1)), K = 2 at Ts = 1 ms with one sample of delay, crossover ~1.2 rad/s: the
  // hold-and-delay approximation differs from the exact sampled loop c2d(G) z^-1 K only by
  // aliasing, |G(j 2 pi / Ts)| / |G(j 1)| ~ (Ts / 2 pi)^2 = 2.5e-8.
  const double ts = 1e-3;
  const StateSpace G = tf({1.0}, {1.0, 1.0, 0.0});
  const StateSpace K = StateSpace::gain(Matrix::Constant(1, 1, 2.0), ts);
  const LoopMargins model = loop_margins(sampled_loop(G, K, 1));
  const Vector w = log_frequency_grid(1e-2, kPi / ts, 60001);
  const GridMargins data =
      measured_loop_margins(frequency_response(G, w), G, K, 1, model.closed_loop_stable);
  EXPECT_NEAR(data.worst.phase_margin_deg, model.worst.phase_margin_deg, 1e-4);
  EXPECT_NEAR(data.worst.phase_margin_frequency, model.worst.phase_margin_frequency, 1e-6);
  EXPECT_NEAR(data.disk.alpha, model.disk.alpha, 1e-5);
  EXPECT_EQ(data.closed_loop_stable, true);
  // The phase crossover where atan(w) + 1.5 w Ts = pi/2 (hold and delay: 1.5 samples), about
  // 26 rad/s, is in both.
  ASSERT_FALSE(model.worst.phase_crossovers.empty());
  ASSERT_FALSE(data.worst.phase_crossovers.empty());
  EXPECT_NEAR(data.worst.phase_crossovers[0].frequency, model.worst.phase_crossovers[0].frequency,
              1e-4 * model.worst.phase_crossovers[0].frequency);
  EXPECT_NEAR(data.worst.phase_crossovers[0].gain_margin_db,
              model.worst.phase_crossovers[0].gain_margin_db, 1e-4);
  EXPECT_THROW(measured_loop_margins(frequency_response(G, w), G, tf({1.0}, {1.0, 1.0}), 1, true),
               InvalidInput);
}

TEST(Margins, ImplementedControllerResponseHasHoldAndDelay) {
  const double ts = 1e-3;
  const StateSpace K = tf({0.5, 0.1}, {1.0, -0.9}, ts);
  const Vector w = Vector::LinSpaced(5, 0.0, 2000.0);
  const auto response = implemented_controller_response(K, w, 3);
  for (Index k = 0; k < w.size(); ++k) {
    const Complex z = std::polar(1.0, w(k) * ts);
    const Complex kz = (0.5 * z + 0.1) / (z - 0.9);
    const Complex jwt(0.0, w(k) * ts);
    const Complex hold = w(k) == 0.0 ? Complex(1.0) : (1.0 - std::exp(-jwt)) / jwt;
    const Complex expected = kz * hold * std::exp(-3.0 * jwt);
    EXPECT_NEAR(std::abs(response[static_cast<std::size_t>(k)](0, 0) - expected), 0.0,
                1e-13 * std::abs(expected));
  }
}

TEST(Margins, SampledLoopMatchesSisoClosedForm) {
  // G = 1/s through a ZOH at Ts is Ts / (z - 1): with K = g and one sample of delay this is the
  // integrator loop above with N = 1.
  const double ts = 1e-3, g = 100.0;
  const StateSpace L =
      sampled_loop(tf({1.0}, {1.0, 0.0}), StateSpace::gain(Matrix::Constant(1, 1, g), ts), 1);
  const LoopMargins m = loop_margins(L);
  const double theta_c = 2.0 * std::asin(g * ts / 2.0);
  EXPECT_NEAR(m.worst.phase_margin_deg, 90.0 - theta_c * 1.5 * 180.0 / kPi, 1e-8);
}

TEST(Margins, DiagonalMimoLoopAtATimeEqualsSiso) {
  const StateSpace l1 = tf({2.0}, {1.0, 3.0, 2.0, 0.0});
  const StateSpace l2 = tf({3.0}, {1.0, -1.0});
  const LoopMargins m = loop_margins(append(l1, l2));
  const LoopMargins s1 = loop_margins(l1), s2 = loop_margins(l2);
  ASSERT_EQ(m.channels.size(), 2u);
  EXPECT_NEAR(m.channels[0].classical.gain_margin_db, s1.worst.gain_margin_db, 1e-9);
  EXPECT_NEAR(m.channels[0].classical.phase_margin_deg, s1.worst.phase_margin_deg, 1e-9);
  EXPECT_NEAR(m.channels[1].classical.gain_margin_db, s2.worst.gain_margin_db, 1e-9);
  EXPECT_NEAR(m.channels[1].classical.phase_margin_deg, s2.worst.phase_margin_deg, 1e-9);
  EXPECT_NEAR(m.channels[0].disk.alpha, s1.disk.alpha, 1e-8);
  EXPECT_NEAR(m.channels[1].disk.alpha, s2.disk.alpha, 1e-8);
  // Diagonal M: mu = max_i |M_ii|, so the multi-loop bound is exact: the smaller alpha.
  EXPECT_NEAR(m.multiloop.bound.alpha, std::min(s1.disk.alpha, s2.disk.alpha), 1e-6);
}

TEST(Margins, CoupledMimoBoundsAreOrdered) {
  // G = [1/(s+1) 0.5/(s+2); 0.4/(s+3) 2/(s+1)], K = 3/s I.
  const StateSpace G = horzcat(vertcat(tf({1.0}, {1.0, 1.0}), tf({0.4}, {1.0, 3.0})),
                               vertcat(tf({0.5}, {1.0, 2.0}), tf({2.0}, {1.0, 1.0})));
  const StateSpace k = tf({3.0}, {1.0, 0.0});
  const StateSpace K = append(k, k);
  const LoopMargins m = loop_margins(G, K);
  ASSERT_TRUE(m.closed_loop_stable);
  const double lat = std::min(m.channels[0].disk.alpha, m.channels[1].disk.alpha);
  EXPECT_LE(m.multiloop.alpha_unstructured, m.multiloop.bound.alpha + 1e-12);
  EXPECT_LE(m.multiloop.bound.alpha, lat + 1e-9);
  // Loop at a time on channel i is the SISO loop l_i.
  for (Index i = 0; i < 2; ++i) {
    const LoopMargins li = loop_margins(loop_at_a_time(G * K, i));
    EXPECT_NEAR(m.channels[static_cast<std::size_t>(i)].disk.alpha, li.disk.alpha, 1e-8);
    EXPECT_NEAR(m.channels[static_cast<std::size_t>(i)].classical.phase_margin_deg,
                li.worst.phase_margin_deg, 1e-9);
  }
  // The per-frequency D of the grid bound is at least as good as the constant certified D.
  const Vector w = log_frequency_grid(1e-3, 1e3, 4001);
  const GridMargins grid = grid_margins(w, frequency_response(G * K, w).response());
  EXPECT_GE(grid.multiloop.bound.alpha, m.multiloop.bound.alpha - 1e-9);
  EXPECT_NEAR(grid.multiloop.alpha_unstructured, m.multiloop.alpha_unstructured, 1e-4);
}

TEST(LevelCrossings, FindsWhereTheLevelIsASingularValue) {
  // |1/(s+1)| = 1/2 at w = sqrt(3); discrete |0.5/(z - 0.5)| = 1/2 where |z - 0.5| = 1, i.e.
  // cos(theta) = 1/4.
  const auto c = level_crossing_frequencies(tf({1.0}, {1.0, 1.0}), 0.5);
  ASSERT_TRUE(c.has_value());
  ASSERT_EQ(c->size(), 1u);
  EXPECT_NEAR((*c)[0], std::sqrt(3.0), 1e-8);
  const double ts = 0.01;
  const auto d = level_crossing_frequencies(tf({0.5}, {1.0, -0.5}, ts), 0.5);
  ASSERT_TRUE(d.has_value());
  ASSERT_EQ(d->size(), 1u);
  EXPECT_NEAR((*d)[0], std::acos(0.25) / ts, 1e-6);
  EXPECT_TRUE(level_crossing_frequencies(tf({1.0}, {1.0, 1.0}), 2.0)->empty());
  EXPECT_THROW(level_crossing_frequencies(tf({1.0}, {1.0, 1.0}), 0.0), InvalidInput);
  EXPECT_THROW(level_crossing_frequencies(tf({1.0}, {1.0, 1.0}), std::nan("")), InvalidInput);
}

TEST(Margins, BadInput) {
  EXPECT_THROW(loop_margins(tf({1.0}, {1.0, 1.0}) * StateSpace::gain(Matrix::Ones(1, 2))),
               InvalidInput);
  EXPECT_THROW(loop_margins(tf({1.0}, {1.0, 1.0}), StateSpace::gain(Matrix::Ones(2, 1))),
               InvalidInput);
  EXPECT_THROW(loop_margins(tf({1.0}, {1.0, 1.0}), StateSpace::gain(Matrix::Ones(1, 1), 0.1)),
               InvalidInput);
  const Vector w = Vector::LinSpaced(3, 1.0, 3.0);
  std::vector<ComplexMatrix> L(3, ComplexMatrix::Ones(1, 1));
  EXPECT_THROW(grid_margins(w, {L[0], L[1]}), InvalidInput);
  L[1](0, 0) = Complex(std::nan(""), 0.0);
  EXPECT_THROW(grid_margins(w, L), InvalidInput);
  EXPECT_THROW(implemented_controller_response(tf({1.0}, {1.0, 1.0}), w, 0), InvalidInput);
  EXPECT_THROW(sample_delay(1, -1, 1e-3), InvalidInput);
}

}  // namespace
}  // namespace kestrel::lti
