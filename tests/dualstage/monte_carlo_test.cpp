// Monte-Carlo robustness: deterministic per-draw seeds (the summary does not depend on the
// thread count), draws inside their bounds, percentiles, failures reported with their plant.
#include "kestrel/dualstage/monte_carlo.hpp"

#include <gtest/gtest.h>

#include <numeric>

#include "dualstage_fixture.hpp"
#include "kestrel/dualstage/simulation_io.hpp"

namespace kestrel::dualstage {
namespace {

using testing::dualstage_design;
using testing::expect_invalid;

MonteCarloOptions short_runs(int threads) {
  MonteCarloOptions options;
  options.runs = 5;
  options.seed = 42;
  options.threads = threads;
  options.duration = 1.0;
  return options;
}

TEST(MonteCarlo, SameSeedGivesTheSameSummaryWithOneAndTwoThreads) {
  const ControllerModel model = make_controller(dualstage_design());
  int calls = 0, last = 0;
  MonteCarloOptions one = short_runs(1);
  one.progress = [&](int finished, int total) {
    ++calls;
    EXPECT_EQ(total, 5);
    EXPECT_EQ(finished, last + 1);  // serialized and counting up
    last = finished;
  };
  const MonteCarloSummary a = run_monte_carlo(model, dualstage_design().nominal, one);
  const MonteCarloSummary b = run_monte_carlo(model, dualstage_design().nominal, short_runs(2));
  EXPECT_EQ(calls, 5);
  ASSERT_EQ(a.draws.size(), 5u);
  ASSERT_EQ(b.draws.size(), 5u);
  for (std::size_t i = 0; i < a.draws.size(); ++i) {
    EXPECT_EQ(a.draws[i].seed, b.draws[i].seed);
    EXPECT_EQ(a.draws[i].truth.plant.gimbal.inertia, b.draws[i].truth.plant.gimbal.inertia);
    EXPECT_EQ(a.draws[i].metrics.max_error_deg, b.draws[i].metrics.max_error_deg) << i;
    EXPECT_EQ(a.draws[i].metrics.rms_error_deg, b.draws[i].metrics.rms_error_deg) << i;
  }
  EXPECT_EQ(a.max_error_deg.max, b.max_error_deg.max);
  EXPECT_EQ(a.max_error_deg.p50, b.max_error_deg.p50);
  EXPECT_EQ(a.worst_index, b.worst_index);
  EXPECT_EQ(a.failures, b.failures);
  // Distinct draws, and the experiment case stays well inside the paper's AH error.
  EXPECT_NE(a.draws[0].truth.plant.gimbal.inertia, a.draws[1].truth.plant.gimbal.inertia);
  EXPECT_EQ(a.failures, 0);
  EXPECT_LT(a.max_error_deg.max, 0.011);
  EXPECT_EQ(a.max_error_deg.max,
            a.draws[static_cast<std::size_t>(a.worst_index)].metrics.max_error_deg);
}

TEST(MonteCarlo, DrawsStayInsideTheirBounds) {
  TruthPlantSettings base = make_scenario(CaseId::experiment, PlantParameters{}).truth;
  const MonteCarloBounds bounds;
  double min_factor = 2.0, max_factor = 0.0;
  for (int i = 0; i < 200; ++i) {
    const TruthPlantSettings t = draw_truth(base, bounds, draw_seed(3, i));
    const double f = t.plant.gimbal.inertia / base.plant.gimbal.inertia;
    min_factor = std::min(min_factor, f);
    max_factor = std::max(max_factor, f);
    EXPECT_GE(t.plant.gimbal.viscous, 0.5 * base.plant.gimbal.viscous);
    EXPECT_LE(t.plant.gimbal.viscous, 2.0 * base.plant.gimbal.viscous);
    // Both frequencies of a pair scale together.
    EXPECT_NEAR(t.unmodeled->gimbal.pole_hz / t.unmodeled->gimbal.zero_hz, 180.0 / 130.0, 1e-12);
    EXPECT_GE(t.unmodeled->lens.damping, 0.8 * 0.05);
    EXPECT_LE(t.unmodeled->lens.damping, 1.2 * 0.05);
  }
  EXPECT_GE(min_factor, 0.8);
  EXPECT_LE(max_factor, 1.2);
  EXPECT_LT(min_factor, 0.82);  // 200 uniform draws cover the range
  EXPECT_GT(max_factor, 1.18);
}

TEST(MonteCarlo, PercentilesInterpolateBetweenOrderStatistics) {
  std::vector<double> values(101);
  std::iota(values.begin(), values.end(), 0.0);
  std::reverse(values.begin(), values.end());
  const Distribution d = distribution(values);
  EXPECT_EQ(d.min, 0.0);
  EXPECT_EQ(d.p50, 50.0);
  EXPECT_EQ(d.p90, 90.0);
  EXPECT_EQ(d.max, 100.0);
  const Distribution two = distribution({1.0, 3.0});
  EXPECT_DOUBLE_EQ(two.p90, 2.8);
}

TEST(MonteCarlo, FailuresCarryTheirReasonAndPlant) {
  const ControllerModel model = make_controller(dualstage_design());
  MonteCarloOptions options = short_runs(2);
  options.runs = 3;
  options.max_error_limit_deg = 1e-9;  // nothing meets this
  const MonteCarloSummary s = run_monte_carlo(model, dualstage_design().nominal, options);
  EXPECT_EQ(s.failures, 3);
  for (const MonteCarloDraw& d : s.draws) {
    EXPECT_TRUE(d.failed);
    EXPECT_NE(d.failure.find("above the limit"), std::string::npos) << d.failure;
    EXPECT_GT(d.truth.plant.gimbal.inertia, 0.0);
  }
}

TEST(MonteCarlo, RejectsBadOptions) {
  const ControllerModel model = make_controller(dualstage_design());
  MonteCarloOptions options = short_runs(1);
  options.runs = 0;
  expect_invalid([&] { run_monte_carlo(model, PlantParameters{}, options); },
                 "runs: expected at least 1, got 0");
  options = short_runs(1);
  options.bounds.inertia = {1.2, 0.8};
  expect_invalid([&] { run_monte_carlo(model, PlantParameters{}, options); },
                 "bounds.inertia: inverted range");
}

TEST(MonteCarlo, SetBoundParsesNamedRanges) {
  MonteCarloBounds bounds;
  set_bound(bounds, "lens_frequency=0.9:1.1");
  set_bound(bounds, "viscous=1:1");
  EXPECT_EQ(bounds.lens_frequency.lower, 0.9);
  EXPECT_EQ(bounds.lens_frequency.upper, 1.1);
  EXPECT_EQ(bounds.viscous.lower, 1.0);
  EXPECT_EQ(bounds.viscous.upper, 1.0);
  EXPECT_EQ(bounds.inertia.lower, 0.8);  // the others keep their defaults
  // A draw honours the narrowed range: viscous pinned to its nominal value.
  const TruthPlantSettings base = make_scenario(CaseId::experiment, PlantParameters{}).truth;
  for (int i = 0; i < 20; ++i) {
    const TruthPlantSettings truth = draw_truth(base, bounds, draw_seed(3, i));
    EXPECT_EQ(truth.plant.gimbal.viscous, base.plant.gimbal.viscous);
    EXPECT_GE(truth.plant.lens.natural_frequency, 0.9 * base.plant.lens.natural_frequency);
    EXPECT_LE(truth.plant.lens.natural_frequency, 1.1 * base.plant.lens.natural_frequency);
  }
  const MonteCarloBounds before = bounds;
  expect_invalid([&] { set_bound(bounds, "stiffness=0.9:1.1"); },
                 "unknown parameter 'stiffness' (one of inertia, torque_constant");
  expect_invalid([&] { set_bound(bounds, "inertia=0.9"); }, "expected name=lower:upper");
  expect_invalid([&] { set_bound(bounds, "inertia=0.9:x"); }, "'x' is not a number");
  expect_invalid([&] { set_bound(bounds, "inertia=1.2:0.8"); }, "bounds.inertia: inverted range");
  expect_invalid([&] { set_bound(bounds, "coulomb=0:1"); }, "bounds.coulomb: expected a factor");
  EXPECT_EQ(bounds.inertia.lower, before.inertia.lower);  // a rejected spec changes nothing
}

// The rows of a campaign (runs.jsonl) carry everything the summary needs: a draw read back from
// its row has the same metrics, factors and truth plant, bit for bit, so a resumed campaign
// summarizes to the same figures.
TEST(MonteCarlo, ADrawReadBackFromItsRowIsTheSameDraw) {
  const ControllerModel model = make_controller(dualstage_design());
  const MonteCarloOptions options = short_runs(1);
  const Scenario scenario = make_scenario(options.case_id, dualstage_design().nominal, 1.0);
  std::vector<MonteCarloDraw> draws, read;
  for (int i = 0; i < 3; ++i) {
    draws.push_back(i == 1 ? failed_draw(scenario, options, i, "disk on fire")
                           : run_draw(model, scenario, options, i));
    const nlohmann::json row = nlohmann::json::parse(draw_to_json(draws.back()).dump());
    read.push_back(draw_from_json(row, scenario.truth));
  }
  EXPECT_EQ(draw_to_json(read[1])["status"], "error");
  EXPECT_FALSE(draw_to_json(read[1]).contains("metrics"));
  EXPECT_EQ(read[1].failure, "simulation failed: disk on fire");
  for (int i = 0; i < 3; ++i) {
    const MonteCarloDraw& a = draws[static_cast<std::size_t>(i)];
    const MonteCarloDraw& b = read[static_cast<std::size_t>(i)];
    EXPECT_EQ(b.seed, draw_seed(42, i));
    EXPECT_EQ(metrics_to_json(a.metrics), metrics_to_json(b.metrics));
    EXPECT_EQ(truth_to_json(a.truth), truth_to_json(b.truth));
    // The factors applied to the base truth are draw_truth's plant.
    EXPECT_EQ(truth_to_json(b.truth),
              truth_to_json(draw_truth(scenario.truth, options.bounds, draw_seed(42, i))));
    EXPECT_EQ(b.truth.plant.gimbal.inertia,
              scenario.truth.plant.gimbal.inertia * b.factors.inertia);
  }
  EXPECT_EQ(monte_carlo_to_json(summarize(draws), options),
            monte_carlo_to_json(summarize(read), options));
  const MonteCarloSummary s = summarize(read);
  EXPECT_EQ(s.failures, 1);
  EXPECT_EQ(s.worst_index, 1);  // a draw that did not finish is the worst
}

}  // namespace
}  // namespace kestrel::dualstage
