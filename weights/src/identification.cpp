// identify_model: data preparation, delay search, order search, realization and the error
// report around the vector-fitting kernel (vector_fitting.cpp).
#include "kestrel/weights/identification.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/gramians.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "kestrel/weights/uncertainty.hpp"
#include "vector_fitting.hpp"

namespace kestrel::weights {

namespace {

constexpr double kNumericalFloor = 1e-9;    // relative errors below this are rounding
constexpr double kRandomErrorFloor = 1e-3;  // coherence weighting: eps_k >= this
constexpr int kDelayGridPoints = 32;
constexpr double kDelayTolerance = 1e-7;  // golden section stops at this fraction of tau_max
constexpr int kSearchIterations = 20;     // relocations per fit inside the delay search
constexpr double kTruncationTolerance = 1e-12;

std::string text(double x) { return format_double(x); }

void validate(const IdentificationOptions& o, std::size_t runs) {
  if (o.order != -1 && o.order < 1)
    throw_invalid("order", "expected >= 1 or -1 (automatic), got " + std::to_string(o.order));
  if (o.max_order < 1)
    throw_invalid("max_order", "expected >= 1, got " + std::to_string(o.max_order));
  if (o.delay_mode == DelayMode::kFixed && !(std::isfinite(o.delay) && o.delay >= 0.0))
    throw_invalid("delay", "expected a finite delay >= 0 s, got " + text(o.delay));
  if (o.centre_run < -1 || o.centre_run >= static_cast<int>(runs))
    throw_invalid("centre_run", "expected -1 (mean) or a run index in [0, " +
                                    std::to_string(runs - 1) + "], got " +
                                    std::to_string(o.centre_run));
  if (o.max_iterations < 1)
    throw_invalid("max_iterations", "expected >= 1, got " + std::to_string(o.max_iterations));
  if (!(o.pole_tolerance > 0.0 && std::isfinite(o.pole_tolerance)))
    throw_invalid("pole_tolerance", "expected a finite value > 0, got " + text(o.pole_tolerance));
  if (!(o.improvement_threshold > 0.0 && o.improvement_threshold < 1.0))
    throw_invalid("improvement_threshold",
                  "expected a value in (0, 1), got " + text(o.improvement_threshold));
}

// The data the fit sees: the centre response, its weights and the grid.
struct FitData {
  Vector w;            // rad/s
  ComplexVector h;     // centre response
  Vector weight;       // relative (and coherence) weights
  double w_ref = 1.0;  // normalization
  Index real_equations = 0;
};

// eps_k^2 per frequency of the fitted data from the runs' coherence: the mean's variance is the
// mean of the runs' variances over R; a centre run has its own. Empty when a run has none.
Vector random_error(const std::vector<lti::FrequencyResponse>& runs, int centre_run) {
  for (const auto& r : runs)
    if (!r.has_coherence()) return {};
  const Index K = runs[0].num_frequencies();
  Vector eps(K);
  for (Index k = 0; k < K; ++k) {
    const auto variance = [&](const lti::FrequencyResponse& r) {
      const double g2 = std::clamp(r.coherence()[static_cast<std::size_t>(k)](0, 0), 1e-12, 1.0);
      return (1.0 - g2) / g2;
    };
    if (centre_run >= 0) {
      eps(k) = std::sqrt(variance(runs[static_cast<std::size_t>(centre_run)]));
    } else {
      double sum = 0.0;
      for (const auto& r : runs) sum += variance(r);
      eps(k) = std::sqrt(sum) / static_cast<double>(runs.size());
    }
  }
  return eps;
}

// RMS over frequencies of the runs' relative standard deviation about their mean (over sqrt(R)
// when the mean is fitted); 0 with one run.
double noise_floor(const std::vector<lti::FrequencyResponse>& runs, const ComplexVector& mean,
                   bool fitting_mean) {
  const std::size_t R = runs.size();
  if (R < 2) return 0.0;
  double sum = 0.0;
  for (Index k = 0; k < mean.size(); ++k) {
    double spread = 0.0;
    for (const auto& r : runs) spread += std::norm(r.at(k)(0, 0) - mean(k));
    sum += spread / static_cast<double>(R - 1) / std::norm(mean(k));
  }
  const double floor = std::sqrt(sum / static_cast<double>(mean.size()));
  return fitting_mean ? floor / std::sqrt(static_cast<double>(R)) : floor;
}

RunError run_error(const Vector& w, const ComplexVector& model, const ComplexVector& data) {
  RunError e;
  const Index K = w.size();
  Vector relative(K);
  for (Index k = 0; k < K; ++k) relative(k) = std::abs(model(k) - data(k)) / std::abs(data(k));
  e.rms_relative_error = std::sqrt(relative.squaredNorm() / static_cast<double>(K));
  Index worst = 0;
  e.max_relative_error = relative.maxCoeff(&worst);
  e.max_error_hz = w(worst) / (2.0 * std::numbers::pi);
  // Decades in Hz; a DC point joins the lowest decade.
  const auto decade = [&](Index k) {
    const double hz = w(k) / (2.0 * std::numbers::pi);
    const double positive = hz > 0.0 ? hz : w.size() > 1 ? w(1) / (2.0 * std::numbers::pi) : 1.0;
    return static_cast<int>(std::floor(std::log10(positive)));
  };
  for (Index k = 0; k < K;) {
    const int d = decade(k);
    BandError band;
    band.low_hz = std::pow(10.0, d);
    band.high_hz = std::pow(10.0, d + 1);
    double squares = 0.0;
    for (; k < K && decade(k) == d; ++k) {
      squares += relative(k) * relative(k);
      band.max_relative_error = std::max(band.max_relative_error, relative(k));
      ++band.points;
    }
    band.rms_relative_error = std::sqrt(squares / static_cast<double>(band.points));
    e.bands.push_back(band);
  }
  return e;
}

// The fit problem with the delay tau removed from the data: f_k = H_k e^{+j w_k tau}.
detail::VectorFitProblem problem_at(const FitData& data, double tau, bool direct_term) {
  detail::VectorFitProblem p;
  const Index K = data.w.size();
  p.s.resize(K);
  p.f.resize(K);
  for (Index k = 0; k < K; ++k) {
    p.s(k) = Complex(0.0, data.w(k) / data.w_ref);
    p.f(k) = data.h(k) * std::polar(1.0, data.w(k) * tau);
  }
  p.weight = data.weight;
  p.direct_term = direct_term;
  return p;
}

double rms_relative(const detail::VectorFit& fit, const detail::VectorFitProblem& p) {
  const ComplexVector model = detail::evaluate(fit, p.s);
  double sum = 0.0;
  for (Index k = 0; k < p.s.size(); ++k) sum += std::norm(model(k) - p.f(k)) / std::norm(p.f(k));
  return std::sqrt(sum / static_cast<double>(p.s.size()));
}

struct OrderFit {
  detail::VectorFit fit;
  double tau = 0.0, error = 0.0, bound = 0.0;
  int evaluations = 0;
};

// tau_max from the phase slope (see identification.hpp): the phase unwrapped along frequency by
// the principal value of H_{k+1} / H_k.
double delay_bound(const FitData& data, int order) {
  const Index K = data.w.size();
  double phase = 0.0;
  for (Index k = 0; k + 1 < K; ++k) phase += std::arg(data.h(k + 1) / data.h(k));
  const double span = data.w(K - 1) - data.w(0);
  if (!(span > 0.0)) return 0.0;
  return std::max(0.0, -phase / span + order * std::numbers::pi / (2.0 * span));
}

OrderFit fit_order(const FitData& data, int order, const IdentificationOptions& options) {
  const bool direct = options.direct_term == DirectTerm::kFree;
  OrderFit result;
  const detail::PoleSet start = detail::initial_poles(problem_at(data, 0.0, direct), order);
  const auto full_fit = [&](double tau) {
    const detail::VectorFitProblem p = problem_at(data, tau, direct);
    result.fit = detail::vector_fit(p, start, options.max_iterations, options.pole_tolerance);
    result.tau = tau;
    result.error = rms_relative(result.fit, p);
  };
  if (options.delay_mode != DelayMode::kAuto) {
    full_fit(options.delay_mode == DelayMode::kFixed ? options.delay : 0.0);
    return result;
  }
  result.bound = delay_bound(data, order);
  const auto error_at = [&](double tau) {
    ++result.evaluations;
    const detail::VectorFitProblem p = problem_at(data, tau, direct);
    const detail::VectorFit fit = detail::vector_fit(
        p, start, std::min(options.max_iterations, kSearchIterations), options.pole_tolerance);
    // The fit's own criterion (coherence weights included): (tau, G) minimize one objective.
    return detail::weighted_error(p, fit);
  };
  if (result.bound == 0.0) {
    full_fit(0.0);
    return result;
  }
  // Grid, then golden section on the best point's bracket.
  std::vector<double> grid(kDelayGridPoints), errors(kDelayGridPoints);
  for (int i = 0; i < kDelayGridPoints; ++i) {
    grid[i] = result.bound * i / (kDelayGridPoints - 1);
    errors[i] = error_at(grid[i]);
  }
  const int best =
      static_cast<int>(std::min_element(errors.begin(), errors.end()) - errors.begin());
  double a = grid[std::max(best - 1, 0)], b = grid[std::min(best + 1, kDelayGridPoints - 1)];
  const double ratio = (std::sqrt(5.0) - 1.0) / 2.0;
  double x1 = b - ratio * (b - a), x2 = a + ratio * (b - a);
  double e1 = error_at(x1), e2 = error_at(x2);
  while (b - a > kDelayTolerance * result.bound) {
    if (e1 <= e2) {
      b = x2;
      x2 = x1;
      e2 = e1;
      x1 = b - ratio * (b - a);
      e1 = error_at(x1);
    } else {
      a = x1;
      x1 = x2;
      e1 = e2;
      x2 = a + ratio * (b - a);
      e2 = error_at(x2);
    }
  }
  double tau = e1 <= e2 ? x1 : x2;
  if (errors[best] < std::min(e1, e2)) tau = grid[best];
  full_fit(tau);
  return result;
}

// The automatic order rule (identification.hpp): the smallest order at the floor, or that no
// order tried improves on by more than the threshold.
std::size_t choose_order(const std::vector<OrderRow>& table, double floor, double threshold) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& row : table) best = std::min(best, row.rms_relative_error);
  for (std::size_t i = 0; i < table.size(); ++i) {
    const double e = table[i].rms_relative_error;
    if (e <= floor || best >= (1.0 - threshold) * e) return i;
  }
  return table.size() - 1;
}

ComplexVector model_response(const lti::StateSpace& model, const Vector& w, double tau) {
  const lti::FrequencyResponse g = lti::frequency_response(model, w);
  ComplexVector h(w.size());
  for (Index k = 0; k < w.size(); ++k) h(k) = g.at(k)(0, 0) * std::polar(1.0, -w(k) * tau);
  return h;
}

ComplexVector channel(const lti::FrequencyResponse& r) {
  ComplexVector h(r.num_frequencies());
  for (Index k = 0; k < h.size(); ++k) h(k) = r.at(k)(0, 0);
  return h;
}

}  // namespace

std::string_view to_string(IdentificationStatus status) {
  switch (status) {
    case IdentificationStatus::kConverged:
      return "converged";
    case IdentificationStatus::kNotConverged:
      return "not_converged";
  }
  return "unknown";
}

Index identification_unknowns(int order, DirectTerm direct_term) {
  return 2 * static_cast<Index>(order) + 1 + (direct_term == DirectTerm::kFree ? 1 : 0);
}

IdentificationResult identify_model(const std::vector<lti::FrequencyResponse>& runs,
                                    const IdentificationOptions& options) {
  if (runs.empty()) throw_invalid("runs", "expected at least 1 measured FRF, got 0");
  validate(options, runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (runs[i].num_outputs() != 1 || runs[i].num_inputs() != 1)
      throw_invalid("runs[" + std::to_string(i) + "]",
                    "expected a 1 x 1 (SISO) FRF, got " + std::to_string(runs[i].num_outputs()) +
                        " x " + std::to_string(runs[i].num_inputs()));
  }
  const MeasurementSet set = combine_measurements(runs);
  IdentificationResult result;
  result.grid = set.message;
  const bool fitting_mean = options.centre_run < 0 && runs.size() > 1;
  result.centre = fitting_mean ? "mean of " + std::to_string(runs.size()) + " runs"
                               : "run " + std::to_string(std::max(options.centre_run, 0));

  FitData data;
  data.w = set.frequencies;
  data.h =
      fitting_mean
          ? channel(measurement_centre(set.measurements, CloudCentre::kMean))
          : channel(set.measurements[static_cast<std::size_t>(std::max(options.centre_run, 0))]);
  const Index K = data.w.size();
  for (Index k = 0; k < K; ++k) {
    if (!(std::abs(data.h(k)) > 0.0))
      throw_invalid("runs", "|H| = 0 at w = " + text(data.w(k)) + " rad/s (point " +
                                std::to_string(k) + " of the " + result.centre +
                                "): the fit weights by 1/|H|");
  }
  const double w_low = K > 1 && data.w(0) == 0.0 ? data.w(1) : data.w(0);
  data.w_ref = w_low > 0.0 ? std::sqrt(w_low * data.w(K - 1)) : 1.0;
  data.real_equations = 2 * K - (data.w(0) == 0.0 ? 1 : 0);
  result.real_equations = data.real_equations;
  result.reference_frequency = data.w_ref;
  data.weight = data.h.cwiseAbs().cwiseInverse();
  const Vector eps =
      options.coherence_weighting
          ? random_error(set.measurements, fitting_mean ? -1 : std::max(options.centre_run, 0))
          : Vector();
  if (eps.size() == K) data.weight = data.weight.cwiseQuotient(eps.cwiseMax(kRandomErrorFloor));

  // What the data support.
  const auto refuse = [&](int order) {
    throw_invalid("order", std::to_string(order) + " needs " +
                               std::to_string(identification_unknowns(order, options.direct_term)) +
                               " unknowns, the data give " + std::to_string(data.real_equations) +
                               " real equations (" + std::to_string(K) + " frequencies)");
  };
  int supported = 0;
  while (identification_unknowns(supported + 1, options.direct_term) <= data.real_equations)
    ++supported;
  std::vector<int> orders;
  if (options.order > 0) {
    if (options.order > supported) refuse(options.order);
    orders.push_back(options.order);
  } else {
    if (supported < 1) refuse(1);
    for (int n = 1; n <= std::min(options.max_order, supported); ++n) orders.push_back(n);
  }

  result.noise_floor = noise_floor(set.measurements, data.h, fitting_mean);
  // Orders upward; the sweep stops at the first order at the floor (no higher one is chosen).
  const double floor = std::max(kNumericalFloor, result.noise_floor);
  std::vector<OrderFit> fits;
  for (int n : orders) {
    fits.push_back(fit_order(data, n, options));
    const OrderFit& f = fits.back();
    result.order_table.push_back({n, f.error, f.tau, f.fit.iterations, f.fit.converged});
    if (f.error <= floor) break;
  }
  const bool automatic = options.order < 0;
  const std::size_t chosen =
      automatic ? choose_order(result.order_table, floor, options.improvement_threshold) : 0;
  const OrderFit& best = fits[chosen];

  // Realization: modal, balanced, then back from s / w_ref to s (A w_ref, B and C sqrt(w_ref),
  // which keeps the Gramians equal).
  lti::StateSpace model = detail::modal_realization(best.fit);
  // States of Hankel singular value <= 1e-12 sigma_1 are the numerically cancelled spare poles
  // of an order above the data's (their removal changes G by <= 2 n 1e-12 ||G||_inf).
  const lti::BalancedRealizationResult balanced =
      lti::balanced_realization(model, kTruncationTolerance);
  result.balanced = balanced.ok();
  if (balanced.ok()) model = balanced.system;
  const double root = std::sqrt(data.w_ref);
  model = lti::StateSpace(model.A() * data.w_ref, model.B() * root, model.C() * root, model.D(),
                          0.0, runs[0].channels().input_names, runs[0].channels().output_names);

  result.model = model;
  result.order = orders[chosen];
  result.delay = best.tau;
  result.delay_mode = options.delay_mode;
  result.delay_bound = best.bound;
  result.delay_evaluations = best.evaluations;
  result.iterations = best.fit.iterations;
  result.pole_change = best.fit.pole_change;
  result.status =
      best.fit.converged ? IdentificationStatus::kConverged : IdentificationStatus::kNotConverged;
  // The model's poles (after any truncation), one per conjugate pair.
  const ComplexVector model_poles = lti::poles(model);
  for (Index i = 0; i < model_poles.size(); ++i)
    if (model_poles(i).imag() >= 0.0) result.poles.push_back({model_poles(i), 0.0, 0.0});
  for (auto& p : result.poles) {
    p.frequency_hz = std::abs(p.pole) / (2.0 * std::numbers::pi);
    p.damping = -p.pole.real() / std::abs(p.pole);
  }
  std::sort(result.poles.begin(), result.poles.end(),
            [](const IdentifiedPole& a, const IdentifiedPole& b) {
              return a.frequency_hz < b.frequency_hz;
            });

  const ComplexVector response = model_response(model, data.w, result.delay);
  result.fit = run_error(data.w, response, data.h);
  for (const auto& run : set.measurements)
    result.runs.push_back(run_error(data.w, response, channel(run)));

  result.message =
      "order " + std::to_string(result.order) + " (" +
      (automatic ? "automatic, of 1.." + std::to_string(result.order_table.back().order)
                 : std::string("fixed")) +
      "), " + std::string(to_string(result.status)) + " after " +
      std::to_string(result.iterations) + " iterations (pole change " + text(result.pole_change) +
      "), rms relative error " + text(result.fit.rms_relative_error) + " against the " +
      result.centre +
      (result.balanced ? "; " + balanced.message : "; modal form (" + balanced.message + ")");
  return result;
}

nlohmann::json to_json(const IdentificationResult& r) {
  using nlohmann::json;
  const auto run_json = [](const RunError& e) {
    json bands = json::array();
    for (const auto& b : e.bands)
      bands.push_back({{"low_hz", b.low_hz},
                       {"high_hz", b.high_hz},
                       {"points", b.points},
                       {"rms_relative_error", b.rms_relative_error},
                       {"max_relative_error", b.max_relative_error}});
    return json{{"rms_relative_error", e.rms_relative_error},
                {"max_relative_error", e.max_relative_error},
                {"max_error_hz", e.max_error_hz},
                {"bands", bands}};
  };
  json poles = json::array();
  for (const auto& p : r.poles)
    poles.push_back({{"re", p.pole.real()},
                     {"im", p.pole.imag()},
                     {"frequency_hz", p.frequency_hz},
                     {"damping", p.damping}});
  json runs = json::array();
  for (std::size_t i = 0; i < r.runs.size(); ++i) {
    json e = run_json(r.runs[i]);
    e["run"] = i;
    runs.push_back(e);
  }
  json table = json::array();
  for (const auto& row : r.order_table)
    table.push_back({{"order", row.order},
                     {"rms_relative_error", row.rms_relative_error},
                     {"delay_s", row.delay},
                     {"iterations", row.iterations},
                     {"converged", row.converged}});
  const char* mode = r.delay_mode == DelayMode::kAuto    ? "auto"
                     : r.delay_mode == DelayMode::kFixed ? "fixed"
                                                         : "none";
  return json{{"status", to_string(r.status)},
              {"message", r.message},
              {"order", r.order},
              {"iterations", r.iterations},
              {"converged", r.ok()},
              {"pole_change", r.pole_change},
              {"delay",
               {{"seconds", r.delay},
                {"mode", mode},
                {"search_bound_s", r.delay_bound},
                {"search_fits", r.delay_evaluations},
                {"in_model", false},
                {"note",
                 "the state-space model excludes the delay: plant = "
                 "model(s) exp(-s delay)"}}},
              {"reference_frequency_rad_s", r.reference_frequency},
              {"balanced", r.balanced},
              {"states", r.model.num_states()},
              {"stable", lti::is_stable(r.model)},
              {"poles", poles},
              {"fit", run_json(r.fit)},
              {"centre", r.centre},
              {"runs", runs},
              {"noise_floor", r.noise_floor},
              {"order_table", table},
              {"real_equations", r.real_equations},
              {"grid", r.grid}};
}

}  // namespace kestrel::weights
