// Exact certificate |W(jw)| >= c_k on [w_k, w_{k+1}] by Bernstein coefficients of
// P(t) = K^2 N(x(t)) - c_k^2 D(x(t)), x(t) = x_k + (x_{k+1} - x_k) t, t in [0, 1]
// (Lane-Riesenfeld 1981 / Rouillier-Zimmermann 2004 style subdivision for real-root isolation):
// if every Bernstein coefficient of P on [t0, t1] is >= 0 then P >= 0 there (the Bernstein basis
// is nonnegative and sums to 1); the end coefficients are the values P(t0), P(t1), so a negative
// one is a counterexample; otherwise the piece is split at its midpoint by de Casteljau.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <vector>

#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/weights/w1_fit.hpp"
#include "power_spectrum.hpp"

namespace kestrel::weights {
namespace detail {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kDbPerNeper2 = 10.0 / std::numbers::ln10;  // dB per unit of ln |W|^2
constexpr int kMaxSubdivisionDepth = 48;

using Poly = std::vector<double>;  // increasing powers of t

Poly multiply(const Poly& a, const Poly& b) {
  Poly c(a.size() + b.size() - 1, 0.0);
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) c[i + j] += a[i] * b[j];
  return c;
}

// q(x_a + h t) as a polynomial in t with the bound on |terms| (for the rounding bound), both
// divided by their largest coefficient; returns ln of that scale.
double local_factor(const PowerFactor& f, double x_a, double h, Poly& p, Poly& abs_p) {
  if (!f.quadratic) {
    p = {x_a + f.center, h};
    abs_p = p;
  } else {
    const double e = x_a - f.center;
    p = {e * e + f.beta * x_a, 2.0 * e * h + f.beta * h, h * h};
    abs_p = {p[0], 2.0 * std::abs(e) * h + f.beta * h, h * h};
  }
  const double scale = *std::max_element(abs_p.begin(), abs_p.end());
  for (std::size_t i = 0; i < p.size(); ++i) {
    p[i] /= scale;
    abs_p[i] /= scale;
  }
  return std::log(scale);
}

// Power coefficients on [0, 1] to Bernstein coefficients: b_j = sum_{i<=j} C(j,i)/C(n,i) a_i.
Poly to_bernstein(const Poly& a) {
  const std::size_t n = a.size() - 1;
  Poly b(a.size(), 0.0);
  for (std::size_t j = 0; j <= n; ++j) {
    double ratio = 1.0;  // C(j, i) / C(n, i), starting at i = 0
    double sum = 0.0;
    for (std::size_t i = 0; i <= j; ++i) {
      sum += ratio * a[i];
      ratio *= static_cast<double>(j - i) / static_cast<double>(n - i);
    }
    b[j] = sum;
  }
  return b;
}

// de Casteljau at t = 1/2.
void split(const Poly& b, Poly& left, Poly& right) {
  Poly work = b;
  const std::size_t n = b.size() - 1;
  left.assign(b.size(), 0.0);
  right.assign(b.size(), 0.0);
  left[0] = work[0];
  right[n] = work[n];
  for (std::size_t level = 1; level <= n; ++level) {
    for (std::size_t i = 0; i + level <= n; ++i) work[i] = 0.5 * (work[i] + work[i + 1]);
    left[level] = work[0];
    right[n - level] = work[n - level];
  }
}

enum class IntervalOutcome { kProven, kCounterexample, kInconclusive };

// Proves P >= 0 on [0, 1] up to the rounding bound tol_j = gamma * abs_j; t_fail receives the
// counterexample or the unresolved point.
IntervalOutcome prove_nonnegative(const Poly& power, const Poly& abs_power, double& t_fail) {
  const double gamma = (8.0 * static_cast<double>(power.size()) + 32.0) * kEps;
  struct Piece {
    Poly b, abs_b;
    double t0, t1;
    int depth;
  };
  std::vector<Piece> stack;
  stack.push_back({to_bernstein(power), to_bernstein(abs_power), 0.0, 1.0, 0});
  while (!stack.empty()) {
    Piece piece = std::move(stack.back());
    stack.pop_back();
    const std::size_t n = piece.b.size() - 1;
    bool all_nonnegative = true;
    for (std::size_t j = 0; j <= n; ++j)
      if (piece.b[j] < -gamma * piece.abs_b[j]) all_nonnegative = false;
    if (all_nonnegative) continue;
    if (piece.b[0] < -gamma * piece.abs_b[0]) {
      t_fail = piece.t0;
      return IntervalOutcome::kCounterexample;
    }
    if (piece.b[n] < -gamma * piece.abs_b[n]) {
      t_fail = piece.t1;
      return IntervalOutcome::kCounterexample;
    }
    const double mid = 0.5 * (piece.t0 + piece.t1);
    if (piece.depth >= kMaxSubdivisionDepth) {
      t_fail = mid;
      return IntervalOutcome::kInconclusive;
    }
    Piece left{{}, {}, piece.t0, mid, piece.depth + 1};
    Piece right{{}, {}, mid, piece.t1, piece.depth + 1};
    split(piece.b, left.b, right.b);
    split(piece.abs_b, left.abs_b, right.abs_b);
    stack.push_back(std::move(right));
    stack.push_back(std::move(left));
  }
  return IntervalOutcome::kProven;
}

// Minimum over t in [0, 1] of g(t) = ln|W|^2(x_a + h t) - ln c^2: 9 samples, then golden-section
// search around the best one (the margin is smooth and, on one grid interval, has at most a few
// local minima).
double minimum_log_margin(const PowerSpectrum& s, double x_a, double h, double log_c2,
                          double& t_min) {
  const auto g = [&](double t) { return s.log_magnitude2(x_a + h * t) - log_c2; };
  constexpr int kSamples = 8;
  int best = 0;
  double best_value = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= kSamples; ++i) {
    const double v = g(static_cast<double>(i) / kSamples);
    if (v < best_value || i == 0) {
      best_value = v;
      best = i;
    }
  }
  t_min = static_cast<double>(best) / kSamples;
  double lo = std::max(0.0, (best - 1.0) / kSamples), hi = std::min(1.0, (best + 1.0) / kSamples);
  constexpr double kGolden = 0.6180339887498949;
  double a = hi - kGolden * (hi - lo), b = lo + kGolden * (hi - lo);
  double ga = g(a), gb = g(b);
  for (int it = 0; it < 40; ++it) {
    if (ga < gb) {
      hi = b;
      b = a;
      gb = ga;
      a = hi - kGolden * (hi - lo);
      ga = g(a);
    } else {
      lo = a;
      a = b;
      ga = gb;
      b = lo + kGolden * (hi - lo);
      gb = g(b);
    }
  }
  if (ga < best_value) {
    best_value = ga;
    t_min = a;
  }
  if (gb < best_value) {
    best_value = gb;
    t_min = b;
  }
  return best_value;
}

}  // namespace

double PowerSpectrum::log_magnitude2(double x) const {
  double value = log_gain2;
  for (const PowerFactor& f : num) value += std::log(f.value(x));
  for (const PowerFactor& f : den) value -= std::log(f.value(x));
  return value;
}

void validate_grid(const Vector& w, const Vector& radius) {
  if (w.size() < 2) {
    throw InvalidInput("w: expected at least 2 frequencies, got " + std::to_string(w.size()));
  }
  if (radius.size() != w.size()) {
    throw InvalidInput("radius: expected " + std::to_string(w.size()) +
                       " values (one per frequency), got " + std::to_string(radius.size()));
  }
  for (Index k = 0; k < w.size(); ++k) {
    if (!std::isfinite(w(k)) || w(k) <= 0.0) {
      std::ostringstream os;
      os << "w: expected finite frequencies > 0 rad/s, got w[" << k << "] = " << w(k);
      throw InvalidInput(os.str());
    }
    if (k > 0 && !(w(k) > w(k - 1))) {
      std::ostringstream os;
      os << "w: expected strictly increasing frequencies, got w[" << k << "] = " << w(k)
         << " after w[" << k - 1 << "] = " << w(k - 1);
      throw InvalidInput(os.str());
    }
    if (!std::isfinite(radius(k)) || radius(k) <= 0.0) {
      std::ostringstream os;
      os << "radius: expected finite values > 0, got radius[" << k << "] = " << radius(k);
      throw InvalidInput(os.str());
    }
  }
}

double excess_lower_bound_db(const Vector& radius) {
  // |W(jw_k)| >= c_{k-1} and >= c_k (the two intervals meeting at w_k), so the excess at w_k is
  // at least max(r_{k-1}, r_k, r_{k+1}) / r_k whatever W is.
  const Index count = radius.size();
  double bound = 0.0;
  for (Index k = 0; k < count; ++k) {
    double e = radius(k);
    if (k > 0) e = std::max(e, radius(k - 1));
    if (k + 1 < count) e = std::max(e, radius(k + 1));
    bound = std::max(bound, 20.0 * std::log10(e / radius(k)));
  }
  return bound;
}

WeightCertificate certify_power_spectrum(const PowerSpectrum& spectrum, const Vector& w,
                                         const Vector& radius) {
  WeightCertificate cert;
  const Index count = w.size();
  // Excess over the raw radius at the grid points.
  Vector excess(count);
  for (Index k = 0; k < count; ++k) {
    excess(k) = kDbPerNeper2 * (spectrum.log_magnitude2(w(k) * w(k)) - 2.0 * std::log(radius(k)));
  }
  Index worst = 0;
  cert.max_excess_db = excess.maxCoeff(&worst);
  cert.max_excess_frequency = w(worst);
  cert.mean_excess_db = excess.mean();
  cert.excess_lower_bound_db = excess_lower_bound_db(radius);
  cert.max_envelope_excess_db = -std::numeric_limits<double>::infinity();
  for (Index k = 0; k < count; ++k) {
    double e = radius(k);
    if (k > 0) e = std::max(e, radius(k - 1));
    if (k + 1 < count) e = std::max(e, radius(k + 1));
    cert.max_envelope_excess_db =
        std::max(cert.max_envelope_excess_db, excess(k) - 20.0 * std::log10(e / radius(k)));
  }
  for (Index k = 0; k + 1 < count; ++k) {
    cert.area_db_decade +=
        0.5 * (excess(k) + excess(k + 1)) * (std::log10(w(k + 1)) - std::log10(w(k)));
  }
  if (!std::isfinite(spectrum.log_gain2)) {
    cert.min_margin_db = -std::numeric_limits<double>::infinity();
    cert.tightest_frequency = w(0);
    cert.failed_intervals = count - 1;
    cert.failed_frequency = w(0);
    cert.message = "not certified: W is identically zero";
    return cert;
  }

  // Normalized local factors are shared by all intervals' bookkeeping.
  cert.min_margin_db = std::numeric_limits<double>::infinity();
  Poly p, abs_p;
  std::ostringstream first_failure;
  for (Index k = 0; k + 1 < count; ++k) {
    const double x_a = w(k) * w(k), x_b = w(k + 1) * w(k + 1), h = x_b - x_a;
    const double c = std::max(radius(k), radius(k + 1));
    const double log_c2 = 2.0 * std::log(c);

    double t_min = 0.0;
    const double margin = kDbPerNeper2 * minimum_log_margin(spectrum, x_a, h, log_c2, t_min);
    if (margin < cert.min_margin_db) {
      cert.min_margin_db = margin;
      cert.tightest_frequency = std::sqrt(x_a + h * t_min);
    }

    Poly num{1.0}, abs_num{1.0}, den{1.0}, abs_den{1.0};
    double log_scale = log_c2 - spectrum.log_gain2;  // ln rho, P ~ num - rho den
    for (const PowerFactor& f : spectrum.num) {
      log_scale -= local_factor(f, x_a, h, p, abs_p);
      num = multiply(num, p);
      abs_num = multiply(abs_num, abs_p);
    }
    for (const PowerFactor& f : spectrum.den) {
      log_scale += local_factor(f, x_a, h, p, abs_p);
      den = multiply(den, p);
      abs_den = multiply(abs_den, abs_p);
    }
    // Scale the larger side to 1 so that neither term over- or underflows.
    const double num_weight = log_scale > 0.0 ? std::exp(-log_scale) : 1.0;
    const double den_weight = log_scale > 0.0 ? 1.0 : std::exp(log_scale);
    const std::size_t size = std::max(num.size(), den.size());
    Poly diff(size, 0.0), abs_diff(size, 0.0);
    for (std::size_t i = 0; i < num.size(); ++i) {
      diff[i] += num_weight * num[i];
      abs_diff[i] += num_weight * abs_num[i];
    }
    for (std::size_t i = 0; i < den.size(); ++i) {
      diff[i] -= den_weight * den[i];
      abs_diff[i] += den_weight * abs_den[i];
    }
    double t_fail = 0.0;
    const IntervalOutcome outcome = prove_nonnegative(diff, abs_diff, t_fail);
    if (outcome != IntervalOutcome::kProven) {
      if (cert.failed_intervals == 0) {
        cert.failed_frequency = std::sqrt(x_a + h * t_fail);
        first_failure << (outcome == IntervalOutcome::kCounterexample
                              ? "|W| < envelope at w = "
                              : "inconclusive (tangency within rounding) near w = ")
                      << cert.failed_frequency << " rad/s in [" << w(k) << ", " << w(k + 1)
                      << "], envelope " << c;
      }
      ++cert.failed_intervals;
    }
  }
  cert.certified = cert.failed_intervals == 0;
  std::ostringstream os;
  if (cert.certified) {
    os << "certified on " << count - 1 << " intervals: min margin " << cert.min_margin_db
       << " dB at " << cert.tightest_frequency << " rad/s";
  } else {
    os << "not certified: " << cert.failed_intervals << " of " << count - 1
       << " intervals fail, first " << first_failure.str() << "; min margin " << cert.min_margin_db
       << " dB at " << cert.tightest_frequency << " rad/s";
  }
  cert.message = os.str();
  return cert;
}

// Groups eigenvalues into |.|^2 factors: real roots give linear factors, each pair with positive
// imaginary part a quadratic one (its conjugate is skipped). Eigen's real eigen-solvers return
// exact conjugate pairs and exactly real eigenvalues of 1x1 blocks.
void add_factors(const ComplexVector& roots, std::vector<PowerFactor>& out) {
  for (Index i = 0; i < roots.size(); ++i) {
    const double sigma = roots(i).real(), nu = roots(i).imag();
    if (nu == 0.0) {
      out.push_back({false, sigma * sigma, 0.0});
    } else if (nu > 0.0) {
      out.push_back({true, sigma * sigma + nu * nu, 4.0 * sigma * sigma});
    }
  }
}

}  // namespace detail

WeightCertificate certify_weight(const lti::StateSpace& W, const Vector& w, const Vector& radius) {
  detail::validate_grid(w, radius);
  if (W.num_inputs() != 1 || W.num_outputs() != 1) {
    throw InvalidInput("W: expected a SISO weight, got " + std::to_string(W.num_outputs()) + "x" +
                       std::to_string(W.num_inputs()));
  }
  if (W.is_discrete()) {
    throw InvalidInput("W: expected a continuous-time weight, got sample time " +
                       std::to_string(W.sample_time()));
  }
  const Index n = W.num_states();
  ComplexVector poles(0), zeros(0);
  const double d = W.D()(0, 0);
  if (n > 0) {
    poles = Eigen::EigenSolver<Matrix>(W.A(), false).eigenvalues();
    if (d != 0.0) {
      // SISO: det(sI - A + B C / d) = det(sI - A) (1 + C (sI - A)^-1 B / d).
      zeros = Eigen::EigenSolver<Matrix>(W.A() - W.B() * W.C() / d, false).eigenvalues();
    } else {
      // Finite generalized eigenvalues of the Rosenbrock pencil [A B; C 0] - s [I 0; 0 0].
      Matrix M = Matrix::Zero(n + 1, n + 1), E = Matrix::Zero(n + 1, n + 1);
      M.topLeftCorner(n, n) = W.A();
      M.topRightCorner(n, 1) = W.B();
      M.bottomLeftCorner(1, n) = W.C();
      E.topLeftCorner(n, n).setIdentity();
      Eigen::GeneralizedEigenSolver<Matrix> ges(M, E, false);
      const double scale = M.norm();
      std::vector<Complex> finite;
      for (Index i = 0; i < n + 1; ++i) {
        const Complex alpha(ges.alphas()(i).real(), ges.alphas()(i).imag());
        const double beta = ges.betas()(i);
        if (std::abs(beta) > 1e-10 * std::max(scale, std::abs(alpha)))
          finite.push_back(alpha / beta);
      }
      zeros.resize(static_cast<Index>(finite.size()));
      for (std::size_t i = 0; i < finite.size(); ++i) zeros(static_cast<Index>(i)) = finite[i];
    }
  }
  detail::PowerSpectrum spectrum;
  detail::add_factors(zeros, spectrum.num);
  detail::add_factors(poles, spectrum.den);

  // Gain from the direct response at the grid point of largest |W|; then consistency everywhere.
  const lti::FrequencyResponse response = lti::frequency_response(W, w);
  Vector log_direct(w.size());
  for (Index k = 0; k < w.size(); ++k) {
    log_direct(k) = 2.0 * std::log(std::abs(response.at(k)(0, 0)));
  }
  Index best = 0;
  log_direct.maxCoeff(&best);
  spectrum.log_gain2 = 0.0;
  spectrum.log_gain2 = log_direct(best) - spectrum.log_magnitude2(w(best) * w(best));
  double mismatch = 0.0;
  for (Index k = 0; k < w.size(); ++k) {
    const double diff = std::abs(spectrum.log_magnitude2(w(k) * w(k)) - log_direct(k));
    mismatch = std::max(mismatch, std::isfinite(diff) ? diff : 0.0);
  }
  WeightCertificate cert = detail::certify_power_spectrum(spectrum, w, radius);
  if (mismatch > 2e-6) {  // 2e-6 in ln|W|^2 = 1e-6 relative in |W|
    cert.certified = false;
    cert.message = "not certified: factored magnitude differs from the frequency response by " +
                   std::to_string(mismatch / 2.0) + " (relative); " + cert.message;
  }
  return cert;
}

}  // namespace kestrel::weights
