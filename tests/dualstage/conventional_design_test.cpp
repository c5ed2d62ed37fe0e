// The paper's comparator (conventional_design.hpp) and the input-loop margins
// (design_margins.hpp) on the bundled default design.
#include "kestrel/dualstage/conventional_design.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include "kestrel/dualstage/design_margins.hpp"
#include "kestrel/dualstage/simulation.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/interconnect.hpp"

namespace kestrel::dualstage {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

struct Bundled {
  DesignConfig config;
  DesignReport report;
};

const Bundled& bundled() {
  static const Bundled b = [] {
    Bundled out;
    out.config =
        read_config(std::filesystem::path(KESTREL_SOURCE_DIR) / "data/dualstage/default.json");
    out.report = design_dualstage(out.config);
    return out;
  }();
  return b;
}

const ConventionalDesign& conventional() {
  static const ConventionalDesign c = design_conventional(bundled().config, bundled().report);
  return c;
}

double max_real(const Matrix& A) { return lti::sorted_eigenvalues(A).real().maxCoeff(); }

// The uncompensated nominal plant under the conventional controller, closed independently of
// the design's own analysis (u = C m, positive feedback: A + B Dc C ...).
double uncompensated_loop_max_real(const Design& design) {
  const lti::StateSpace plant = nominal_stages(design.nominal);
  const lti::StateSpace controller = feedback_controller(design, Compensation::none);
  const lti::StateSpace loop = lti::feedback(plant, controller, +1);
  return max_real(loop.A());
}

TEST(ConventionalDesign, StabilizesTheUncompensatedPlantWithTheAhCoarseLoop) {
  const ConventionalDesign& c = conventional();
  EXPECT_LT(c.closed_loop.max_real_pole, 0.0);
  EXPECT_NEAR(uncompensated_loop_max_real(c.design), c.closed_loop.max_real_pole,
              1e-6 * std::abs(c.closed_loop.max_real_pole));
  EXPECT_EQ(c.rho_gimbal, bundled().report.rho_gimbal);
  EXPECT_GE(c.closed_loop.coarse_bandwidth_hz, 20.0);
  EXPECT_LE(c.closed_loop.coarse_bandwidth_hz, 30.0);
  // It runs as designed: uncompensated, sampled at 10 kHz (make_controller's check is on the
  // uncompensated error dynamics), and holds Case 2.
  ControllerOptions options;
  options.compensation = Compensation::none;
  const ControllerModel model = make_controller(c.design, options);
  EXPECT_LT(model.spectral_radius, 1.0);
  Scenario scenario = make_scenario(CaseId::case2, c.design.nominal, 1.0);
  scenario.log_interval = 0.0;
  const SimulationMetrics m = simulate(model, scenario).metrics;
  EXPECT_FALSE(m.diverged);
  EXPECT_LT(m.max_error_deg, 0.05);
}

// The overall bandwidth of this family is not continuous in rho_M: it jumps over the 90-120 Hz
// band (docs/dualstage.md). The bisection brackets the jump to 1e-4 in rho_M; the design kept is
// on the upper branch, above the band.
TEST(ConventionalDesign, OverallBandwidthJumpsOverThePapersBand) {
  const ConventionalDesign& c = conventional();
  EXPECT_FALSE(c.target_reached);
  EXPECT_GT(c.upper_branch_hz, 120.0);
  EXPECT_LT(c.lower_branch_hz, 90.0);
  EXPECT_GE(c.closed_loop.overall_bandwidth_hz, c.upper_branch_hz);
  EXPECT_LT(c.closed_loop.overall_bandwidth_hz, 1.2 * c.upper_branch_hz);
  // 1 percent on either side of the kept rho_M * 1.05 lands on the two branches.
  const double rho_jump = 1.05 * c.rho_lens;
  auto overall = [&](double rho_m) {
    ConventionalDesign probe = c;
    const lti::StateSpace W1 =
        lti::append(lti::select(c.design.W1, {0}, {0}),
                    lti::StateSpace(lti::select(c.design.W1, {1}, {1}).A(),
                                    lti::select(c.design.W1, {1}, {1}).B(),
                                    rho_m / c.rho_lens * lti::select(c.design.W1, {1}, {1}).C(),
                                    rho_m / c.rho_lens * lti::select(c.design.W1, {1}, {1}).D()));
    DesignConfig config = bundled().config;
    config.relative_tolerance = 1e-4;
    const Design d = design_with_weights(config, W1, c.design.W2, nullptr,
                                         error_dynamics(config.nominal, Compensation::none));
    return analyze_closed_loop(d, lti::log_frequency_grid(0.1, 2000.0, 600), Compensation::none)
        .overall_bandwidth_hz;
  };
  EXPECT_GT(overall(rho_jump / 1.01), 120.0);
  EXPECT_LT(overall(rho_jump * 1.01), 90.0);
}

// Loop at a time at the plant inputs against the frequency response computed here: the lens
// loop with the gimbal loop closed, l = L11 - L10 L01 / (1 + L00) from L(jw) = -C(jw) G(jw), its
// disk margin alpha = 1 / max_w |1 / (1 + l) - 1/2| on a dense grid (a grid maximum: alpha from
// the grid is >= the certified one, and close to it), and |l| and arg l at the reported phase
// crossover.
TEST(InputLoopMargins, LensLoopAtATimeMatchesItsFrequencyResponse) {
  const Design& d = bundled().report.design;
  const lti::StateSpace G = nominal_stages(d.nominal);
  const InputLoopMargins m = input_loop_margins(d, Compensation::nominal_linear, G);
  ASSERT_TRUE(m.loop.closed_loop_stable);
  const lti::StateSpace L = -feedback_controller(d) * G;
  auto lens_loop = [&](double w) {
    const ComplexMatrix Lw = lti::frequency_response(L, (Vector(1) << w).finished()).at(0);
    return Lw(1, 1) - Lw(1, 0) * Lw(0, 1) / (1.0 + Lw(0, 0));
  };
  const lti::ChannelMargins& lens = m.loop.channels.at(1);
  double peak = 0.0;
  const Vector grid = lti::log_frequency_grid(1.0, 1e5, 4000);
  for (Index k = 0; k < grid.size(); ++k)
    peak = std::max(peak, std::abs(1.0 / (1.0 + lens_loop(grid(k))) - 0.5));
  EXPECT_GE(1.0 / peak, lens.disk.alpha * (1 - 1e-9));
  EXPECT_NEAR(1.0 / peak, lens.disk.alpha, 0.01 * lens.disk.alpha);
  const double w_gm = lens.classical.gain_margin_frequency;
  ASSERT_TRUE(std::isfinite(w_gm));
  const Complex l_gm = lens_loop(w_gm);
  EXPECT_NEAR(std::abs(std::arg(l_gm)), std::numbers::pi, 1e-6);
  EXPECT_NEAR(-20.0 * std::log10(std::abs(l_gm)), lens.classical.gain_margin_db, 1e-6);
  // The finding, now a number the design reports: the lens loop's disk margin is thin.
  EXPECT_LT(lens.disk.gain_db, 1.5);
  // The sampled loop with the implementation's one-period delay is still stable, and a delay
  // only costs margin.
  const InputLoopMargins sampled =
      input_loop_margins(d, Compensation::nominal_linear, G, d.control_period, 1);
  EXPECT_TRUE(sampled.loop.closed_loop_stable);
  EXPECT_LT(sampled.loop.closed_loop_stability_margin, 1.0);
  const InputLoopMargins sampled_more =
      input_loop_margins(d, Compensation::nominal_linear, G, d.control_period, 3);
  EXPECT_LT(sampled_more.loop.channels.at(0).disk.alpha, sampled.loop.channels.at(0).disk.alpha);
}

}  // namespace
}  // namespace kestrel::dualstage
