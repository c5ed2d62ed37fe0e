// The scenarios of docs/dualstage-model.md section 8 on the truth plant: the acceptance
// targets, and the reference reconstruction's numbers of section 7 as an independent cross-check
// (a Python model with Euler integration at 10 us; ours is RK4, so only close, not equal).
#include "kestrel/dualstage/simulation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>

#include "dualstage_fixture.hpp"

namespace kestrel::dualstage {
namespace {

using testing::dualstage_design;
using testing::expect_invalid;

SimulationMetrics run(CaseId id, Compensation compensation, double duration = 0.0) {
  ControllerOptions options;
  options.compensation = compensation;
  const ControllerModel model = make_controller(dualstage_design(), options);
  Scenario scenario = make_scenario(id, dualstage_design().nominal, duration);
  scenario.log_interval = 0.0;
  const SimulationMetrics m = simulate(model, scenario).metrics;
  EXPECT_FALSE(m.diverged) << to_string(id);
  EXPECT_FALSE(m.stroke_exceeded) << to_string(id);
  EXPECT_EQ(m.umy_saturated_fraction, 0.0) << to_string(id);
  return m;
}

void expect_estimates_within_bounds(const SimulationMetrics& m) {
  const AdaptationSettings& a = dualstage_design().adaptation;
  for (std::size_t i = 0; i < kNumAdaptedParameters; ++i) {
    EXPECT_GE(m.final_estimates[i], a.lower[i]) << i;
    EXPECT_LE(m.final_estimates[i], a.upper[i]) << i;
  }
}

// Case 1: yd = 5 deg sin(2 pi 0.3 t). Paper: H-inf 0.041 deg, AH 0.011 deg. Section 7: H-raw
// 0.0437, H-lin 0.0012, AH 0.0007 deg.
TEST(Scenario, Case1TrackingMeetsTheTargets) {
  const SimulationMetrics ah = run(CaseId::case1, Compensation::adaptive);
  const SimulationMetrics lin = run(CaseId::case1, Compensation::nominal_linear);
  const SimulationMetrics raw = run(CaseId::case1, Compensation::none);
  EXPECT_LE(ah.max_error_deg, 0.011);
  EXPECT_LE(ah.max_error_deg, 0.5 * lin.max_error_deg);
  EXPECT_LT(ah.rms_error_deg, lin.rms_error_deg);
  EXPECT_NEAR(lin.max_error_deg, 0.0012, 0.25 * 0.0012);
  EXPECT_NEAR(raw.max_error_deg, 0.0437, 0.15 * 0.0437);
  EXPECT_NEAR(ah.max_error_deg, 0.0007, 0.5 * 0.0007);
  // Demand (section 3): about 4.5 rad/s^2, 2.3 V; the reconstruction saw 3.6-4.1 V peaks.
  EXPECT_GT(ah.max_umy, 2.0);
  EXPECT_LT(ah.max_umy, 6.0);
  EXPECT_LT(ah.stroke_usage, 0.102);  // "< 51 um of 500 um in every case"
  expect_estimates_within_bounds(ah);
}

// Case 2: yd = 0, base 2 deg at 2 Hz. Paper: H-inf 0.042, AH 0.012. Section 7: H-raw 0.0438,
// H-lin 0.0023, AH 0.0001 deg.
TEST(Scenario, Case2DisturbanceRejectionMeetsTheTargets) {
  const SimulationMetrics ah = run(CaseId::case2, Compensation::adaptive);
  const SimulationMetrics lin = run(CaseId::case2, Compensation::nominal_linear);
  const SimulationMetrics raw = run(CaseId::case2, Compensation::none);
  EXPECT_LE(ah.max_error_deg, 0.012);
  EXPECT_LE(ah.max_error_deg, 0.5 * lin.max_error_deg);
  EXPECT_NEAR(lin.max_error_deg, 0.0023, 0.25 * 0.0023);
  EXPECT_NEAR(raw.max_error_deg, 0.0438, 0.15 * 0.0438);
  EXPECT_LT(ah.max_error_deg, 3.0 * 0.0001);
  EXPECT_LT(ah.stroke_usage, 0.102);
  expect_estimates_within_bounds(ah);
}

// Case 3: true Coulomb 1.1 Afy0, estimate from the nominal. Section 7: 4.00 -> 4.400 at 3 s
// (truth 4.40); first-period max |e| 1.24e-4 deg, last 3.1e-5 deg.
TEST(Scenario, Case3CoulombEstimateConverges) {
  const SimulationMetrics ah = run(CaseId::case3, Compensation::adaptive);
  EXPECT_LT(ah.coulomb_error_at_check, 0.02);
  EXPECT_LT(ah.coulomb_error_final, 0.01);
  EXPECT_LT(ah.last_period_max_error_deg, 0.5 * ah.first_period_max_error_deg);
  const double truth = 1.1 * dualstage_design().nominal.gimbal.theta_y2();
  EXPECT_NEAR(ah.final_estimates[kThetaY2], truth, 0.01 * truth);
  expect_estimates_within_bounds(ah);
  // Without adaptation the error does not shrink over the periods.
  const SimulationMetrics lin = run(CaseId::case3, Compensation::nominal_linear);
  EXPECT_GT(lin.last_period_max_error_deg, 0.9 * lin.first_period_max_error_deg);
  EXPECT_GT(lin.max_error_deg, 2.0 * ah.max_error_deg);
}

// The experiment case: case 2 on the "measured" truth (resonances, coil pole, 0.3 ms delay).
TEST(Scenario, ExperimentCaseIsStableAndAhBeatsTheConventionalLoop) {
  const SimulationMetrics ah = run(CaseId::experiment, Compensation::adaptive);
  const SimulationMetrics lin = run(CaseId::experiment, Compensation::nominal_linear);
  EXPECT_LE(ah.max_error_deg, 0.012);
  EXPECT_LE(ah.max_error_deg, 0.5 * lin.max_error_deg);
  expect_estimates_within_bounds(ah);
}

// Halving the RK4 step changes the case 2 error by far less than the tolerances above: the
// plant integration is converged at the default 10 us.
TEST(Scenario, PlantIntegrationIsConvergedAtTheDefaultStep) {
  const ControllerModel model = make_controller(dualstage_design());
  Scenario scenario = make_scenario(CaseId::case2, dualstage_design().nominal, 1.5);
  scenario.log_interval = 0.0;
  const double coarse = simulate(model, scenario).metrics.max_error_deg;
  scenario.max_step = 5e-6;
  const double fine = simulate(model, scenario).metrics.max_error_deg;
  EXPECT_NEAR(coarse, fine, 0.01 * fine);
}

TEST(Scenario, TimeSeriesRowsMatchTheMetrics) {
  const ControllerModel model = make_controller(dualstage_design());
  Scenario scenario = make_scenario(CaseId::case1, dualstage_design().nominal, 1.0);
  scenario.log_interval = 1e-4;  // every control step
  const SimulationResult result = simulate(model, scenario);
  ASSERT_EQ(result.series.rows(), 10000);
  ASSERT_EQ(static_cast<std::size_t>(result.series.cols()), result.header.size());
  EXPECT_EQ(result.header[6], "e");
  double max_e = 0.0;
  for (Index k = 0; k < result.series.rows(); ++k) {
    const auto row = result.series.row(k);
    EXPECT_NEAR(row(6), row(1) - row(5), 1e-15);  // e = yd - LOS
    if (row(0) >= scenario.metric_start) max_e = std::max(max_e, std::abs(row(6)));
  }
  EXPECT_NEAR(max_e * 180.0 / std::numbers::pi, result.metrics.max_error_deg, 1e-15);
}

TEST(Scenario, CaseNamesAndBadScenarios) {
  EXPECT_EQ(case_from_string("1"), CaseId::case1);
  EXPECT_EQ(case_from_string("experiment"), CaseId::experiment);
  expect_invalid([] { case_from_string("4"); }, "case: expected 1, 2, 3 or experiment, got '4'");
  const ControllerModel model = make_controller(dualstage_design());
  Scenario scenario = make_scenario(CaseId::case2, dualstage_design().nominal);
  scenario.duration = 0.0;
  expect_invalid([&] { simulate(model, scenario); }, "duration: expected a finite value > 0");
  scenario = make_scenario(CaseId::case2, dualstage_design().nominal);
  scenario.metric_start = 10.0;
  expect_invalid([&] { simulate(model, scenario); }, "metric_start: expected in [0, duration)");
}

}  // namespace
}  // namespace kestrel::dualstage
