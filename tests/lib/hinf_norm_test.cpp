#include "kestrel/lti/hinf_norm.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "test_support.hpp"

#ifdef KESTREL_HAVE_SLICOT
#include "kestrel/reference/slicot.hpp"
#endif

namespace kestrel::lti {
namespace {

using kestrel::testing::random_matrix;
using kestrel::testing::random_stable_matrix;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTol = HinfNormOptions{}.relative_tolerance;

// sigma_max(C (sI - A)^-1 B + D) by a dense complex LU: the independent evaluator
// every grid below uses.
double sigma_at(const StateSpace& g, Complex s) {
  const Index n = g.num_states();
  ComplexMatrix H = g.D().cast<Complex>();
  if (n > 0) {
    const ComplexMatrix R = s * ComplexMatrix::Identity(n, n) - g.A().cast<Complex>();
    H += g.C().cast<Complex>() * R.partialPivLu().solve(g.B().cast<Complex>());
  }
  if (H.size() == 0) return 0.0;
  return Eigen::JacobiSVD<ComplexMatrix>(H).singularValues()(0);
}

// Gain at a frequency in rad/s on the stability boundary (jw or e^{jw Ts}).
double gain(const StateSpace& g, double w) {
  if (g.is_discrete()) return sigma_at(g, std::polar(1.0, w * g.sample_time()));
  return sigma_at(g, Complex(0.0, w));
}

// Golden-section maximisation of gain on [lo, hi] (sigma_max is unimodal near a peak).
double refine(const StateSpace& g, double lo, double hi, double& best_w) {
  const double r = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = lo, b = hi;
  double x1 = b - r * (b - a), x2 = a + r * (b - a);
  double f1 = gain(g, x1), f2 = gain(g, x2);
  for (int k = 0; k < 200 && (b - a) > 1e-15 * std::max(1.0, b); ++k) {
    if (f1 < f2) {
      a = x1;
      x1 = x2;
      f1 = f2;
      x2 = a + r * (b - a);
      f2 = gain(g, x2);
    } else {
      b = x2;
      x2 = x1;
      f2 = f1;
      x1 = b - r * (b - a);
      f1 = gain(g, x1);
    }
  }
  best_w = f1 > f2 ? x1 : x2;
  return std::max(f1, f2);
}

struct GridMaximum {
  double grid = 0.0;     // maximum over the raw grid
  double refined = 0.0;  // after golden-section refinement around local maxima
  double frequency = 0.0;
};

// Dense grid: 3000 log-spaced points over [1e-4, 1e4] x the pole magnitudes (continuous)
// or [0, pi / Ts] (discrete, 4000 points), plus 41 points across every pole's
// resonance (Im lambda +- 20 |Re lambda|), then refinement of the 8 best local maxima.
GridMaximum grid_maximum(const StateSpace& g) {
  std::vector<double> w{0.0};
  const Eigen::VectorXcd poles =
      g.num_states() > 0 ? Eigen::VectorXcd(g.A().eigenvalues()) : Eigen::VectorXcd();
  const double ts = g.sample_time();
  if (g.is_discrete()) {
    for (int k = 0; k <= 4000; ++k) w.push_back(std::numbers::pi / ts * k / 4000.0);
    for (const Complex& z : poles) {
      if (std::abs(z) == 0.0) continue;
      const Complex s = std::log(z);
      for (int k = -20; k <= 20; ++k) {
        const double theta = std::abs(s.imag()) + k * std::abs(s.real());
        if (theta >= 0.0 && theta <= std::numbers::pi) w.push_back(theta / ts);
      }
    }
  } else {
    double lo = 1.0, hi = 1.0;
    for (const Complex& p : poles) {
      lo = std::min(lo, std::abs(p));
      hi = std::max(hi, std::abs(p));
    }
    lo *= 1e-4;
    hi *= 1e4;
    for (int k = 0; k <= 3000; ++k) w.push_back(lo * std::pow(hi / lo, k / 3000.0));
    for (const Complex& p : poles) {
      for (int k = -20; k <= 20; ++k) {
        const double x = std::abs(p.imag()) + k * std::abs(p.real());
        if (x >= 0.0) w.push_back(x);
      }
    }
  }
  std::sort(w.begin(), w.end());
  w.erase(std::unique(w.begin(), w.end()), w.end());
  std::vector<double> f(w.size());
  GridMaximum result;
  for (std::size_t i = 0; i < w.size(); ++i) {
    f[i] = gain(g, w[i]);
    if (f[i] > result.grid) {
      result.grid = f[i];
      result.frequency = w[i];
    }
  }
  result.refined = result.grid;
  // Local maxima, best first.
  std::vector<std::size_t> peaks;
  for (std::size_t i = 0; i < w.size(); ++i) {
    const bool left = i == 0 || f[i] >= f[i - 1];
    const bool right = i + 1 == w.size() || f[i] >= f[i + 1];
    if (left && right) peaks.push_back(i);
  }
  std::sort(peaks.begin(), peaks.end(), [&](std::size_t a, std::size_t b) { return f[a] > f[b]; });
  for (std::size_t k = 0; k < peaks.size() && k < 8; ++k) {
    const std::size_t i = peaks[k];
    const double lo = w[i == 0 ? 0 : i - 1], hi = w[std::min(i + 1, w.size() - 1)];
    if (hi <= lo) continue;
    double wr = 0.0;
    const double value = refine(g, lo, hi, wr);
    if (value > result.refined) {
      result.refined = value;
      result.frequency = wr;
    }
  }
  return result;
}

// Everything a converged result must satisfy, whatever the system: bounds in order with
// the requested gap, norm = midpoint, sigma_max at the peak equals the lower bound, the
// log consistent with the iteration count.
void expect_certified(const StateSpace& g, const HinfNormResult& r, double tol = kTol) {
  ASSERT_EQ(r.status, HinfNormStatus::ok) << r.message;
  EXPECT_LE(r.lower_bound, r.norm);
  EXPECT_LE(r.norm, r.upper_bound);
  EXPECT_LE(r.upper_bound, r.lower_bound * (1.0 + 2.0 * tol) * (1.0 + 4.0 * kEps));
  EXPECT_DOUBLE_EQ(r.norm, 0.5 * r.lower_bound + 0.5 * r.upper_bound);
  EXPECT_EQ(r.iterations, static_cast<int>(r.log.size()));
  if (!r.log.empty()) {
    EXPECT_DOUBLE_EQ(r.log.back().gamma, r.upper_bound);
  }
  const double at_peak = std::isinf(r.peak_frequency) ? sigma_at(StateSpace::gain(g.D()), 0.0)
                                                      : gain(g, r.peak_frequency);
  // Both are the same backward-stable evaluation up to the state scaling: 1e-12.
  EXPECT_NEAR(at_peak, r.lower_bound, 1e-12 * r.lower_bound + 1e-300);
}

// wn^2 / (s^2 + 2 zeta wn s + wn^2) in companion form.
StateSpace second_order(double wn, double zeta, double ts = 0.0) {
  Matrix A(2, 2), B(2, 1), C(1, 2), D = Matrix::Zero(1, 1);
  A << 0.0, 1.0, -wn * wn, -2.0 * zeta * wn;
  B << 0.0, 1.0;
  C << wn * wn, 0.0;
  return StateSpace(A, B, C, D, ts);
}

TEST(HinfNorm, FirstOrderLagPeaksAtDc) {
  for (double a : {0.5, 3.0, 1e4}) {
    const StateSpace g(Matrix::Constant(1, 1, -a), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                       Matrix::Zero(1, 1));
    const HinfNormResult r = hinf_norm(g);
    expect_certified(g, r);
    // 1/a is attained exactly at w = 0 (an initial test point): only rounding remains.
    EXPECT_NEAR(r.lower_bound, 1.0 / a, 4 * kEps / a);
    EXPECT_NEAR(r.norm, 1.0 / a, 2 * kTol / a);
    EXPECT_EQ(r.peak_frequency, 0.0);
  }
}

TEST(HinfNorm, SecondOrderClosedFormIncludingNearlyUndamped) {
  for (double wn : {1.0, 40.0}) {
    for (double zeta : {0.6, 0.3, 0.05, 1e-3, 1e-7}) {
      const StateSpace g = second_order(wn, zeta);
      const HinfNormResult r = hinf_norm(g);
      expect_certified(g, r);
      const double peak = 1.0 / (2.0 * zeta * std::sqrt(1.0 - zeta * zeta));
      const double x_peak = std::sqrt(1.0 - 2.0 * zeta * zeta);
      // Evaluating G near the resonance has relative condition ~ ||A|| ||(jwI - A)^-1||
      // ~ 1/(2 zeta) (a backward error eps ||A|| in A shifts the damping by ~eps).
      const double kappa = 1.0 / (2.0 * zeta);
      const double precision = 2.0 * kTol + 8.0 * kEps * kappa;
      EXPECT_NEAR(r.norm, peak, precision * peak) << "wn " << wn << " zeta " << zeta;
      // Near the peak 1/|G|^2 = f_min + 4 x_p^2 dx^2 with f_min = 4 zeta^2 (1 - zeta^2),
      // so a value within `precision` of the peak pins x to sqrt(precision f_min / 2) / x_p.
      const double f_min = 4.0 * zeta * zeta * (1.0 - zeta * zeta);
      const double dx = std::sqrt(precision * f_min / 2.0) / x_peak;
      EXPECT_NEAR(r.peak_frequency / wn, x_peak, 3.0 * dx + 4 * kEps)
          << "wn " << wn << " zeta " << zeta;
      // Lightly damped: the pole-based test frequency w = |lambda| = wn lies on the peak
      // already (wn sqrt(1 - 2 zeta^2) = wn (1 - zeta^2 + ...)), so few levels remain.
      if (zeta <= 0.05) {
        EXPECT_LE(r.iterations, 3) << "wn " << wn << " zeta " << zeta;
      }
    }
  }
}

TEST(HinfNorm, SecondOrderAboveCriticalDampingPeaksAtDc) {
  // zeta >= 1/sqrt(2): |G| decreases monotonically from 1 at w = 0.
  for (double zeta : {0.75, 1.0, 3.0}) {
    const StateSpace g = second_order(2.0, zeta);
    const HinfNormResult r = hinf_norm(g);
    expect_certified(g, r);
    EXPECT_NEAR(r.norm, 1.0, 2 * kTol + 8 * kEps);
    EXPECT_EQ(r.peak_frequency, 0.0);
  }
}

TEST(HinfNorm, BiproperSupremumAtInfinity) {
  // G = s / (s + 1) = 1 - 1/(s + 1): |G(jw)| = w / sqrt(1 + w^2) < 1 = sigma_max(D).
  const StateSpace g(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 1), Matrix::Constant(1, 1, -1.0),
                     Matrix::Ones(1, 1));
  const HinfNormResult r = hinf_norm(g);
  expect_certified(g, r);
  EXPECT_NEAR(r.norm, 1.0, 2 * kTol);
  EXPECT_TRUE(std::isinf(r.peak_frequency));
  // gamma = (1 + 2 tol) sigma_max(D): the reduced pencil's Er is nearly singular, so the
  // level is solved by QZ rather than through Er^-1.
  ASSERT_EQ(r.log.size(), 1u);
  EXPECT_TRUE(r.log[0].used_qz);
}

TEST(HinfNorm, PeakJustAboveFeedthroughUsesQz) {
  // G = D + eps k wn^2/(s^2 + 2 zeta wn s + wn^2) with orthogonal 2 x 2 D: the peak exceeds
  // sigma_max(D) = 1 by ~eps k 5, so every level has rcond(Er) ~ 1e-6 and goes to QZ.
  for (double eps : {1e-3, 1e-6}) {
    const double wn = 2.0, zeta = 0.1;
    Matrix A(2, 2), B(2, 2), C(2, 2), D(2, 2);
    A << 0.0, 1.0, -wn * wn, -2.0 * zeta * wn;
    B << 0.0, 0.0, 1.0, 0.5;
    C << eps * wn * wn, 0.0, 0.3 * eps, eps;
    D << std::cos(0.4), -std::sin(0.4), std::sin(0.4), std::cos(0.4);
    const StateSpace g(A, B, C, D);
    const HinfNormResult r = hinf_norm(g);
    expect_certified(g, r);
    EXPECT_GT(r.norm, 1.0 + eps);
    if (eps < 1e-4) {
      bool any_qz = false;
      for (const HinfNormIteration& it : r.log) any_qz = any_qz || it.used_qz;
      EXPECT_TRUE(any_qz);
    }
    const GridMaximum grid = grid_maximum(g);
    EXPECT_LE(grid.refined, r.norm * (1.0 + kTol + 1e3 * kEps));
    EXPECT_NEAR(r.norm, grid.refined, 1e-8 * grid.refined);
  }
}

// G = U diag(g1, g2) V' with orthogonal U (3 x 3), V (2 x 2): ||G|| = max(||g1||, ||g2||).
// g1 = 0.5 + 1/(s + 1) (peak 1.5 at DC, D != 0), g2 = k wn^2 / (s^2 + 2 zeta wn s + wn^2).
StateSpace rotated_mimo(double k) {
  const double wn = 3.0, zeta = 0.1;
  Matrix A = Matrix::Zero(3, 3), B = Matrix::Zero(3, 2), C = Matrix::Zero(3, 3),
         D = Matrix::Zero(3, 2);
  A(0, 0) = -1.0;
  A.block(1, 1, 2, 2) << 0.0, 1.0, -wn * wn, -2.0 * zeta * wn;
  B(0, 0) = 1.0;
  B(2, 1) = 1.0;
  C(0, 0) = 1.0;
  C(1, 1) = k * wn * wn;
  D(0, 0) = 0.5;
  const Matrix U = Eigen::HouseholderQR<Matrix>(random_matrix(3, 3, 71)).householderQ();
  const Matrix V = Eigen::HouseholderQR<Matrix>(random_matrix(2, 2, 72)).householderQ();
  return StateSpace(A, B * V.transpose(), U * C, U * D * V.transpose());
}

TEST(HinfNorm, MimoWithFeedthroughClosedForm) {
  const double wn = 3.0, zeta = 0.1;
  const double resonance = 1.0 / (2.0 * zeta * std::sqrt(1.0 - zeta * zeta));
  {
    const StateSpace g = rotated_mimo(1.0);  // the resonance dominates
    const HinfNormResult r = hinf_norm(g);
    expect_certified(g, r);
    EXPECT_NEAR(r.norm, resonance, (2 * kTol + 1e3 * kEps) * resonance);
    EXPECT_NEAR(r.peak_frequency, wn * std::sqrt(1.0 - 2.0 * zeta * zeta), 1e-4);
  }
  {
    const StateSpace g = rotated_mimo(0.2);  // 0.2 * 5.025 < 1.5: DC of the D != 0 channel
    const HinfNormResult r = hinf_norm(g);
    expect_certified(g, r);
    EXPECT_NEAR(r.norm, 1.5, (2 * kTol + 1e3 * kEps) * 1.5);
    EXPECT_EQ(r.peak_frequency, 0.0);
  }
}

// A random stable continuous model with the given sizes (D random unless zero_d).
StateSpace random_system(Index n, Index m, Index p, std::uint64_t seed, bool zero_d = false,
                         double ts = 0.0) {
  Matrix D = zero_d ? Matrix::Zero(p, m) : Matrix(0.5 * random_matrix(p, m, seed + 3));
  return StateSpace(random_stable_matrix(n, seed), random_matrix(n, m, seed + 1),
                    random_matrix(p, n, seed + 2), D, ts);
}

TEST(HinfNorm, RandomStableSystemsAgainstDenseGrid) {
  const std::vector<Index> sizes{1, 2, 3, 4, 5, 7, 10, 15, 20, 30, 45, 60};
  int standard_form = 0;
  for (std::size_t k = 0; k < sizes.size(); ++k) {
    const Index n = sizes[k];
    const Index m = 1 + static_cast<Index>(k % 3), p = 1 + static_cast<Index>((k + 1) % 3);
    const StateSpace g = random_system(n, m, p, 1000 + k, k % 2 == 0);
    const HinfNormResult r = hinf_norm(g);
    expect_certified(g, r);
    const GridMaximum grid = grid_maximum(g);
    // The grid evaluates sigma_max with relative rounding error ~ n eps cond; for these
    // well-conditioned models 1e3 eps covers it. It may touch but never exceed the norm.
    EXPECT_LE(grid.grid, r.norm * (1.0 + kTol + 1e3 * kEps)) << "n = " << n;
    EXPECT_LE(grid.refined, r.norm * (1.0 + kTol + 1e3 * kEps)) << "n = " << n;
    EXPECT_NEAR(r.norm, grid.refined, 1e-8 * grid.refined) << "n = " << n;
    EXPECT_LE(r.iterations, 10) << "n = " << n;
    for (const HinfNormIteration& it : r.log) standard_form += it.used_qz ? 0 : 1;
  }
  EXPECT_GT(standard_form, 0);  // the cheaper Er^-1 Mr path is exercised too
}

// ControlSystems.jl#1014: no convergence on 0.5% of random 4-state systems, and
// under-estimation by an older kernel. Random dense A shifted to be stable.
TEST(HinfNorm, ManyRandomFourStateSystemsNeverUnderEstimate) {
  for (std::uint64_t seed = 0; seed < 300; ++seed) {
    Matrix A = random_matrix(4, 4, 5000 + seed);
    const double abscissa = A.eigenvalues().real().maxCoeff();
    A -= (abscissa + 0.05 + 0.5 * (seed % 5)) * Matrix::Identity(4, 4);
    const StateSpace g(A, random_matrix(4, 2, 6000 + seed), random_matrix(2, 4, 7000 + seed),
                       seed % 2 ? Matrix(random_matrix(2, 2, 8000 + seed)) : Matrix::Zero(2, 2));
    const HinfNormResult r = hinf_norm(g);
    expect_certified(g, r);
    const GridMaximum grid = grid_maximum(g);
    EXPECT_LE(grid.refined, r.norm * (1.0 + kTol + 1e3 * kEps)) << "seed " << seed;
    EXPECT_NEAR(r.norm, grid.refined, 1e-8 * grid.refined) << "seed " << seed;
  }
}

TEST(HinfNorm, LogRecordsIncreasingLevels) {
  const StateSpace g = random_system(12, 2, 2, 42);
  const HinfNormResult r = hinf_norm(g);
  expect_certified(g, r);
  ASSERT_FALSE(r.log.empty());
  for (std::size_t i = 0; i + 1 < r.log.size(); ++i) {
    EXPECT_LT(r.log[i].gamma, r.log[i + 1].gamma);
    EXPECT_FALSE(r.log[i].frequencies.empty());  // a level with crossings goes on
    EXPECT_GT(r.log[i].lower_bound, r.log[i].gamma);
    // At a genuine crossing w_i, gamma is a singular value of G(jw_i): sigma_max >= gamma.
    for (double w : r.log[i].frequencies) EXPECT_GE(gain(g, w), r.log[i].gamma * (1 - 1e-6));
  }
  EXPECT_TRUE(r.log.back().frequencies.empty() || r.log.back().lower_bound <= r.log.back().gamma);
}

// Tustin: s = (2/Ts)(z - 1)/(z + 1) maps the unit circle onto the imaginary axis, so
// the discrete model below has the same H-inf norm, at theta = 2 atan(w Ts / 2).
// With a = Ts/2 and W = (I - aA)^-1: Ad = W (I + aA), Bd = 2a W B, Cd = C W,
// Dd = D + a C W B (then zI - Ad = a (z + 1) W^-1 (sI - A)).
StateSpace tustin(const StateSpace& c, double ts) {
  const double a = ts / 2.0;
  const Index n = c.num_states();
  const Matrix W = (Matrix::Identity(n, n) - a * c.A()).inverse();
  return StateSpace(W * (Matrix::Identity(n, n) + a * c.A()), 2.0 * a * W * c.B(), c.C() * W,
                    c.D() + a * c.C() * W * c.B(), ts);
}

TEST(HinfNorm, DiscreteMatchesBilinearContinuousEquivalent) {
  for (std::uint64_t seed : {11u, 12u, 13u, 14u}) {
    const double ts = 0.05 * static_cast<double>(seed - 10);
    const StateSpace c = random_system(6 + seed % 3, 2, 3, seed, seed % 2 == 0);
    const StateSpace d = tustin(c, ts);
    // The construction itself: G_d(z) = G_c(s(z)) at a few points of the circle.
    for (double theta : {0.3, 1.7, 3.0}) {
      const Complex z = std::polar(1.0, theta);
      const Complex s = (2.0 / ts) * (z - 1.0) / (z + 1.0);
      ASSERT_NEAR(sigma_at(d, z), sigma_at(c, s), 1e-11 * sigma_at(c, s));
    }
    const HinfNormResult rc = hinf_norm(c), rd = hinf_norm(d);
    expect_certified(c, rc);
    expect_certified(d, rd);
    EXPECT_NEAR(rd.norm, rc.norm, 4 * kTol * rc.norm) << "seed " << seed;
    // Direct evaluation on the unit circle at the returned frequency, and a dense grid.
    EXPECT_NEAR(sigma_at(d, std::polar(1.0, rd.peak_frequency * ts)), rd.lower_bound,
                1e-12 * rd.lower_bound);
    EXPECT_GE(rd.peak_frequency, 0.0);
    EXPECT_LE(rd.peak_frequency, std::numbers::pi / ts);
    const GridMaximum grid = grid_maximum(d);
    EXPECT_LE(grid.refined, rd.norm * (1.0 + kTol + 1e3 * kEps));
    EXPECT_NEAR(rd.norm, grid.refined, 1e-8 * grid.refined);
    // Peak frequencies correspond through theta = 2 atan(w Ts / 2) when the peak is sharp
    // enough to be unique; compare gains there instead of the (flat-topped) locations.
    const double theta_from_c = 2.0 * std::atan(rc.peak_frequency * ts / 2.0);
    EXPECT_NEAR(sigma_at(d, std::polar(1.0, theta_from_c)), rc.lower_bound, 1e-9 * rc.lower_bound);
  }
}

TEST(HinfNorm, DiscreteLightlyDampedResonanceNearNyquist) {
  // Poles at 0.99999 e^{+-j 3.1}: a peak of ~1e5 close to theta = pi.
  const double r = 0.99999, theta = 3.1, ts = 0.01;
  Matrix A(2, 2), B(2, 1), C(1, 2);
  A << 2 * r * std::cos(theta), -r * r, 1.0, 0.0;
  B << 1.0, 0.0;
  C << 0.0, 1.0;
  const StateSpace g(A, B, C, Matrix::Zero(1, 1), ts);
  const HinfNormResult res = hinf_norm(g);
  expect_certified(g, res);
  const GridMaximum grid = grid_maximum(g);
  EXPECT_GT(res.norm, 1e4);
  // Condition ~ 1/(1 - r) = 1e5 for the evaluation (see the continuous case).
  EXPECT_LE(grid.refined, res.norm * (1.0 + kTol + 1e3 * kEps * 1e5));
  EXPECT_NEAR(res.norm, grid.refined, 1e-8 * grid.refined);
  EXPECT_NEAR(res.peak_frequency * ts, theta, 1e-3);
}

TEST(HinfNorm, UnstableSystemIsInfiniteAndNamesThePole) {
  const StateSpace g(Matrix::Constant(1, 1, 1.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                     Matrix::Zero(1, 1));
  const HinfNormResult r = hinf_norm(g);
  EXPECT_EQ(r.status, HinfNormStatus::unstable);
  EXPECT_EQ(r.norm, kInf);
  EXPECT_NE(r.message.find("unstable pole 1"), std::string::npos) << r.message;
  const StateSpace gd(Matrix::Constant(1, 1, -2.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                      Matrix::Zero(1, 1), 0.1);
  const HinfNormResult rd = hinf_norm(gd);
  EXPECT_EQ(rd.status, HinfNormStatus::unstable);
  EXPECT_EQ(rd.norm, kInf);
  EXPECT_NE(rd.message.find("unstable pole -2"), std::string::npos) << rd.message;
  // B = 0 does not hide the unstable pole of A.
  const StateSpace hidden(Matrix::Constant(1, 1, 1.0), Matrix::Zero(1, 1), Matrix::Ones(1, 1),
                          Matrix::Ones(1, 1));
  EXPECT_EQ(hinf_norm(hidden).status, HinfNormStatus::unstable);
}

TEST(HinfNorm, PoleOnTheBoundaryIsInfinite) {
  HinfNormOptions linf;
  linf.allow_unstable = true;
  // Integrator 1/s, undamped oscillator s/(s^2 + 1), discrete accumulator 1/(z - 1),
  // discrete oscillator with poles e^{+-j 0.5}.
  Matrix osc(2, 2), osc_d(2, 2);
  osc << 0.0, 1.0, -1.0, 0.0;
  osc_d << std::cos(0.5), -std::sin(0.5), std::sin(0.5), std::cos(0.5);
  const std::vector<StateSpace> systems{
      StateSpace(Matrix::Zero(1, 1), Matrix::Ones(1, 1), Matrix::Ones(1, 1), Matrix::Zero(1, 1)),
      StateSpace(osc, Matrix::Ones(2, 1), Matrix::Ones(1, 2), Matrix::Zero(1, 1)),
      StateSpace(Matrix::Ones(1, 1), Matrix::Ones(1, 1), Matrix::Ones(1, 1), Matrix::Zero(1, 1),
                 1.0),
      StateSpace(osc_d, Matrix::Ones(2, 1), Matrix::Ones(1, 2), Matrix::Zero(1, 1), 0.2)};
  for (const StateSpace& g : systems) {
    for (const HinfNormOptions& options : {HinfNormOptions{}, linf}) {
      const HinfNormResult r = hinf_norm(g, options);
      EXPECT_EQ(r.status, HinfNormStatus::pole_on_boundary) << r.message;
      EXPECT_EQ(r.norm, kInf);
      EXPECT_NE(r.message.find("pole"), std::string::npos);
      EXPECT_NE(r.message.find(g.is_discrete() ? "unit circle" : "imaginary axis"),
                std::string::npos)
          << r.message;
    }
  }
}

TEST(HinfNorm, LinfNormOfUnstableSystems) {
  HinfNormOptions linf;
  linf.allow_unstable = true;
  // 1/(s - 1): |G(jw)| = 1/sqrt(1 + w^2), L-inf norm 1 at DC.
  const StateSpace g1(Matrix::Constant(1, 1, 1.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                      Matrix::Zero(1, 1));
  const HinfNormResult r1 = hinf_norm(g1, linf);
  expect_certified(g1, r1);
  EXPECT_NEAR(r1.norm, 1.0, 2 * kTol + 8 * kEps);
  EXPECT_EQ(r1.peak_frequency, 0.0);
  // wn^2/(s^2 - 2 zeta wn s + wn^2) has the same |G(jw)| as the stable one.
  const double zeta = 0.02, wn = 5.0;
  const StateSpace g2 = second_order(wn, -zeta);
  const HinfNormResult r2 = hinf_norm(g2, linf);
  expect_certified(g2, r2);
  const double peak = 1.0 / (2.0 * zeta * std::sqrt(1.0 - zeta * zeta));
  EXPECT_NEAR(r2.norm, peak, (2 * kTol + 1e3 * kEps) * peak);
  // A mixed random model (stable + anti-stable parts) against the grid.
  const Index n = 8;
  // Stable (5 poles) and anti-stable (3 poles) parts, mixed by a well-conditioned T.
  Matrix J = Matrix::Zero(n, n);
  J.topLeftCorner(5, 5) = random_stable_matrix(5, 99);
  J.bottomRightCorner(3, 3) = -random_stable_matrix(3, 98);
  const Matrix T = Matrix::Identity(n, n) + 0.2 * random_matrix(n, n, 97);
  const Matrix A = T * J * T.inverse();
  const StateSpace g3(A, random_matrix(n, 2, 100), random_matrix(2, n, 101),
                      random_matrix(2, 2, 102));
  ASSERT_GT(g3.A().eigenvalues().real().maxCoeff(), 0.0);
  EXPECT_EQ(hinf_norm(g3).status, HinfNormStatus::unstable);
  const HinfNormResult r3 = hinf_norm(g3, linf);
  expect_certified(g3, r3);
  const GridMaximum grid = grid_maximum(g3);
  EXPECT_LE(grid.refined, r3.norm * (1.0 + kTol + 1e3 * kEps));
  EXPECT_NEAR(r3.norm, grid.refined, 1e-8 * grid.refined);
}

TEST(HinfNorm, StaticGainIsSigmaMaxOfD) {
  Matrix D(2, 3);
  D << 1.0, 2.0, 0.0, -1.0, 0.5, 3.0;
  const double expected = Eigen::JacobiSVD<Matrix>(D).singularValues()(0);
  for (double ts : {0.0, 0.1}) {
    const HinfNormResult r = hinf_norm(StateSpace::gain(D, ts));
    EXPECT_EQ(r.status, HinfNormStatus::ok);
    EXPECT_NEAR(r.norm, expected, 4 * kEps * expected);
    EXPECT_EQ(r.lower_bound, r.upper_bound);
    EXPECT_EQ(r.peak_frequency, 0.0);
    EXPECT_EQ(r.iterations, 0);
  }
  EXPECT_EQ(hinf_norm(StateSpace::gain(Matrix::Zero(2, 0))).norm, 0.0);
  // B = 0: G = D although A has dynamics.
  const StateSpace g(random_stable_matrix(3, 5), Matrix::Zero(3, 3), random_matrix(2, 3, 6), D);
  EXPECT_NEAR(hinf_norm(g).norm, expected, 4 * kEps * expected);
}

TEST(HinfNorm, ZeroTransferFunctionFromNonzeroData) {
  // C (sI - A)^-1 B = 0 with B, C != 0 (the mode is unobservable): norm 0.
  Matrix A(2, 2), B(2, 1), C(1, 2);
  A << -1.0, 0.0, 0.0, -2.0;
  B << 1.0, 0.0;
  C << 0.0, 1.0;
  const HinfNormResult r = hinf_norm(StateSpace(A, B, C, Matrix::Zero(1, 1)));
  EXPECT_EQ(r.status, HinfNormStatus::ok) << r.message;
  // Every evaluation is exactly 0; the certificate is the tiny level tested
  // (1e-14 ||B|| ||C|| / ||A||, see hinf_norm), and the norm its midpoint.
  EXPECT_EQ(r.lower_bound, 0.0);
  EXPECT_GT(r.upper_bound, 0.0);
  EXPECT_LE(r.upper_bound, 1e-14 / std::sqrt(5.0) * (1 + 1e-12));
  EXPECT_EQ(r.iterations, 1);
}

TEST(HinfNorm, TighterToleranceTightensTheBracket) {
  const StateSpace g = random_system(9, 2, 2, 77);
  HinfNormOptions options;
  options.relative_tolerance = 1e-14;
  const HinfNormResult tight = hinf_norm(g, options);
  expect_certified(g, tight, 1e-14);
  options.relative_tolerance = 1e-3;
  const HinfNormResult loose = hinf_norm(g, options);
  expect_certified(g, loose, 1e-3);
  EXPECT_LE(loose.lower_bound, tight.upper_bound);
  EXPECT_GE(loose.upper_bound, tight.lower_bound);
}

TEST(HinfNorm, IterationLimitReportsNotConverged) {
  // Start far from the peak: a model whose resonance is not among the test frequencies is
  // hard to construct, so allow a single solve on a model that needs more.
  bool seen = false;
  for (std::uint64_t seed = 0; seed < 40 && !seen; ++seed) {
    const StateSpace g = random_system(20, 2, 2, 300 + seed);
    HinfNormOptions options;
    options.max_iterations = 1;
    const HinfNormResult r = hinf_norm(g, options);
    if (r.status == HinfNormStatus::not_converged) {
      seen = true;
      EXPECT_EQ(r.upper_bound, kInf);
      EXPECT_EQ(r.norm, r.lower_bound);
      EXPECT_NE(r.message.find("no convergence in 1 iterations"), std::string::npos);
      EXPECT_LE(r.lower_bound, hinf_norm(g).upper_bound);
    } else {
      expect_certified(g, r);
    }
  }
  EXPECT_TRUE(seen);
}

TEST(HinfNorm, ScalarLagAcrossTheDoubleRange) {
  // Issue 18: A = -1e308, B = C = 1e308 said "pole -1e+308 lies on the imaginary axis (distance
  // 1e+308 <= inf)". G = c b / (s + a): ||G||_inf = |c b| / a at w = 0, for a, b, c over the
  // double range (powers of 10, so no internal power-of-2 scaling is exact by construction).
  HinfNormOptions tight;
  tight.relative_tolerance = 1e-15;
  int checked = 0;
  for (int ea = -300; ea <= 308; ea += 76) {
    for (int eb = -300; eb <= 300; eb += 100) {
      for (int ec : {-300, -5, 0, 150, 308}) {
        const long double exact = std::pow(10.0L, eb + ec - ea);
        if (exact > 1e307L || exact < 1e-307L) continue;
        const double a = std::pow(10.0, ea), b = std::pow(10.0, eb), c = std::pow(10.0, ec);
        const StateSpace g(Matrix::Constant(1, 1, -a), Matrix::Constant(1, 1, b),
                           Matrix::Constant(1, 1, c), Matrix::Zero(1, 1));
        const HinfNormResult r = hinf_norm(g, tight);
        ASSERT_EQ(r.status, HinfNormStatus::ok) << a << " " << b << " " << c << ": " << r.message;
        const double expected = double(static_cast<long double>(c) * b / a);
        EXPECT_NEAR(r.norm / expected, 1.0, 2e-15 + 8 * kEps) << a << " " << b << " " << c;
        EXPECT_EQ(r.peak_frequency, 0.0);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 100);
  const StateSpace huge(Matrix::Constant(1, 1, -1e308), Matrix::Constant(1, 1, 1e308),
                        Matrix::Constant(1, 1, 1e308), Matrix::Zero(1, 1));
  const HinfNormResult r = hinf_norm(huge);
  expect_certified(huge, r);
  EXPECT_NEAR(r.norm, 1e308, 2 * kTol * 1e308);
}

TEST(HinfNorm, PolesThreeHundredDecadesApartAreNotOnTheAxis) {
  // Issue 18: diag(-1e300, -1) said the pole lies on the imaginary axis (the tolerance
  // 100 eps ||A||_F overflowed; without overflow it is 2e286 > 1). Both poles are exact
  // (isolated) eigenvalues. G = c1 b1 / (s + 1e300) + c2 b2 / (s + 1), all terms >= 0 at w = 0.
  for (double b1 : {1.0, 1e150, 1e300}) {
    Matrix A(2, 2), B(2, 1), C(1, 2);
    A << -1e300, 0.0, 0.0, -1.0;
    B << b1, 1.0;
    C << 1.0, 1.0;
    const StateSpace g(A, B, C, Matrix::Zero(1, 1));
    const HinfNormResult r = hinf_norm(g);
    expect_certified(g, r);
    EXPECT_NEAR(r.norm, b1 / 1e300 + 1.0, 2 * kTol * (b1 / 1e300 + 1.0)) << b1;
    EXPECT_EQ(r.peak_frequency, 0.0);
  }
  // A coupled (irreducible) block keeps the normwise tolerance: its eigenvalue 1e-20
  // (lambda^2 + lambda - 1e-20 = 0) beside -1 is within rounding of the axis.
  Matrix A(2, 2);
  A << -1.0, 1.0, 1e-20, 0.0;
  const HinfNormResult r =
      hinf_norm(StateSpace(A, Matrix::Ones(2, 1), Matrix::Ones(1, 2), Matrix::Zero(1, 1)));
  EXPECT_EQ(r.status, HinfNormStatus::pole_on_boundary) << r.message;
}

TEST(HinfNorm, ResonancesAtExtremeFrequenciesAndGains) {
  // G(s) = K wn^2 / (s^2 + 2 zeta wn s + wn^2) with wn and K over 600 decades: the norm is
  // K / (2 zeta sqrt(1 - zeta^2)) at wn sqrt(1 - 2 zeta^2), whatever the frequency scale.
  for (double wn : {1e-150, 1e-40, 1e100, 1e150}) {
    for (double K : {1e-250, 1.0, 1e250}) {
      const double zeta = 0.05;
      Matrix A(2, 2), B(2, 1), C(1, 2);
      A << 0.0, wn, -wn, -2.0 * zeta * wn;  // balanced form: x2 scaled by wn
      B << 0.0, std::sqrt(K) * wn;
      C << std::sqrt(K), 0.0;
      const StateSpace g(A, B, C, Matrix::Zero(1, 1));
      const HinfNormResult r = hinf_norm(g);
      ASSERT_EQ(r.status, HinfNormStatus::ok) << wn << " " << K << ": " << r.message;
      const double peak = K / (2.0 * zeta * std::sqrt(1.0 - zeta * zeta));
      EXPECT_NEAR(r.norm / peak, 1.0, 2 * kTol + 1e-13) << wn << " " << K;
      EXPECT_NEAR(r.peak_frequency / (wn * std::sqrt(1.0 - 2.0 * zeta * zeta)), 1.0, 1e-4)
          << wn << " " << K;
      EXPECT_LE(r.lower_bound, r.norm);
      EXPECT_LE(r.norm, r.upper_bound);
    }
  }
}

TEST(HinfNorm, ScaledRandomFamiliesObeyTheScalingLaws) {
  // (alpha A, alpha B, C, D) realizes G(s / alpha): the same norm at alpha times the peak
  // frequency; (A, beta B, gamma C, beta gamma D) has beta gamma times the norm. alpha, beta,
  // gamma are powers of 10, fixed seeds.
  int checked = 0;
  for (std::uint64_t seed : {91u, 92u, 93u}) {
    const StateSpace base = random_system(5, 2, 2, seed);
    const HinfNormResult reference = hinf_norm(base);
    ASSERT_EQ(reference.status, HinfNormStatus::ok) << reference.message;
    for (double alpha : {1e-280, 1e-100, 1e120, 1e290}) {
      for (double bg : {1e-140, 1.0, 1e140}) {
        if (std::abs(std::log10(alpha) + std::log10(bg)) > 300.0)
          continue;  // alpha bg B: no double
        ++checked;
        const StateSpace g(alpha * base.A(), alpha * bg * base.B(), bg * base.C(),
                           bg * bg * base.D());
        const HinfNormResult r = hinf_norm(g);
        ASSERT_EQ(r.status, HinfNormStatus::ok) << alpha << " " << bg << ": " << r.message;
        EXPECT_NEAR(r.norm / (bg * bg * reference.norm), 1.0, 4 * kTol + 1e-12)
            << "seed " << seed << " alpha " << alpha << " bg " << bg;
        if (reference.peak_frequency > 0.0 && std::isfinite(reference.peak_frequency)) {
          EXPECT_NEAR(r.peak_frequency / (alpha * reference.peak_frequency), 1.0, 1e-3)
              << "seed " << seed << " alpha " << alpha;
        }
      }
    }
  }
  EXPECT_EQ(checked, 30);
}

TEST(HinfNorm, NormOutsideTheDoubleRangeIsAClearError) {
  // 1e200 * 1e200 / 1 = 1e400 and 1e-200 * 1e-200 / 1 = 1e-400 are no normal doubles.
  for (const auto& [bc, word] : {std::pair{1e200, "overflows"}, std::pair{1e-200, "underflows"}}) {
    const StateSpace g(Matrix::Constant(1, 1, -1.0), Matrix::Constant(1, 1, bc),
                       Matrix::Constant(1, 1, bc), Matrix::Zero(1, 1));
    try {
      hinf_norm(g);
      ADD_FAILURE() << "no error for b = c = " << bc;
    } catch (const InvalidInput& error) {
      EXPECT_NE(std::string(error.what()).find(word), std::string::npos) << error.what();
    }
  }
}

TEST(HinfNorm, RejectsBadOptions) {
  const StateSpace g = random_system(3, 1, 1, 1);
  for (double tol : {0.0, -1e-3, 1e-16, 0.9, std::numeric_limits<double>::quiet_NaN()}) {
    HinfNormOptions options;
    options.relative_tolerance = tol;
    EXPECT_THROW(hinf_norm(g, options), InvalidInput) << tol;
  }
  HinfNormOptions options;
  options.max_iterations = 0;
  EXPECT_THROW(hinf_norm(g, options), InvalidInput);
  EXPECT_STREQ(to_string(HinfNormStatus::pole_on_boundary), "pole_on_boundary");
}

// Open-loop ||P11|| (w -> z) of COMPleib plants; references from AB13DD with TOL 1e-12
// (docs/algorithms.md section 3), given to 10 significant digits.
TEST(HinfNorm, CompleibOpenLoopReferences) {
  struct Reference {
    const char* name;
    double norm;
    double frequency;
  };
  const std::vector<Reference> references{
      {"EB1", 39.95256925, 0.999996}, {"JE1", 368.9424009, 4.42341}, {"PSM", 4.232775133, 3.09328},
      {"HF1", 1.414213562, 0.0},      {"UWV", 6284.280862, 0.0},     {"AGS", 8.182027455, 0.0},
      {"MFP", 83.25409848, 0.324557}};
  KESTREL_REQUIRE_SHARED(dir, "compleib/json");
  for (const Reference& ref : references) {
    const io::ModelFile file = io::read_model(dir / (std::string(ref.name) + ".json"));
    ASSERT_TRUE(file.partition.has_value()) << ref.name;
    const Index nw = file.model.num_inputs() - file.partition->ncon;
    const Index nz = file.model.num_outputs() - file.partition->nmeas;
    std::vector<Index> outputs(static_cast<std::size_t>(nz)), inputs(static_cast<std::size_t>(nw));
    for (Index i = 0; i < nz; ++i) outputs[static_cast<std::size_t>(i)] = i;
    for (Index i = 0; i < nw; ++i) inputs[static_cast<std::size_t>(i)] = i;
    const StateSpace p11 = select(file.model, outputs, inputs);
    HinfNormOptions options;
    options.relative_tolerance = 1e-12;
    const HinfNormResult r = hinf_norm(p11, options);
    expect_certified(p11, r, 1e-12);
    EXPECT_NEAR(r.norm, ref.norm, 1e-8 * ref.norm) << ref.name << ": " << r.message;
    // The reference frequency has 6 digits; the gain there must be the norm to the
    // accuracy that a 6-digit frequency allows on a peak: check loosely, relative 1e-4.
    EXPECT_NEAR(gain(p11, ref.frequency), r.norm, 1e-4 * r.norm) << ref.name;
    EXPECT_LE(gain(p11, ref.frequency), r.norm * (1.0 + 1e-12 + 1e3 * kEps)) << ref.name;
  }
}

#ifdef KESTREL_HAVE_SLICOT
struct Ab13ddResult {
  int info = 0;
  double norm = 0.0;
  double frequency = 0.0;
};

Ab13ddResult slicot_norm(const StateSpace& g, double tol) {
  int n = static_cast<int>(g.num_states()), m = static_cast<int>(g.num_inputs()),
      p = static_cast<int>(g.num_outputs());
  Matrix A = g.A(), B = g.B(), C = g.C(), D = g.D();
  double e_dummy = 0.0;
  double fpeak[2] = {0.0, 1.0}, gpeak[2] = {0.0, 0.0};
  const int lda = std::max(1, n), lde = 1, ldb = std::max(1, n), ldc = std::max(1, p),
            ldd = std::max(1, p);
  // The documented upper bound on LDWORK, and the documented LCWORK.
  const int ldwork = std::max(1, 15 * n * n + p * p + m * m + (6 * n + 3) * (p + m) + 4 * p * m +
                                     n * m + 22 * n + 7 * std::min(p, m));
  const int lcwork = std::max(1, (n + m) * (n + p) + 2 * std::min(p, m) + std::max(p, m));
  std::vector<int> iwork(static_cast<std::size_t>(std::max(1, n)));
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  std::vector<std::complex<double>> cwork(static_cast<std::size_t>(lcwork));
  const char dico = g.is_discrete() ? 'D' : 'C', jobe = 'I', equil = 'S', jobd = 'D';
  Ab13ddResult result;
  ab13dd_(&dico, &jobe, &equil, &jobd, &n, &m, &p, fpeak, A.data(), &lda, &e_dummy, &lde, B.data(),
          &ldb, C.data(), &ldc, D.data(), &ldd, gpeak, &tol, iwork.data(), dwork.data(), &ldwork,
          cwork.data(), &lcwork, &result.info, 1, 1, 1, 1);
  result.norm = gpeak[1] == 0.0 ? kInf : gpeak[0] / gpeak[1];
  // AB13DD returns theta for discrete systems; report rad/s like hinf_norm.
  result.frequency = fpeak[1] == 0.0 ? kInf : fpeak[0] / fpeak[1];
  if (g.is_discrete()) result.frequency /= g.sample_time();
  return result;
}

TEST(HinfNorm, AgreesWithSlicotAb13dd) {
  HinfNormOptions options;
  options.relative_tolerance = 1e-12;
  int compared = 0;
  for (std::uint64_t seed = 0; seed < 24; ++seed) {
    const Index n = 2 + static_cast<Index>(seed % 12) * 3;
    const Index m = 1 + static_cast<Index>(seed % 3), p = 1 + static_cast<Index>((seed / 3) % 3);
    const double ts = seed % 4 == 3 ? 0.1 : 0.0;
    StateSpace g = random_system(n, m, p, 900 + 10 * seed, seed % 2 == 1);
    if (ts > 0.0) g = tustin(g, ts);
    const HinfNormResult r = hinf_norm(g, options);
    expect_certified(g, r, 1e-12);
    const Ab13ddResult ref = slicot_norm(g, 1e-12);
    ASSERT_EQ(ref.info, 0) << "seed " << seed;
    // Both bracket the norm to 1e-12; the rest is the rounding of two evaluations.
    EXPECT_NEAR(r.norm, ref.norm, 1e-10 * ref.norm) << "seed " << seed << " n " << n;
    ++compared;
  }
  EXPECT_EQ(compared, 24);
}
#endif

}  // namespace
}  // namespace kestrel::lti
