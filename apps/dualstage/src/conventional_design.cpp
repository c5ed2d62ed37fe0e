#include "kestrel/dualstage/conventional_design.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/weights/performance_weight.hpp"

namespace kestrel::dualstage {

namespace {

lti::StateSpace scaled_output(const lti::StateSpace& sys, double factor) {
  return lti::StateSpace(sys.A(), sys.B(), factor * sys.C(), factor * sys.D());
}

}  // namespace

ConventionalDesign design_conventional(const DesignConfig& config, const DesignReport& report) {
  const weights::PerformanceWeight w2 = weights::first_order_performance_weight(
      config.performance.peak_sensitivity, config.performance.bandwidth,
      config.performance.dc_sensitivity);
  const lti::StateSpace W2 = lti::append(w2.model, w2.model);
  const Matrix A = error_dynamics(config.nominal, Compensation::none);
  const Vector grid_hz = lti::log_frequency_grid(0.1, 2000.0, 600);
  const double target = config.weights.overall_bandwidth_hz;
  const double rho_g = report.rho_gimbal;

  ConventionalDesign out;
  out.rho_gimbal = rho_g;
  out.target_bandwidth_hz = target;
  auto design_at = [&](double rho_m, double tolerance, ClosedLoopAnalysis* analysis) {
    DesignConfig local = config;
    local.relative_tolerance = tolerance;
    const lti::StateSpace W1 = lti::append(scaled_output(report.gimbal_weight.weight, rho_g),
                                           scaled_output(report.lens_weight.weight, rho_m));
    Design design = design_with_weights(local, W1, W2, nullptr, A);
    *analysis = analyze_closed_loop(design, grid_hz, Compensation::none);
    std::ostringstream line;
    line << "rho_M = " << rho_m << ": overall " << analysis->overall_bandwidth_hz << " Hz, coarse "
         << analysis->coarse_bandwidth_hz << " Hz";
    out.log.push_back(line.str());
    return design;
  };
  // The overall bandwidth falls as rho_M grows (a heavier lens penalty): bracket, then bisect.
  auto bandwidth_at = [&](double rho_m) {
    ClosedLoopAnalysis analysis;
    design_at(rho_m, 1e-4, &analysis);
    return std::isfinite(analysis.overall_bandwidth_hz) ? analysis.overall_bandwidth_hz : 0.0;
  };
  double lo = 0.3, hi = 1e3;  // rho_M with bandwidth above / below the target
  double bw_lo = bandwidth_at(lo), bw_hi = bandwidth_at(hi);
  if (!(bw_lo >= target && bw_hi <= target))
    throw std::runtime_error(
        "conventional: rho_M in [0.3, 1e3] does not bracket the overall "
        "bandwidth target " +
        format_double(target) + " Hz (" + format_double(bw_lo) + " .. " + format_double(bw_hi) +
        " Hz)");
  for (int iteration = 0; iteration < 40 && hi / lo > 1.0 + 1e-4; ++iteration) {
    const double mid = std::sqrt(lo * hi);
    const double bw = bandwidth_at(mid);
    if (bw >= target) {
      lo = mid;
      bw_lo = bw;
    } else {
      hi = mid;
      bw_hi = bw;
    }
    if (std::abs(bw - target) <= 0.005 * target) {
      lo = hi = mid;
      bw_lo = bw_hi = bw;
      break;
    }
  }
  out.upper_branch_hz = bw_lo;
  out.lower_branch_hz = bw_hi;
  // At a jump the bandwidth right at rho_M* flips with the gamma tolerance: the design kept is
  // 5 percent of rho_M inside the upper branch (the lens engaged, the dip above -3 dB), so that
  // its bandwidth is a property of the design and not of the bisection.
  out.rho_lens = hi / lo <= 1.0 + 1e-4 && std::abs(bw_lo - bw_hi) > 0.02 * target ? lo / 1.05 : lo;
  out.design = design_at(out.rho_lens, config.relative_tolerance, &out.closed_loop);
  out.target_reached = std::abs(out.closed_loop.overall_bandwidth_hz - target) <= 0.02 * target;
  return out;
}

}  // namespace kestrel::dualstage
