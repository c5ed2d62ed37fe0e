// W1 fit: per-order pipeline (convex start, polish, certificate with gain raise) and the order
// search; the stages live in w1_fit_<stage>.cpp behind w1_fit_backends.hpp.
#include "kestrel/weights/w1_fit.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <vector>

#include "power_spectrum.hpp"
#include "w1_fit_backends.hpp"

namespace kestrel::weights {
namespace {

using namespace w1;

// Orders whose certified max and mean excess are both within this of the best are equally good
// (the lowest one is chosen). It must exceed the scatter of the polish's local minima under a
// 1e-9 change of the data: on the bundled gimbal radius (0.1 Hz - 5 kHz) order 8 gave 12.92 dB or
// 12.78 dB. The mean keeps a low order that only matches the max (pinned at a jump of the
// radius) from winning over a much tighter one: the dual-stage gimbal fit, order 1 at 6.46 dB
// max / 4.34 dB mean against order 2 at 6.17 / 1.22.
constexpr double kOrderToleranceDb = 0.5;
// Grid (in ln r) the radius is rounded up to before the search (fit_uncertainty_weight).
constexpr double kRadiusQuantum = 1e-4;
// The search stops once an order is this close to the excess lower bound.
constexpr double kLowerBoundReachedDb = 0.05;

struct OrderFit {
  Layout layout;
  std::vector<double> theta;  // final: gain raised until certified
  WeightCertificate certificate;
  W1OrderRow row;
  double gain_raise_db = 0.0;
};

// One candidate weight of an order: theta (gain normalized to the grid envelope), certified,
// the gain raised by the missing margin (plus a growing safety) until the certificate holds.
struct Candidate {
  std::vector<double> theta;
  WeightCertificate certificate;
  double gain_raise_db = 0.0;
};

Candidate certify_candidate(const Problem& problem, const Layout& layout, std::vector<double> theta,
                            const Vector& w, const Vector& radius) {
  Candidate c;
  detail::PowerSpectrum spectrum = physical_spectrum(problem, layout, theta);
  c.certificate = detail::certify_power_spectrum(spectrum, w, radius);
  for (int attempt = 0; attempt < 8 && !c.certificate.certified; ++attempt) {
    const double raise_db =
        std::max(0.0, -c.certificate.min_margin_db) + kSafetyDb * std::pow(4.0, attempt);
    theta[0] += raise_db / kDbPerNeper;
    spectrum.log_gain2 += raise_db / kDbPerNeper2;
    c.gain_raise_db += raise_db;
    c.certificate = detail::certify_power_spectrum(spectrum, w, radius);
  }
  c.theta = std::move(theta);
  return c;
}

// Certified max excess used to rank candidates (not certified: +inf).
double rank(const Candidate& c) {
  return c.certificate.certified && std::isfinite(c.certificate.max_excess_db)
             ? c.certificate.max_excess_db
             : HUGE_VAL;
}

// Index of the largest grid excess ln|W(jw_k)| - ln r_k of theta.
Index worst_point(const Problem& problem, const Layout& layout, const std::vector<double>& theta,
                  double& log_excess) {
  std::vector<double> F(static_cast<std::size_t>(problem.w.size()));
  log_magnitude(layout, theta.data(), problem.w, F.data(), nullptr, 0);
  Index worst = 0;
  log_excess = -HUGE_VAL;
  for (Index k = 0; k < problem.w.size(); ++k) {
    const double e = F[static_cast<std::size_t>(k)] - problem.log_r(k);
    if (e > log_excess) log_excess = e, worst = k;
  }
  return worst;
}

// The fit of one order from every start: the convex start (Ipopt), the neutral start, the
// resonance start, and with the fits of lower orders (automatic order) the warm start from
// order n - 1 (a cancelling pair added) and the notch start from order n - 2; each polished
// (NLopt) and certified, the smallest certified max excess kept. Order n - 1's certified weight
// itself (with the cancelling pair: the same W, so the same certificate) is a candidate too, so
// the certified max excess never grows with the order.
OrderFit fit_order(const Problem& problem, const Vector& w, const Vector& radius, int order,
                   const W1FitOptions& options, const std::vector<OrderFit>& lower) {
  const auto start_time = std::chrono::steady_clock::now();
  OrderFit fit;
  fit.layout = make_layout(order, order - options.relative_degree);
  fit.row.order = order;
  fit.row.start_status = "not run";
  fit.row.polish_status = "not run";
  const OrderFit* previous = nullptr;
  const OrderFit* two_below = nullptr;
  for (const OrderFit& f : lower) {
    if (f.layout.poles() + 1 == order && f.layout.zeros() + 1 == fit.layout.zeros()) previous = &f;
    if (f.layout.poles() + 2 == order && f.layout.zeros() + 2 == fit.layout.zeros() &&
        f.layout.zero_reals == fit.layout.zero_reals && f.layout.pole_reals == fit.layout.pole_reals)
      two_below = &f;
  }
  struct Start {
    std::string name;
    std::vector<double> theta;
  };
  std::vector<Start> starts;
  if (order == 0) {
    starts.push_back({"constant", {0.0}});
    fit.row.start_status = "closed form (constant weight)";
  } else {
    if (options.optimizer != W1Optimizer::kNlopt) {
      StartResult start = ipopt_start(problem, fit.layout, options.max_start_iterations,
                                      options.max_start_points, options.scaled_start);
      fit.row.start_status = start.status;
      if (!start.theta.empty()) starts.push_back({"convex start", std::move(start.theta)});
    }
    if (options.optimizer != W1Optimizer::kIpopt || starts.empty()) {
      starts.push_back({"neutral start", neutral_start(problem, fit.layout)});
      starts.push_back({"resonance start", resonance_start(problem, fit.layout)});
      if (previous != nullptr) {
        std::vector<double> warm = extend_by_one(previous->theta, previous->layout, fit.layout);
        warm[0] -= previous->gain_raise_db / kDbPerNeper;  // polish from the un-raised weight
        starts.push_back({"previous order", std::move(warm)});
      }
      if (two_below != nullptr) {
        double log_excess = 0.0;
        const Index at = worst_point(problem, two_below->layout, two_below->theta, log_excess);
        starts.push_back({"notch on order " + std::to_string(order - 2),
                          notch_start(problem, two_below->theta, two_below->layout, log_excess, at)});
      }
    }
  }
  const bool run_polish = order > 0 && options.optimizer != W1Optimizer::kIpopt;
  Candidate best;
  bool have_best = false;
  std::string statuses, chosen = "none";
  for (Start& start : starts) {
    clamp_to_bounds(fit.layout, problem, start.theta);
    normalize_gain(fit.layout, problem, start.theta);
    if (run_polish) {
      const std::string status =
          polish(problem, fit.layout, options.max_polish_evaluations, start.theta);
      statuses += (statuses.empty() ? "" : "; ") + start.name + ": " + status;
      clamp_to_bounds(fit.layout, problem, start.theta);
      normalize_gain(fit.layout, problem, start.theta);
    }
    Candidate c = certify_candidate(problem, fit.layout, start.theta, w, radius);
    if (!have_best || rank(c) < rank(best)) {
      best = std::move(c);
      have_best = true;
      chosen = start.name;
    }
  }
  if (previous != nullptr) {
    // Order n - 1's certified weight, exactly (see above).
    Candidate kept = certify_candidate(
        problem, fit.layout, extend_by_one(previous->theta, previous->layout, fit.layout), w, radius);
    kept.gain_raise_db += previous->gain_raise_db;
    if (rank(kept) < rank(best)) {
      best = std::move(kept);
      chosen = "order " + std::to_string(order - 1) + " kept";
    }
  }
  if (run_polish) fit.row.polish_status = statuses + " (kept: " + chosen + ")";
  fit.theta = std::move(best.theta);
  fit.certificate = std::move(best.certificate);
  fit.gain_raise_db = best.gain_raise_db;
  fit.row.min_margin_db = fit.certificate.min_margin_db;
  fit.row.max_excess_db = fit.certificate.max_excess_db;
  fit.row.max_envelope_excess_db = fit.certificate.max_envelope_excess_db;
  fit.row.area_db_decade = fit.certificate.area_db_decade;
  fit.row.certified = fit.certificate.certified;
  fit.row.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return fit;
}

void validate_options(const W1FitOptions& o) {
  const auto fail = [](const std::string& what) { throw InvalidInput("options." + what); };
  if (o.max_order < 0 || o.max_order > 20)
    fail("max_order: expected 0..20, got " + std::to_string(o.max_order));
  if (o.order < -1 || o.order > o.max_order)
    fail("order: expected -1 (automatic) or 0..max_order = " + std::to_string(o.max_order) +
         ", got " + std::to_string(o.order));
  if (o.relative_degree < 0 || o.relative_degree > o.max_order)
    fail("relative_degree: expected 0..max_order = " + std::to_string(o.max_order) + ", got " +
         std::to_string(o.relative_degree));
  if (o.order >= 0 && o.relative_degree > o.order)
    fail("relative_degree: expected <= order = " + std::to_string(o.order) + ", got " +
         std::to_string(o.relative_degree));
  if (!(o.target_excess_db > 0.0) || !std::isfinite(o.target_excess_db))
    fail("target_excess_db: expected a finite value > 0, got " +
         std::to_string(o.target_excess_db));
  if (o.max_polish_evaluations < 1)
    fail("max_polish_evaluations: expected >= 1, got " + std::to_string(o.max_polish_evaluations));
  if (o.max_start_points < 0 || o.max_start_points == 1)
    fail("max_start_points: expected 0 (all) or >= 2, got " + std::to_string(o.max_start_points));
  if (o.max_start_iterations < 1)
    fail("max_start_iterations: expected >= 1, got " + std::to_string(o.max_start_iterations));
  if (!(o.min_damping > 0.0 && o.min_damping < 1.0))
    fail("min_damping: expected a value in (0, 1), got " + std::to_string(o.min_damping));
}

}  // namespace

std::string_view to_string(W1Optimizer optimizer) {
  switch (optimizer) {
    case W1Optimizer::kIpopt:
      return "ipopt";
    case W1Optimizer::kNlopt:
      return "nlopt";
    case W1Optimizer::kBoth:
      return "both";
  }
  return "unknown";
}

std::string_view to_string(W1FitStatus status) {
  switch (status) {
    case W1FitStatus::kSuccess:
      return "success";
    case W1FitStatus::kTargetNotReached:
      return "target_not_reached";
    case W1FitStatus::kCertificateFailed:
      return "certificate_failed";
  }
  return "unknown";
}

W1FitResult fit_uncertainty_weight(const Vector& w, const Vector& measured_radius,
                                   const W1FitOptions& options) {
  detail::validate_grid(w, measured_radius);
  validate_options(options);
  const auto start_time = std::chrono::steady_clock::now();
  // The search runs on the radius rounded up to a grid of 1e-4 in ln r (< 0.0009 dB higher): a
  // change of the data in its last digits (1e-9 relative) then leaves the input of every
  // optimizer, and so the chosen order, the same unless a point sits within 1e-9 of a grid line
  // (probability 1e-5 per point), where the polish's local minima would otherwise scatter by up
  // to 2 dB (measured on data/frf/voice-coil). The chosen weight, which overbounds the rounded
  // radius, is certified at the end against the measured one.
  Vector radius(measured_radius.size());
  for (Index k = 0; k < radius.size(); ++k)
    radius(k) = std::exp(std::ceil(std::log(measured_radius(k)) / kRadiusQuantum) * kRadiusQuantum);

  Problem problem;
  const Index count = w.size();
  problem.log_w0 = 0.5 * (std::log(w(0)) + std::log(w(count - 1)));
  problem.log_r_ref = radius.array().log().mean();
  problem.min_damping = options.min_damping;
  problem.w = (w.array().log() - problem.log_w0).exp();
  problem.log_r = radius.array().log() - problem.log_r_ref;
  problem.log_e.resize(count);
  for (Index k = 0; k < count; ++k) {
    double e = problem.log_r(k);
    if (!options.envelope_constraints) {
      problem.log_e(k) = e;
      continue;
    }
    if (k > 0) e = std::max(e, problem.log_r(k - 1));
    if (k + 1 < count) e = std::max(e, problem.log_r(k + 1));
    problem.log_e(k) = e;
  }

  std::vector<OrderFit> fits;
  int chosen = -1;
  // Each row's figures against the measured radius (the search ranks on the rounded one).
  const auto report = [&](OrderFit& f) {
    const WeightCertificate c = detail::certify_power_spectrum(
        physical_spectrum(problem, f.layout, f.theta), w, measured_radius);
    f.row.min_margin_db = c.min_margin_db;
    f.row.max_excess_db = c.max_excess_db;
    f.row.max_envelope_excess_db = c.max_envelope_excess_db;
    f.row.area_db_decade = c.area_db_decade;
    f.row.certified = c.certified;
    if (options.on_order) options.on_order(f.row);
  };
  if (options.order >= 0) {
    fits.push_back(fit_order(problem, w, radius, options.order, options, fits));
    report(fits.back());
    chosen = 0;
  } else {
    const double lower_bound_db = detail::excess_lower_bound_db(radius);
    for (int order = options.relative_degree; order <= options.max_order; ++order) {
      fits.push_back(fit_order(problem, w, radius, order, options, fits));
      report(fits.back());
      const OrderFit& f = fits.back();
      if (f.certificate.certified && f.certificate.max_excess_db <= options.target_excess_db) {
        chosen = static_cast<int>(fits.size()) - 1;
        break;
      }
      // No order can go below the radius's own jumps: stop once there.
      if (f.certificate.certified &&
          f.certificate.max_excess_db <= lower_bound_db + kLowerBoundReachedDb)
        break;
    }
  }
  W1FitResult result;
  result.optimizer = options.optimizer;
  bool target_met = chosen >= 0;
  if (chosen < 0) {
    // The lowest order within kOrderToleranceDb of the smallest certified max excess and of the
    // smallest mean excess: a choice that a last-digit change of the data cannot flip.
    double smallest = HUGE_VAL, smallest_mean = HUGE_VAL;
    for (const OrderFit& f : fits) {
      if (!f.certificate.certified) continue;
      smallest = std::min(smallest, f.certificate.max_excess_db);
      smallest_mean = std::min(smallest_mean, f.certificate.mean_excess_db);
    }
    for (std::size_t i = 0; i < fits.size() && chosen < 0; ++i)
      if (fits[i].certificate.certified &&
          fits[i].certificate.max_excess_db <= smallest + kOrderToleranceDb &&
          fits[i].certificate.mean_excess_db <= smallest_mean + kOrderToleranceDb)
        chosen = static_cast<int>(i);
    // None within both (the best max and the best mean at different orders): the max alone.
    for (std::size_t i = 0; i < fits.size() && chosen < 0; ++i)
      if (fits[i].certificate.certified &&
          fits[i].certificate.max_excess_db <= smallest + kOrderToleranceDb)
        chosen = static_cast<int>(i);
  }
  for (const OrderFit& f : fits) result.orders.push_back(f.row);
  if (chosen < 0) chosen = 0;
  OrderFit best = fits[static_cast<std::size_t>(chosen)];
  // The certificate against the measured radius (<= the rounded one: it holds whenever the
  // search's did; the gain raise is there for the rounding of the test itself).
  Candidate measured =
      certify_candidate(problem, best.layout, best.theta, w, measured_radius);
  best.theta = std::move(measured.theta);
  best.certificate = std::move(measured.certificate);
  best.gain_raise_db += measured.gain_raise_db;
  result.weight = realize(problem, best.layout, best.theta, result.poles, result.zeros);
  result.order = best.row.order;
  result.min_margin_db = best.certificate.min_margin_db;
  result.max_excess_db = best.certificate.max_excess_db;
  result.max_excess_frequency = best.certificate.max_excess_frequency;
  result.excess_lower_bound_db = best.certificate.excess_lower_bound_db;
  result.max_envelope_excess_db = best.certificate.max_envelope_excess_db;
  result.mean_excess_db = best.certificate.mean_excess_db;
  result.area_db_decade = best.certificate.area_db_decade;
  result.certified = best.certificate.certified;
  result.tightest_frequency = best.certificate.tightest_frequency;
  result.gain_raise_db = best.gain_raise_db;
  std::ostringstream os;
  if (!result.certified) {
    result.status = W1FitStatus::kCertificateFailed;
    os << "no certified weight: " << best.certificate.message;
  } else if (options.order < 0 && !target_met) {
    result.status = W1FitStatus::kTargetNotReached;
    os << "no order up to " << options.max_order
       << " reaches max excess <= " << options.target_excess_db << " dB; best order "
       << result.order << " has " << result.max_excess_db << " dB";
    if (result.excess_lower_bound_db > options.target_excess_db)
      os << " (no weight of any order can: the radius jumps by " << result.excess_lower_bound_db
         << " dB between neighbouring grid points)";
    os << "; " << best.certificate.message;
  } else {
    result.status = W1FitStatus::kSuccess;
    os << "order " << result.order << ", max excess " << result.max_excess_db << " dB; "
       << best.certificate.message;
  }
  if (best.gain_raise_db > 0.0) os << "; gain raised by " << best.gain_raise_db << " dB to certify";
  result.message = os.str();
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return result;
}

nlohmann::json to_json(const W1FitResult& result) {
  nlohmann::json orders = nlohmann::json::array();
  for (const W1OrderRow& row : result.orders) {
    orders.push_back({{"order", row.order},
                      {"min_margin_db", row.min_margin_db},
                      {"max_excess_db", row.max_excess_db},
                      {"max_envelope_excess_db", row.max_envelope_excess_db},
                      {"area_db_decade", row.area_db_decade},
                      {"seconds", row.seconds},
                      {"certified", row.certified},
                      {"start_status", row.start_status},
                      {"polish_status", row.polish_status}});
  }
  return {{"order", result.order},
          {"min_margin_db", result.min_margin_db},
          {"max_excess_db", result.max_excess_db},
          {"max_excess_frequency", result.max_excess_frequency},
          {"excess_lower_bound_db", result.excess_lower_bound_db},
          {"max_envelope_excess_db", result.max_envelope_excess_db},
          {"mean_excess_db", result.mean_excess_db},
          {"area_db_decade", result.area_db_decade},
          {"certified", result.certified},
          {"tightest_frequency", result.tightest_frequency},
          {"optimizer", std::string(to_string(result.optimizer))},
          {"seconds", result.seconds},
          {"status", std::string(to_string(result.status))},
          {"message", result.message},
          {"gain_raise_db", result.gain_raise_db},
          {"orders", orders}};
}

}  // namespace kestrel::weights
