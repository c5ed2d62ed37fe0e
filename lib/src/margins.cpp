#include "kestrel/lti/margins.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <sstream>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/discretization.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/frequency_response_data.hpp"
#include "kestrel/lti/hinf_norm.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/level_crossings.hpp"

namespace kestrel::lti {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = std::numbers::pi;
constexpr double kEps = std::numeric_limits<double>::epsilon();
// Crossing frequencies are refined to this relative width.
constexpr double kRootTolerance = 1e-12;
// A refined root is accepted when the crossing function is this close to 0 there (the function
// is log|l| or arg(-l), both O(1) near a crossing; rounding leaves ~1e-15 cond).
constexpr double kRootResidual = 1e-7;
// Two crossings closer than this (relative) are one.
constexpr double kSameRoot = 1e-7;
// The sweep is refined until neighbours differ by less than these.
constexpr double kMaxSweepPhaseStep = 5.0 * kPi / 180.0;
const double kMaxSweepLogMagnitudeStep = std::log(1.12);
constexpr int kMaxSweepRefinements = 16;
constexpr Index kMaxSweepPoints = 400000;
constexpr Index kSweepPointsPerDecade = 100;
// Decades of sweep beyond the loop's characteristic frequencies.
constexpr double kSweepMarginDecades = 3.0;

std::string fmt(double value) { return format_double(value); }

double degrees(double radians) { return radians * 180.0 / kPi; }

// Phase margin 180 + arg l, in (-180, 180].
double phase_margin_of(Complex l) {
  double pm = 180.0 + degrees(std::arg(l));
  if (pm > 180.0) pm -= 360.0;
  return pm;
}

double gain_margin_of(Complex l) { return -20.0 * std::log10(std::abs(l)); }

// Brent's method (Brent 1973, ch. 4, "zeroin") on [a, b] with f(a) f(b) <= 0, until the bracket
// is narrower than tol.
double brent_root(const std::function<double(double)>& f, double a, double b, double fa, double fb,
                  double tol) {
  if (fa == 0.0) return a;
  if (fb == 0.0) return b;
  double c = a, fc = fa, d = b - a, e = d;
  for (int iteration = 0; iteration < 200; ++iteration) {
    if ((fb > 0.0) == (fc > 0.0)) {
      c = a;
      fc = fa;
      d = e = b - a;
    }
    if (std::abs(fc) < std::abs(fb)) {
      a = b;
      b = c;
      c = a;
      fa = fb;
      fb = fc;
      fc = fa;
    }
    const double tol1 = 2.0 * kEps * std::abs(b) + 0.5 * tol;
    const double xm = 0.5 * (c - b);
    if (std::abs(xm) <= tol1 || fb == 0.0) return b;
    if (std::abs(e) >= tol1 && std::abs(fa) > std::abs(fb)) {
      const double s = fb / fa;
      double p = 0.0, q = 0.0;
      if (a == c) {
        p = 2.0 * xm * s;
        q = 1.0 - s;
      } else {
        const double qa = fa / fc, r = fb / fc;
        p = s * (2.0 * xm * qa * (qa - r) - (b - a) * (r - 1.0));
        q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
      }
      if (p > 0.0) q = -q;
      p = std::abs(p);
      if (2.0 * p < std::min(3.0 * xm * q - std::abs(tol1 * q), std::abs(e * q))) {
        e = d;
        d = p / q;
      } else {
        d = xm;
        e = d;
      }
    } else {
      d = xm;
      e = d;
    }
    a = b;
    fa = fb;
    b += std::abs(d) > tol1 ? d : std::copysign(tol1, xm);
    fb = f(b);
  }
  return b;
}

// l(jw) (or l(e^{jw Ts})) of a SISO model.
class SisoResponse {
 public:
  explicit SisoResponse(const StateSpace& l) : evaluator_(l), ts_(l.sample_time()) {}
  Complex operator()(double w) {
    const Complex s = ts_ > 0.0 ? std::polar(1.0, w * ts_) : Complex(0.0, w);
    rcond_ = evaluator_.evaluate(s, value_);
    return value_(0, 0);
  }
  double last_rcond() const { return rcond_; }

 private:
  FrequencyResponseEvaluator evaluator_;
  ComplexMatrix value_;
  double ts_;
  double rcond_ = 1.0;
};

// The two crossing functions: zero at a gain crossover (log|l|) and at a phase crossover
// (arg(-l), continuous except where l crosses the positive real axis).
double log_magnitude(Complex l) {
  const double a = std::abs(l);
  return a > 0.0 ? std::log(a) : -745.0;
}
double angle_from_negative_axis(Complex l) { return std::arg(-l); }

enum class Crossing { gain, phase };

double crossing_function(Crossing kind, Complex l) {
  return kind == Crossing::gain ? log_magnitude(l) : angle_from_negative_axis(l);
}

// A sign change of the crossing function between neighbours that is a crossing, not a jump
// (arg(-l) jumps by 2 pi where l crosses the positive real axis).
bool brackets(Crossing kind, double fa, double fb) {
  const bool sign_change =
      (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) || fa == 0.0 || fb == 0.0;
  if (!sign_change) return false;
  return kind == Crossing::gain || std::abs(fa - fb) < kPi;
}

struct LoopSearch {
  std::vector<double> gain, phase;  // crossing frequencies, rad/s, ascending
};

void add_root(std::vector<double>& roots, double w) {
  for (double r : roots) {
    if (std::abs(r - w) <= kSameRoot * std::max(std::abs(r), std::abs(w)) + 1e-300) return;
  }
  roots.push_back(w);
}

bool contains_root(const std::vector<double>& roots, double w) {
  return std::any_of(roots.begin(), roots.end(), [&](double r) {
    return std::abs(r - w) <= 1e3 * kSameRoot * std::max(std::abs(r), std::abs(w)) + 1e-300;
  });
}

// Verifies a refined crossing: the function is ~0 there (a Brent "root" at a pole or at the
// 2 pi jump of arg(-l) is not).
bool is_crossing(Crossing kind, SisoResponse& l, double w) {
  const Complex value = l(w);
  if (!std::isfinite(value.real()) || !std::isfinite(value.imag())) return false;
  if (kind == Crossing::phase && !(value.real() < 0.0)) return false;
  return std::abs(crossing_function(kind, value)) <= kRootResidual;
}

// Refines an eigenvalue candidate w_c in [0, w_max]: the smallest bracket around it with a sign
// change, then Brent; a tangential touch (no sign change, f ~ 0) is kept as it is.
std::optional<double> refine_candidate(Crossing kind, SisoResponse& l, double w_c, double w_max) {
  auto f = [&](double w) { return crossing_function(kind, l(w)); };
  const double fc = f(w_c);
  if (fc == 0.0) return w_c;
  for (double delta = 1e-10; delta <= 0.11; delta *= 10.0) {
    const double spread = delta * std::max(w_c, 1e-300);
    const double a = std::max(0.0, w_c - spread), b = std::min(w_max, w_c + spread);
    const double fa = f(a), fb = f(b);
    if (brackets(kind, fa, fc)) {
      const double root = brent_root(f, a, w_c, fa, fc, kRootTolerance * w_c);
      if (is_crossing(kind, l, root)) return root;
    }
    if (brackets(kind, fc, fb)) {
      const double root = brent_root(f, w_c, b, fc, fb, kRootTolerance * w_c);
      if (is_crossing(kind, l, root)) return root;
    }
  }
  if (is_crossing(kind, l, w_c)) return w_c;
  return std::nullopt;
}

// Axis (or unit-circle) zeros of l(s) - l(-s) = 2j Im l(jw): candidates for phase crossovers.
// Discrete loops go through their Tustin image s = (2/Ts)(z - 1)/(z + 1), whose axis point
// j nu is z = e^{j theta} with theta = 2 atan(nu Ts / 2).
std::optional<std::vector<double>> phase_candidates(const StateSpace& l, std::string& note) {
  StateSpace c = balance(l).system;
  const double ts = l.sample_time();
  if (ts > 0.0) {
    try {
      c = balance(d2c(l, DiscretizationMethod::kTustin)).system;
    } catch (const InvalidInput& e) {
      note =
          std::string("phase crossovers from the sweep only (no Tustin image: ") + e.what() + ")";
      return std::nullopt;
    }
  }
  const Index n = c.num_states();
  std::vector<double> frequencies;
  if (n == 0) return frequencies;
  Matrix A2 = Matrix::Zero(2 * n, 2 * n), B2(2 * n, 1), C2(1, 2 * n);
  A2.topLeftCorner(n, n) = c.A();
  A2.bottomRightCorner(n, n) = -c.A();
  B2 << c.B(), c.B();
  C2 << c.C(), c.C();
  // Balanced first: companion-form data (a Pade delay: entries up to 1e20) would put the
  // reduction's rank tolerance above B and C, and every pole would come out as a "zero".
  const ZerosResult zeros =
      invariant_zeros(balance(StateSpace(A2, B2, C2, Matrix::Zero(1, 1))).system);
  if (zeros.status != ZerosStatus::kSuccess) {
    note = "phase crossovers from the sweep only (" + zeros.message + ")";
    return std::nullopt;
  }
  const double scale = std::max(1.0, c.A().stableNorm());
  for (const Complex& z : zeros.zeros) {
    if (z.imag() < 0.0) continue;
    if (std::abs(z.real()) > 1e-6 * (std::abs(z) + scale)) continue;
    const double nu = z.imag();
    frequencies.push_back(ts > 0.0 ? 2.0 * std::atan(nu * ts / 2.0) / ts : nu);
  }
  return frequencies;
}

// Characteristic frequencies (rad/s) of the loop's poles.
std::vector<double> characteristic_frequencies(const StateSpace& l) {
  std::vector<double> out;
  const double ts = l.sample_time();
  for (const Complex& p : poles(l)) {
    double w = std::abs(p);
    if (ts > 0.0) w = std::abs(p) > 0.0 ? std::abs(std::log(p)) / ts : kNaN;
    if (w > 0.0 && std::isfinite(w)) out.push_back(w);
  }
  return out;
}

struct Sweep {
  std::vector<double> w;
  std::vector<Complex> l;
};

// The independent sweep: log grid over the loop's frequencies, refined where neighbours differ
// by more than 5 deg or 12% in magnitude.
Sweep refined_sweep(SisoResponse& l, double w_lo, double w_hi) {
  Sweep sweep;
  const Index count = std::max<Index>(
      20, static_cast<Index>(std::ceil(std::log10(w_hi / w_lo) * kSweepPointsPerDecade)));
  const Vector grid = log_frequency_grid(w_lo, w_hi, count);
  for (Index k = 0; k < grid.size(); ++k) {
    sweep.w.push_back(grid(k));
    sweep.l.push_back(l(grid(k)));
  }
  for (int pass = 0; pass < kMaxSweepRefinements; ++pass) {
    Sweep next;
    bool refined = false;
    for (std::size_t k = 0; k < sweep.w.size(); ++k) {
      next.w.push_back(sweep.w[k]);
      next.l.push_back(sweep.l[k]);
      if (k + 1 == sweep.w.size()) break;
      const Complex a = sweep.l[k], b = sweep.l[k + 1];
      const double phase_step = std::abs(std::arg(b / a));
      const double magnitude_step = std::abs(log_magnitude(b) - log_magnitude(a));
      if ((phase_step > kMaxSweepPhaseStep || magnitude_step > kMaxSweepLogMagnitudeStep) &&
          sweep.w.size() + next.w.size() < static_cast<std::size_t>(kMaxSweepPoints)) {
        const double mid = std::sqrt(sweep.w[k] * sweep.w[k + 1]);
        if (mid > sweep.w[k] && mid < sweep.w[k + 1]) {
          next.w.push_back(mid);
          next.l.push_back(l(mid));
          refined = true;
        }
      }
    }
    sweep = std::move(next);
    if (!refined) break;
  }
  return sweep;
}

std::vector<double> sweep_roots(Crossing kind, SisoResponse& l, const Sweep& sweep) {
  std::vector<double> roots;
  auto f = [&](double w) { return crossing_function(kind, l(w)); };
  for (std::size_t k = 0; k + 1 < sweep.w.size(); ++k) {
    const double fa = crossing_function(kind, sweep.l[k]);
    const double fb = crossing_function(kind, sweep.l[k + 1]);
    if (!brackets(kind, fa, fb)) continue;
    if (fb == 0.0 && k + 2 < sweep.w.size()) continue;  // counted with the next interval
    const double root =
        brent_root(f, sweep.w[k], sweep.w[k + 1], fa, fb, kRootTolerance * sweep.w[k + 1]);
    if (is_crossing(kind, l, root)) add_root(roots, root);
  }
  return roots;
}

// Classical margins of a SISO loop with both searches.
ChannelMargins siso_classical(const StateSpace& l) {
  ChannelMargins out;
  CrossingSearch& search = out.search;
  const double ts = l.sample_time();
  const double w_nyquist = ts > 0.0 ? kPi / ts : kInf;
  SisoResponse response(l);
  std::ostringstream notes;

  // Eigenvalue candidates.
  LoopSearch eig;
  std::vector<double> gain_candidates, phase_candidates_list;
  bool gain_eig_ran = true;
  if (l.num_states() > 0) {
    const auto level = level_crossing_frequencies(l, 1.0);
    if (level) {
      gain_candidates = *level;
    } else {
      gain_eig_ran = false;
      notes << "gain crossovers from the sweep only (LAPACK eigenvalue solver failed); ";
    }
  }
  std::string phase_note;
  const auto phase = phase_candidates(l, phase_note);
  if (phase) phase_candidates_list = *phase;
  if (!phase_note.empty()) notes << phase_note << "; ";
  for (double w : gain_candidates) {
    if (w > w_nyquist) continue;
    if (auto root = refine_candidate(Crossing::gain, response, std::min(w, w_nyquist), w_nyquist))
      add_root(eig.gain, *root);
  }
  for (double w : phase_candidates_list) {
    if (w > w_nyquist) continue;
    if (w <= 0.0) continue;  // w = 0 is decided below
    if (auto root = refine_candidate(Crossing::phase, response, std::min(w, w_nyquist), w_nyquist))
      add_root(eig.phase, *root);
  }

  // Sweep range: the loop's pole frequencies and the candidates, kSweepMarginDecades beyond.
  std::vector<double> marks = characteristic_frequencies(l);
  for (double w : gain_candidates)
    if (w > 0.0 && std::isfinite(w)) marks.push_back(w);
  for (double w : phase_candidates_list)
    if (w > 0.0 && std::isfinite(w)) marks.push_back(w);
  double w_lo = 1e-2, w_hi = 1e2;
  if (!marks.empty()) {
    w_lo = *std::min_element(marks.begin(), marks.end());
    w_hi = *std::max_element(marks.begin(), marks.end());
  }
  w_lo *= std::pow(10.0, -kSweepMarginDecades);
  w_hi *= std::pow(10.0, kSweepMarginDecades);
  if (ts > 0.0) {
    w_hi = w_nyquist;
    w_lo = std::min(w_lo, w_nyquist * 1e-6);
  }
  const Sweep sweep = refined_sweep(response, w_lo, w_hi);
  LoopSearch swept;
  swept.gain = sweep_roots(Crossing::gain, response, sweep);
  swept.phase = sweep_roots(Crossing::phase, response, sweep);
  search.sweep_points = static_cast<Index>(sweep.w.size());
  search.sweep_min_frequency = w_lo;
  search.sweep_max_frequency = w_hi;

  // End points that are phase crossovers: l(0) (finite) and, discrete, l(e^{j pi}).
  LoopSearch ends;
  const Complex l0 = response(0.0);
  if (response.last_rcond() > 1e-12 && std::isfinite(std::abs(l0)) &&
      std::abs(l0.imag()) <= 1e-12 * std::abs(l0) && l0.real() < 0.0) {
    ends.phase.push_back(0.0);
  }
  if (ts > 0.0) {
    const Complex lpi = response(w_nyquist);
    if (response.last_rcond() > 1e-12 && std::abs(lpi.imag()) <= 1e-12 * std::abs(lpi) &&
        lpi.real() < 0.0) {
      ends.phase.push_back(w_nyquist);
    }
  }

  // Union; agreement where the sweep covers (crossings below the sweep's range count as found).
  auto merge = [&](const std::vector<double>& a, const std::vector<double>& b,
                   const std::vector<double>& c) {
    std::vector<double> all;
    for (double w : a) add_root(all, w);
    for (double w : b) add_root(all, w);
    for (double w : c) add_root(all, w);
    std::sort(all.begin(), all.end());
    return all;
  };
  const std::vector<double> gain_roots = merge(eig.gain, swept.gain, {});
  const std::vector<double> phase_roots = merge(eig.phase, swept.phase, ends.phase);
  // End-point crossings (w = 0, pi/Ts) are decided directly and count as found by both.
  auto covered = [&](double w) { return w >= w_lo && w <= w_hi; };
  auto found = [&](const std::vector<double>& roots, const std::vector<double>& end_points,
                   double w) { return contains_root(roots, w) || contains_root(end_points, w); };
  Index missed_by_sweep = 0, missed_by_eig = 0;
  for (double w : eig.gain)
    if (covered(w) && !found(swept.gain, {}, w)) ++missed_by_sweep;
  for (double w : eig.phase)
    if (covered(w) && !found(swept.phase, ends.phase, w)) ++missed_by_sweep;
  for (double w : swept.gain)
    if (gain_eig_ran && !found(eig.gain, {}, w)) ++missed_by_eig;
  for (double w : swept.phase)
    if (phase && !found(eig.phase, ends.phase, w)) ++missed_by_eig;
  search.eigenvalue_crossings = static_cast<Index>(eig.gain.size() + eig.phase.size());
  search.sweep_crossings = static_cast<Index>(swept.gain.size() + swept.phase.size());
  search.agree = missed_by_sweep == 0 && missed_by_eig == 0;
  if (!search.agree) {
    notes << "the searches disagree: " << missed_by_sweep << " crossing(s) only from the "
          << "eigenvalue problems, " << missed_by_eig << " only from the sweep (all reported); ";
  }

  ClassicalMargins& m = out.classical;
  for (double w : gain_roots) m.gain_crossovers.push_back({w, phase_margin_of(response(w))});
  for (double w : phase_roots) m.phase_crossovers.push_back({w, gain_margin_of(response(w))});
  for (const GainCrossover& g : m.gain_crossovers) {
    if (std::isinf(m.phase_margin_deg) ||
        std::abs(g.phase_margin_deg) < std::abs(m.phase_margin_deg)) {
      m.phase_margin_deg = g.phase_margin_deg;
      m.phase_margin_frequency = g.frequency;
    }
  }
  for (const PhaseCrossover& p : m.phase_crossovers) {
    if (std::isinf(m.gain_margin_db) || std::abs(p.gain_margin_db) < std::abs(m.gain_margin_db)) {
      m.gain_margin_db = p.gain_margin_db;
      m.gain_margin_frequency = p.frequency;
    }
  }
  std::ostringstream message;
  message << m.gain_crossovers.size() << " gain and " << m.phase_crossovers.size()
          << " phase crossover(s); eigenvalue problems " << search.eigenvalue_crossings
          << ", sweep " << search.sweep_crossings << " (" << search.sweep_points << " points, "
          << fmt(w_lo) << " to " << fmt(w_hi) << " rad/s)";
  const std::string extra = notes.str();
  if (!extra.empty()) message << "; " << extra.substr(0, extra.size() - 2);
  search.message = message.str();
  return out;
}

// alpha from a certified norm of M: 2 exactly when the bracket contains 1/2 (a strictly proper
// loop whose |M| approaches 1/2 at high frequency: infinite disk gain margin).
DiskMargin disk_from_norm(const HinfNormResult& norm) {
  if (norm.status != HinfNormStatus::ok) return disk_margin_from_alpha(0.0, kNaN);
  const double alpha = (norm.lower_bound <= 0.5 && norm.upper_bound >= 0.5) ? 2.0 : 1.0 / norm.norm;
  return disk_margin_from_alpha(alpha, norm.peak_frequency);
}

// ||D M D^-1||_inf for D = diag(1, e^x).
StateSpace scaled(const StateSpace& M, const Vector& log_d) {
  const Index p = M.num_outputs();
  Vector d(p);
  d(0) = 1.0;
  for (Index i = 1; i < p; ++i) d(i) = std::exp(log_d(i - 1));
  const Matrix Dl = d.asDiagonal(), Dr = d.cwiseInverse().asDiagonal();
  return StateSpace(M.A(), M.B() * Dr, Dl * M.C(), Dl * M.D() * Dr, M.sample_time());
}

// Compass search for the minimum of a convex function of x (q entries) from x0; any point is
// a valid D, so a stop short of the minimum only makes the bound more conservative.
Vector compass_minimize(const std::function<double(const Vector&)>& f, Vector x, double step,
                        double min_step, int max_evaluations) {
  double fx = f(x);
  int evaluations = 1;
  while (step >= min_step && evaluations < max_evaluations) {
    bool improved = false;
    for (Index i = 0; i < x.size() && !improved; ++i) {
      for (double sign : {1.0, -1.0}) {
        Vector y = x;
        y(i) += sign * step;
        const double fy = f(y);
        ++evaluations;
        if (fy < fx) {
          x = y;
          fx = fy;
          improved = true;
          break;
        }
      }
    }
    if (!improved) step *= 0.5;
  }
  return x;
}

double sigma_max(const ComplexMatrix& M) {
  if (M.size() == 0) return 0.0;
  return Eigen::JacobiSVD<ComplexMatrix>(M).singularValues()(0);
}

// min over diagonal D of sigma_max(D M D^-1), returning log d (p - 1 entries) and the value.
double scaled_sigma(const ComplexMatrix& M, const Vector& log_d) {
  const Index p = M.rows();
  Eigen::VectorXcd d(p);
  d(0) = 1.0;
  for (Index i = 1; i < p; ++i) d(i) = std::exp(log_d(i - 1));
  return sigma_max(d.asDiagonal() * M * d.cwiseInverse().asDiagonal());
}

Vector optimal_scaling(const ComplexMatrix& M) {
  const Index p = M.rows();
  return compass_minimize([&](const Vector& x) { return scaled_sigma(M, x); }, Vector::Zero(p - 1),
                          1.0, 1e-4, 2000);
}

Vector scaling_vector(const Vector& log_d) {
  Vector d(log_d.size() + 1);
  d(0) = 1.0;
  for (Index i = 0; i < log_d.size(); ++i) d(i + 1) = std::exp(log_d(i));
  return d;
}

void check_options(const MarginOptions& options) {
  if (!(options.norm_tolerance >= 1e-15 && options.norm_tolerance <= 0.5)) {
    throw_invalid("options.norm_tolerance",
                  "expected a value in [1e-15, 0.5], got " + fmt(options.norm_tolerance));
  }
}

}  // namespace

DiskMargin disk_margin_from_alpha(double alpha, double frequency) {
  if (!(alpha >= 0.0)) throw_invalid("alpha", "expected >= 0, got " + fmt(alpha));
  DiskMargin out;
  out.alpha = alpha;
  out.frequency = frequency;
  const double half = alpha / 2.0;
  out.gain_db = half >= 1.0 ? kInf : 20.0 * std::log10((1.0 + half) / (1.0 - half));
  out.phase_deg = degrees(2.0 * std::atan(half));
  return out;
}

StateSpace loop_at_a_time(const StateSpace& L, Index channel) {
  const Index p = L.num_outputs();
  if (L.num_inputs() != p) {
    throw_invalid("L", "expected a square loop, got " + std::to_string(p) + " x " +
                           std::to_string(L.num_inputs()));
  }
  if (channel < 0 || channel >= p) {
    throw_invalid("channel",
                  "expected 0.." + std::to_string(p - 1) + ", got " + std::to_string(channel));
  }
  if (p == 1) return L;
  std::vector<Index> order{channel};
  for (Index i = 0; i < p; ++i)
    if (i != channel) order.push_back(i);
  const StateSpace P = select(L, order, order);
  return lft_lower(P, StateSpace::gain(-Matrix::Identity(p - 1, p - 1), L.sample_time()), p - 1,
                   p - 1);
}

StateSpace sample_delay(Index channels, Index delay_samples, double sample_time) {
  if (channels < 0) throw_invalid("channels", "expected >= 0, got " + std::to_string(channels));
  if (delay_samples < 0) {
    throw_invalid("delay_samples", "expected >= 0, got " + std::to_string(delay_samples));
  }
  if (!(sample_time > 0.0) || !std::isfinite(sample_time)) {
    throw_invalid("sample_time", "expected a finite value > 0, got " + fmt(sample_time));
  }
  if (delay_samples == 0)
    return StateSpace::gain(Matrix::Identity(channels, channels), sample_time);
  const Index n = channels * delay_samples;
  Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, channels), C = Matrix::Zero(channels, n);
  // x_1[k+1] = u[k], x_j[k+1] = x_{j-1}[k], y = x_N.
  for (Index j = 1; j < delay_samples; ++j) {
    A.block(j * channels, (j - 1) * channels, channels, channels).setIdentity();
  }
  B.topRows(channels).setIdentity();
  C.rightCols(channels).setIdentity();
  return StateSpace(A, B, C, Matrix::Zero(channels, channels), sample_time);
}

StateSpace sampled_loop(const StateSpace& G, const StateSpace& K, Index delay_samples) {
  if (!K.is_discrete()) throw_invalid("K", "expected a discrete controller (Ts > 0), got Ts = 0");
  const double ts = K.sample_time();
  StateSpace Gd = G;
  if (!G.is_discrete()) {
    Gd = c2d(G, ts, DiscretizationMethod::kZoh);
  } else {
    require_same_sample_time(G, K, "sampled_loop");
  }
  return Gd * sample_delay(K.num_outputs(), delay_samples, ts) * K;
}

LoopMargins loop_margins(const StateSpace& G, const StateSpace& K, const MarginOptions& options) {
  if (K.num_inputs() != G.num_outputs() || K.num_outputs() != G.num_inputs()) {
    throw_invalid("K",
                  "expected " + std::to_string(G.num_inputs()) + " x " +
                      std::to_string(G.num_outputs()) + " (outputs x inputs, for the plant's " +
                      std::to_string(G.num_outputs()) + " x " + std::to_string(G.num_inputs()) +
                      "), got " + std::to_string(K.num_outputs()) + " x " +
                      std::to_string(K.num_inputs()));
  }
  require_same_sample_time(G, K, "loop_margins: L = G K");
  return loop_margins(G * K, options);
}

LoopMargins loop_margins(const StateSpace& L, const MarginOptions& options) {
  check_options(options);
  const Index p = L.num_outputs();
  if (p == 0 || L.num_inputs() != p) {
    throw_invalid("L", "expected a square loop with at least one channel, got " +
                           std::to_string(p) + " x " + std::to_string(L.num_inputs()));
  }
  const double ts = L.sample_time();
  LoopMargins out;
  out.sample_time = ts;
  const Matrix I = Matrix::Identity(p, p);
  // S = (I + L)^-1 and M = S - I/2 on the closed loop's states.
  const StateSpace S = feedback(StateSpace::gain(I, ts), L);
  const StateSpace M = S + StateSpace::gain(-0.5 * I, ts);
  out.closed_loop_stability_margin = stability_margin(S);
  out.closed_loop_stable = is_stable(S);

  HinfNormOptions norm_options;
  norm_options.relative_tolerance = options.norm_tolerance;
  std::ostringstream notes;
  for (Index i = 0; i < p; ++i) {
    const StateSpace l = loop_at_a_time(L, i);
    ChannelMargins channel = siso_classical(l);
    if (out.closed_loop_stable) {
      const HinfNormResult norm = hinf_norm(select(M, {i}, {i}), norm_options);
      channel.disk = disk_from_norm(norm);
      if (norm.status != HinfNormStatus::ok)
        notes << "loop " << i + 1 << ": " << norm.message << "; ";
    } else {
      channel.disk = disk_margin_from_alpha(0.0, kNaN);
    }
    if (!channel.search.agree) notes << "loop " << i + 1 << ": " << channel.search.message << "; ";
    out.channels.push_back(std::move(channel));
  }
  // Worst over channels.
  for (Index i = 0; i < p; ++i) {
    const ClassicalMargins& c = out.channels[static_cast<std::size_t>(i)].classical;
    out.worst.gain_crossovers.insert(out.worst.gain_crossovers.end(), c.gain_crossovers.begin(),
                                     c.gain_crossovers.end());
    out.worst.phase_crossovers.insert(out.worst.phase_crossovers.end(), c.phase_crossovers.begin(),
                                      c.phase_crossovers.end());
    if (std::isfinite(c.gain_margin_db) &&
        (std::isinf(out.worst.gain_margin_db) ||
         std::abs(c.gain_margin_db) < std::abs(out.worst.gain_margin_db))) {
      out.worst.gain_margin_db = c.gain_margin_db;
      out.worst.gain_margin_frequency = c.gain_margin_frequency;
      out.worst_gain_channel = i;
    }
    if (std::isfinite(c.phase_margin_deg) &&
        (std::isinf(out.worst.phase_margin_deg) ||
         std::abs(c.phase_margin_deg) < std::abs(out.worst.phase_margin_deg))) {
      out.worst.phase_margin_deg = c.phase_margin_deg;
      out.worst.phase_margin_frequency = c.phase_margin_frequency;
      out.worst_phase_channel = i;
    }
    const DiskMargin& d = out.channels[static_cast<std::size_t>(i)].disk;
    if (i == 0 || d.alpha < out.disk.alpha) {
      out.disk = d;
      out.worst_disk_channel = i;
    }
  }

  // Multi-loop.
  MultiLoopDiskMargin& multi = out.multiloop;
  multi.scaling = Vector::Ones(p);
  if (!out.closed_loop_stable) {
    multi.bound = disk_margin_from_alpha(0.0, kNaN);
  } else if (p == 1) {
    multi.bound = out.disk;
    multi.alpha_unstructured = out.disk.alpha;
  } else {
    const HinfNormResult full = hinf_norm(M, norm_options);
    const DiskMargin unstructured = disk_from_norm(full);
    multi.alpha_unstructured = unstructured.alpha;
    // Start from the optimal D at the peak of ||M||, then minimize the certified norm over D.
    Vector x = Vector::Zero(p - 1);
    if (full.status == HinfNormStatus::ok && std::isfinite(full.peak_frequency)) {
      FrequencyResponseEvaluator evaluator(M);
      ComplexMatrix Mk;
      const Complex s =
          ts > 0.0 ? std::polar(1.0, full.peak_frequency * ts) : Complex(0.0, full.peak_frequency);
      evaluator.evaluate(s, Mk);
      x = optimal_scaling(Mk);
    }
    auto certified = [&](const Vector& log_d) {
      const HinfNormResult r = hinf_norm(scaled(M, log_d), norm_options);
      return r.status == HinfNormStatus::ok ? r.upper_bound : kInf;
    };
    x = compass_minimize(certified, x, 0.5, 1.0 / 64.0, 200);
    const HinfNormResult best = hinf_norm(scaled(M, x), norm_options);
    DiskMargin bound = disk_from_norm(best);
    if (best.status != HinfNormStatus::ok || bound.alpha < unstructured.alpha) {
      bound = unstructured;  // D = I is a valid scaling too
      x.setZero();
    }
    multi.bound = bound;
    multi.scaling = scaling_vector(x);
  }

  std::ostringstream message;
  message << "closed loop " << (out.closed_loop_stable ? "stable" : "UNSTABLE") << "; gain margin "
          << fmt(out.worst.gain_margin_db) << " dB, phase margin "
          << fmt(out.worst.phase_margin_deg) << " deg, disk alpha " << fmt(out.disk.alpha);
  const std::string extra = notes.str();
  if (!extra.empty()) message << "; " << extra.substr(0, extra.size() - 2);
  out.message = message.str();
  return out;
}

std::vector<ComplexMatrix> implemented_controller_response(const StateSpace& K, const Vector& w,
                                                           Index delay_samples) {
  if (!K.is_discrete()) throw_invalid("K", "expected a discrete controller (Ts > 0), got Ts = 0");
  if (delay_samples < 0) {
    throw_invalid("delay_samples", "expected >= 0, got " + std::to_string(delay_samples));
  }
  require_frequency_grid(w, "w");
  const double ts = K.sample_time();
  FrequencyResponseEvaluator evaluator(K);
  std::vector<ComplexMatrix> out;
  ComplexMatrix value;
  for (Index k = 0; k < w.size(); ++k) {
    const double theta = w(k) * ts;
    evaluator.evaluate(std::polar(1.0, theta), value);
    // ZOH (1 - e^{-j theta}) / (j theta) = e^{-j theta/2} sinc(theta/2); 1 at theta = 0.
    const Complex hold = theta == 0.0
                             ? Complex(1.0)
                             : std::polar(std::sin(theta / 2.0) / (theta / 2.0), -theta / 2.0);
    const Complex delay = std::polar(1.0, -theta * static_cast<double>(delay_samples));
    out.push_back(value * (hold * delay));
  }
  return out;
}

GridMargins grid_margins(const Vector& w, const std::vector<ComplexMatrix>& L,
                         const GridMarginOptions& options) {
  require_frequency_grid(w, "w");
  const Index nw = w.size();
  if (nw < 2) throw_invalid("w", "expected at least 2 frequencies, got " + std::to_string(nw));
  if (static_cast<Index>(L.size()) != nw) {
    throw_invalid("L", "expected " + std::to_string(nw) + " samples (one per frequency), got " +
                           std::to_string(L.size()));
  }
  const Index p = L[0].rows();
  for (Index k = 0; k < nw; ++k) {
    const ComplexMatrix& Lk = L[static_cast<std::size_t>(k)];
    const std::string name = "L[" + std::to_string(k) + "]";
    require_shape(Lk.real(), p, p, name);
    require_finite(Lk, name);
  }
  if (p == 0) throw_invalid("L", "expected at least one channel, got 0 x 0");
  if (options.reference != nullptr) {
    if (static_cast<Index>(options.reference->size()) != nw) {
      throw_invalid("options.reference", "expected " + std::to_string(nw) + " samples, got " +
                                             std::to_string(options.reference->size()));
    }
    for (Index k = 0; k < nw; ++k) {
      const std::string name = "options.reference[" + std::to_string(k) + "]";
      require_shape((*options.reference)[static_cast<std::size_t>(k)].real(), p, p, name);
      require_finite((*options.reference)[static_cast<std::size_t>(k)], name);
    }
  }

  GridMargins out;
  out.min_frequency = w(0);
  out.max_frequency = w(nw - 1);
  for (Index k = 0; k + 1 < nw; ++k) {
    if (w(k) > 0.0)
      out.resolution_decades = std::max(out.resolution_decades, std::log10(w(k + 1) / w(k)));
  }
  const ComplexMatrix I = ComplexMatrix::Identity(p, p);
  // Per frequency: S = (I + L)^-1, M = S - I/2, and the loop-at-a-time l_i = 1 / S_ii - 1.
  std::vector<ComplexMatrix> Ms;
  std::vector<std::vector<Complex>> loops(static_cast<std::size_t>(p));
  for (Index k = 0; k < nw; ++k) {
    const ComplexMatrix S = (I + L[static_cast<std::size_t>(k)]).partialPivLu().inverse();
    Ms.push_back(S - 0.5 * I);
    for (Index i = 0; i < p; ++i) {
      loops[static_cast<std::size_t>(i)].push_back(p == 1 ? L[static_cast<std::size_t>(k)](0, 0)
                                                          : 1.0 / S(i, i) - 1.0);
    }
  }
  // Interpolation variable: log w, or w on an interval that starts at 0.
  auto position = [&](Index k, double t) {
    if (w(k) == 0.0) return t * w(k + 1);
    return std::exp(std::log(w(k)) + t * std::log(w(k + 1) / w(k)));
  };
  for (Index i = 0; i < p; ++i) {
    const std::vector<Complex>& l = loops[static_cast<std::size_t>(i)];
    ChannelGridMargins channel;
    ClassicalMargins& m = channel.classical;
    for (Index k = 0; k < nw; ++k) {
      if (k + 1 < nw) {
        out.max_phase_step_deg =
            std::max(out.max_phase_step_deg, degrees(std::abs(std::arg(l[k + 1] / l[k]))));
      }
      for (Crossing kind : {Crossing::gain, Crossing::phase}) {
        const double fa = crossing_function(kind, l[k]);
        if (fa == 0.0) {
          if (kind == Crossing::gain)
            m.gain_crossovers.push_back({w(k), phase_margin_of(l[k])});
          else if (l[k].real() < 0.0)
            m.phase_crossovers.push_back({w(k), gain_margin_of(l[k])});
          continue;
        }
        if (k + 1 == nw) continue;
        const double fb = crossing_function(kind, l[k + 1]);
        if (fb == 0.0 || !brackets(kind, fa, fb)) continue;
        const double t = fa / (fa - fb);
        const double at = position(k, t);
        // Phase and log-magnitude interpolated linearly in the same variable.
        const double step = std::arg(l[k + 1] / l[k]);
        const double log_mag = (1.0 - t) * log_magnitude(l[k]) + t * log_magnitude(l[k + 1]);
        const Complex value = std::polar(std::exp(log_mag), std::arg(l[k]) + t * step);
        if (kind == Crossing::gain) {
          m.gain_crossovers.push_back({at, phase_margin_of(value)});
        } else {
          m.phase_crossovers.push_back({at, -20.0 * log_mag / std::log(10.0)});
        }
      }
    }
    for (const GainCrossover& g : m.gain_crossovers) {
      if (std::isinf(m.phase_margin_deg) ||
          std::abs(g.phase_margin_deg) < std::abs(m.phase_margin_deg)) {
        m.phase_margin_deg = g.phase_margin_deg;
        m.phase_margin_frequency = g.frequency;
      }
    }
    for (const PhaseCrossover& c : m.phase_crossovers) {
      if (std::isinf(m.gain_margin_db) || std::abs(c.gain_margin_db) < std::abs(m.gain_margin_db)) {
        m.gain_margin_db = c.gain_margin_db;
        m.gain_margin_frequency = c.frequency;
      }
    }
    if (std::abs(l[nw - 1]) >= 1.0 || (w(0) > 0.0 && std::abs(l[0]) <= 1.0)) {
      out.gain_crossover_may_lie_outside = true;
    }
    out.top_phase_deg.push_back(degrees(std::arg(l[nw - 1])));
    // Loop-at-a-time disk margin on the grid: max_k |M_ii(w_k)|.
    double peak = 0.0, peak_w = w(0);
    for (Index k = 0; k < nw; ++k) {
      const double value = std::abs(Ms[static_cast<std::size_t>(k)](i, i));
      if (value > peak) {
        peak = value;
        peak_w = w(k);
      }
    }
    channel.disk = disk_margin_from_alpha(peak > 0.0 ? 1.0 / peak : kInf, peak_w);
    out.channels.push_back(std::move(channel));
  }
  for (Index i = 0; i < p; ++i) {
    const ChannelGridMargins& c = out.channels[static_cast<std::size_t>(i)];
    const ClassicalMargins& cm = c.classical;
    out.worst.gain_crossovers.insert(out.worst.gain_crossovers.end(), cm.gain_crossovers.begin(),
                                     cm.gain_crossovers.end());
    out.worst.phase_crossovers.insert(out.worst.phase_crossovers.end(), cm.phase_crossovers.begin(),
                                      cm.phase_crossovers.end());
    if (std::isfinite(cm.gain_margin_db) &&
        (std::isinf(out.worst.gain_margin_db) ||
         std::abs(cm.gain_margin_db) < std::abs(out.worst.gain_margin_db))) {
      out.worst.gain_margin_db = cm.gain_margin_db;
      out.worst.gain_margin_frequency = cm.gain_margin_frequency;
      out.worst_gain_channel = i;
    }
    if (std::isfinite(cm.phase_margin_deg) &&
        (std::isinf(out.worst.phase_margin_deg) ||
         std::abs(cm.phase_margin_deg) < std::abs(out.worst.phase_margin_deg))) {
      out.worst.phase_margin_deg = cm.phase_margin_deg;
      out.worst.phase_margin_frequency = cm.phase_margin_frequency;
      out.worst_phase_channel = i;
    }
    if (i == 0 || c.disk.alpha < out.disk.alpha) {
      out.disk = c.disk;
      out.worst_disk_channel = i;
    }
  }
  // Multi-loop on the grid: per-frequency D.
  double sigma_peak = 0.0, mu_peak = 0.0, mu_w = w(0);
  Vector mu_scaling = Vector::Ones(p);
  for (Index k = 0; k < nw; ++k) {
    const ComplexMatrix& Mk = Ms[static_cast<std::size_t>(k)];
    sigma_peak = std::max(sigma_peak, sigma_max(Mk));
    Vector x = Vector::Zero(std::max<Index>(p - 1, 0));
    double mu = sigma_max(Mk);
    if (p > 1) {
      x = optimal_scaling(Mk);
      mu = std::min(mu, scaled_sigma(Mk, x));
    }
    if (mu > mu_peak) {
      mu_peak = mu;
      mu_w = w(k);
      mu_scaling = scaling_vector(x);
    }
  }
  out.multiloop.bound = disk_margin_from_alpha(mu_peak > 0.0 ? 1.0 / mu_peak : kInf, mu_w);
  out.multiloop.alpha_unstructured = sigma_peak > 0.0 ? 1.0 / sigma_peak : kInf;
  out.multiloop.scaling = mu_scaling;

  std::ostringstream message;
  message << "grid of " << nw << " points, " << fmt(w(0)) << " to " << fmt(w(nw - 1))
          << " rad/s (largest step " << fmt(out.resolution_decades) << " decades, phase step "
          << fmt(out.max_phase_step_deg) << " deg)";
  if (options.reference != nullptr) {
    double phase = 0.0, max_step = 0.0;
    Complex previous;
    for (Index k = 0; k < nw; ++k) {
      const Complex ratio = (I + L[static_cast<std::size_t>(k)]).determinant() /
                            (I + (*options.reference)[static_cast<std::size_t>(k)]).determinant();
      if (k > 0) {
        const double step = std::arg(ratio / previous);
        phase += step;
        max_step = std::max(max_step, std::abs(step));
      }
      previous = ratio;
    }
    // w < 0 mirrors w > 0: the winding is twice the phase change over the grid over 2 pi.
    const int winding = static_cast<int>(std::lround(phase / kPi));
    const bool resolved = max_step < kPi / 3.0;
    out.winding = winding;
    out.closed_loop_stable = options.reference_closed_loop_stable && winding == 0 && resolved;
    message << "; winding of det(I + L) / det(I + L_model): " << winding;
    if (!resolved) message << " (unresolved: phase step " << fmt(max_step) << " rad >= pi/3)";
  }
  if (out.gain_crossover_may_lie_outside) message << "; a gain crossover may lie outside the grid";
  out.message = message.str();
  return out;
}

GridMargins measured_loop_margins(const FrequencyResponse& plant, const StateSpace& G_model,
                                  const StateSpace& K, Index delay_samples,
                                  bool model_closed_loop_stable) {
  if (plant.num_outputs() != G_model.num_outputs() || plant.num_inputs() != G_model.num_inputs()) {
    throw_invalid("plant", "expected a " + std::to_string(G_model.num_outputs()) + " x " +
                               std::to_string(G_model.num_inputs()) +
                               " response like the model, got " +
                               std::to_string(plant.num_outputs()) + " x " +
                               std::to_string(plant.num_inputs()));
  }
  if (K.num_inputs() != G_model.num_outputs() || K.num_outputs() != G_model.num_inputs()) {
    throw_invalid("K", "expected " + std::to_string(G_model.num_inputs()) + " x " +
                           std::to_string(G_model.num_outputs()) + ", got " +
                           std::to_string(K.num_outputs()) + " x " +
                           std::to_string(K.num_inputs()));
  }
  if (G_model.is_discrete()) {
    throw_invalid("G_model", "expected the continuous model of the measured plant, got Ts = " +
                                 fmt(G_model.sample_time()));
  }
  if (!K.is_discrete() && delay_samples != 0) {
    throw_invalid("delay_samples",
                  "expected 0 for a continuous controller, got " + std::to_string(delay_samples));
  }
  const Vector& w = plant.frequencies();
  if (w.size() < 2) {
    throw_invalid("plant", "expected at least 2 frequencies, got " + std::to_string(w.size()));
  }
  const std::vector<ComplexMatrix> k_response =
      K.is_discrete() ? implemented_controller_response(K, w, delay_samples)
                      : frequency_response(K, w).response();
  const FrequencyResponse model = frequency_response(G_model, w);
  std::vector<ComplexMatrix> measured, reference;
  for (Index k = 0; k < w.size(); ++k) {
    const ComplexMatrix& Kk = k_response[static_cast<std::size_t>(k)];
    measured.push_back(plant.at(k) * Kk);
    reference.push_back(model.at(k) * Kk);
  }
  return grid_margins(w, measured, {&reference, model_closed_loop_stable});
}

}  // namespace kestrel::lti
