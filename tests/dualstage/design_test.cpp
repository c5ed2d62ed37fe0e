#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "kestrel/dualstage/controller.hpp"
#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/dualstage/monte_carlo.hpp"
#include "kestrel/dualstage/simulation.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/transfer_function.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "kestrel/weights/w1_fit.hpp"
#include "test_support.hpp"

namespace kestrel::dualstage {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

DesignConfig biquad_config() {
  DesignConfig config = default_config(KESTREL_SOURCE_DIR);
  config.weights.source = WeightSource::biquad;
  config.weights.auto_rho = false;
  return config;
}

// One shared run of the reference design: the synthesis is the expensive part.
const DesignReport& reference_report() {
  static const DesignReport report = design_dualstage(biquad_config());
  return report;
}

Complex siso_response(const lti::StateSpace& sys, double w) {
  return lti::frequency_response(sys, (Vector(1) << w).finished()).at(0)(0, 0);
}

TEST(DualStageDesign, ReproducesTheReferenceReconstruction) {
  // docs/dualstage-model.md section 7 (section 4 biquads, rho = (8, 22), gamma = 2 gamma_min).
  const DesignReport& report = reference_report();
  EXPECT_NEAR(report.design.gamma_opt / 4.098e-4, 1.0, 2e-3);
  EXPECT_NEAR(report.design.gamma / report.design.gamma_opt, 2.0, 1e-12);
  EXPECT_NEAR(report.closed_loop.coarse_bandwidth_hz, 25.2, 0.6);
  EXPECT_NEAR(report.closed_loop.overall_bandwidth_hz, 103.0, 1.5);
  EXPECT_NEAR(report.closed_loop.peak_sensitivity, 0.98, 0.03);
  EXPECT_NEAR(report.closed_loop.peak_complementary, 1.30, 0.03);
  EXPECT_NEAR(report.closed_loop.max_real_pole, -31.7, 0.5);
  EXPECT_NEAR(report.closed_loop.fastest_pole / 8.5e3, 1.0, 0.03);
  // K on [ec, ec', e, e'] (section 7, three significant digits).
  const double reference[2][4] = {{3.79e4, 7.66e2, 2.55e2, 0.66},
                                  {-4.81e4, -1.00e3, 9.35e5, 3.45e3}};
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 4; ++j)
      EXPECT_NEAR(report.design.K(i, j) / reference[i][j], 1.0, 0.015)
          << "K(" << i << "," << j << ")";
}

TEST(DualStageDesign, RobustnessOfTheReferenceDesign) {
  // Section 7: stable against the section 4 measured plant with max Re = -27.4; the bundled
  // FRFs are that plant plus noise, so the winding-number check must agree with the eigenvalues.
  const RobustnessCheck& check = reference_report().robustness;
  EXPECT_TRUE(check.stable_on_measured) << check.message;
  EXPECT_NEAR(check.measured_max_real_pole, -27.4, 0.5);
  EXPECT_LT(check.nominal_discrete_radius, 1.0);
  EXPECT_LT(check.measured_discrete_radius, 1.0);
  EXPECT_TRUE(check.frf_check_passed) << check.message;
  ASSERT_EQ(check.frf_winding.size(), 4u);
  for (int winding : check.frf_winding) EXPECT_EQ(winding, 0);
  EXPECT_GT(check.frf_min_ratio, 0.0);
}

TEST(DualStageDesign, FeedbackControllerLoopEqualsTheStateFeedbackLoop) {
  // The nominal linear compensation cancels the nominal stage dynamics exactly, so the loop of
  // the stage models with feedback_controller has the poles of Ae + B2e K (plus none other).
  const Design& design = reference_report().design;
  const Index n = design.augmented.num_states();
  const Matrix closed = design.augmented.A() + design.augmented.B().rightCols(2) * design.K;
  const ComplexVector expected = lti::sorted_eigenvalues(closed);
  EXPECT_NEAR(reference_report().robustness.nominal_max_real_pole, expected.real().maxCoeff(),
              1e-6 * expected.cwiseAbs().maxCoeff());
  const ComplexVector loop = lti::sorted_eigenvalues(reference_loop(design).A());
  ASSERT_EQ(loop.size(), n);
  for (Index k = 0; k < n; ++k)
    EXPECT_LT(std::abs(loop(k) - expected(k)), 1e-7 * std::abs(expected(k)) + 1e-9) << k;
}

TEST(DualStageDesign, ReferenceLoopIsConsistent) {
  // yT = theta + Ag eta and e = yd - yT: the e channel is 1 - (yT channel) at every frequency.
  const lti::StateSpace loop = reference_loop(reference_report().design);
  const Vector w = (Vector(3) << 1.0, 300.0, 3000.0).finished();
  const lti::FrequencyResponse response = lti::frequency_response(loop, w);
  for (Index k = 0; k < w.size(); ++k) {
    const ComplexMatrix& H = response.at(k);
    EXPECT_LT(std::abs(H(2, 0) - (1.0 - H(1, 0))), 1e-12 * (1.0 + std::abs(H(1, 0))));
    EXPECT_LT(std::abs(H(2, 1) + H(1, 1)), 1e-12 * (1.0 + std::abs(H(1, 1))));
  }
}

TEST(DualStageDesign, AugmentedPlantMatchesEquation21) {
  // Static W1 = diag(a, b) and a first-order W2: z1 = W1 v, z2 = W2 [e; ec] with
  // s^2 ec = w_y - v_y and s^2 e = (w_y + w_f) - (v_y + v_f).
  const lti::StateSpace W1 = lti::append(lti::StateSpace::gain(Matrix::Constant(1, 1, 2.0)),
                                         lti::StateSpace::gain(Matrix::Constant(1, 1, 3.0)));
  const lti::StateSpace w2 = lti::transfer_function((Vector(2) << 0.5, 4.0).finished(),
                                                    (Vector(2) << 1.0, 0.2).finished());
  const lti::StateSpace P = augmented_plant(W1, lti::append(w2, w2));
  ASSERT_EQ(P.num_states(), 6);
  ASSERT_EQ(P.num_inputs(), 4);
  ASSERT_EQ(P.num_outputs(), 4);
  for (double w : {0.3, 7.0, 150.0}) {
    const ComplexMatrix H = lti::frequency_response(P, (Vector(1) << w).finished()).at(0);
    const Complex s(0.0, w), W2 = siso_response(w2, w);
    ComplexMatrix expected = ComplexMatrix::Zero(4, 4);
    expected(0, 2) = 2.0;
    expected(1, 3) = 3.0;
    const Complex g = 1.0 / (s * s);
    // row 2: z2_e = W2 e, row 3: z2_ec = W2 ec; columns w_y, w_f, v_y, v_f
    expected(2, 0) = W2 * g;
    expected(2, 1) = W2 * g;
    expected(2, 2) = -W2 * g;
    expected(2, 3) = -W2 * g;
    expected(3, 0) = W2 * g;
    expected(3, 2) = -W2 * g;
    EXPECT_LT((H - expected).norm(), 1e-12 * expected.norm()) << "w = " << w;
  }
}

TEST(DualStageDesign, MeasuredModelsHaveTheNominalLowFrequencyResponse) {
  // The unmodeled dynamics have unit DC gain: at 0.5 Hz the measured and nominal angle
  // channels agree to the phase lag of the delay and the coil pole, and at the resonance pole
  // frequency the gimbal channel is larger than the nominal one.
  const DesignConfig config = biquad_config();
  const lti::StateSpace g0 = gimbal_nominal_model(config.nominal.gimbal);
  const lti::StateSpace g1 = gimbal_measured_model(config.nominal.gimbal, config.measured);
  const lti::StateSpace l0 = lens_nominal_model(config.nominal.lens);
  const lti::StateSpace l1 = lens_measured_model(config.nominal.lens, config.measured);
  const double w = kTwoPi * 0.5;
  const Complex rg =
      siso_response(lti::select(g1, {0}, {0}), w) / siso_response(lti::select(g0, {0}, {0}), w);
  const Complex rl =
      siso_response(lti::select(l1, {0}, {0}), w) / siso_response(lti::select(l0, {0}, {0}), w);
  EXPECT_NEAR(std::abs(rg), 1.0, 1e-3);
  EXPECT_NEAR(std::abs(rl), 1.0, 1e-3);
  EXPECT_NEAR(std::arg(rl), -w * (config.measured.delay + 1.0 / (kTwoPi * 2000.0)), 1e-4);
  // The derivative output is the angle output times s.
  const Complex angle = siso_response(lti::select(l1, {0}, {0}), 900.0);
  const Complex rate = siso_response(lti::select(l1, {1}, {0}), 900.0);
  EXPECT_LT(std::abs(rate - Complex(0.0, 900.0) * angle), 1e-10 * std::abs(rate));
  const double wp = kTwoPi * config.measured.gimbal.pole_hz;
  EXPECT_GT(std::abs(siso_response(lti::select(g1, {0}, {0}), wp)),
            2.0 * std::abs(siso_response(lti::select(g0, {0}, {0}), wp)));
}

TEST(DualStageDesign, RhoScalesTheBandwidths) {
  // Section 4 design knobs: a larger rho_G penalizes the coarse effort, so the coarse loop gets
  // slower; the overall bandwidth stays with the fine stage.
  DesignConfig config = biquad_config();
  config.weights.rho_gimbal = 16.0;
  config.relative_tolerance = 1e-4;
  const DesignReport heavier = design_dualstage(config);
  EXPECT_LT(heavier.closed_loop.coarse_bandwidth_hz,
            0.9 * reference_report().closed_loop.coarse_bandwidth_hz);
  EXPECT_GT(heavier.design.gamma_opt, reference_report().design.gamma_opt);
}

TEST(DualStageDesign, AutoRhoReachesTheBandwidthTargets) {
  DesignConfig config = biquad_config();
  config.weights.auto_rho = true;
  config.weights.coarse_bandwidth_hz = 20.0;
  config.weights.overall_bandwidth_hz = 90.0;
  config.relative_tolerance = 1e-4;
  const DesignReport report = design_dualstage(config);
  EXPECT_NEAR(report.closed_loop.coarse_bandwidth_hz / 20.0, 1.0, 5e-3);
  EXPECT_NEAR(report.closed_loop.overall_bandwidth_hz / 90.0, 1.0, 5e-3);
  EXPECT_FALSE(report.rho_log.empty());
}

TEST(DualStageDesign, SlowSampleTimeIsNamed) {
  DesignConfig config = biquad_config();
  config.control_period = 1e-3;  // Ts |lambda| = 8.5
  config.relative_tolerance = 1e-3;
  try {
    design_dualstage(config);
    FAIL() << "a 1 kHz controller was accepted";
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("controller.sample_time"), std::string::npos)
        << error.what();
  }
}

// The bundled default: W1 fitted to the bundled FRFs (fit target = running maximum of the
// radius), rho = (7.7, 34.6). One shared run.
const DesignReport& bundled_report() {
  static const DesignReport report = design_dualstage(
      read_config(std::string(KESTREL_SOURCE_DIR) + "/data/dualstage/default.json"));
  return report;
}

TEST(DualStageDesign, BundledMeasuredFrfWeightsAreCertifiedOverbounds) {
  // Each stage's fit target is the running maximum of its measured radius (so >= the radius and
  // nondecreasing), and the returned weight is certified against it between grid points.
  for (const StageWeight* stage :
       {&bundled_report().gimbal_weight, &bundled_report().lens_weight}) {
    ASSERT_TRUE(stage->fit.has_value());
    EXPECT_TRUE(stage->fit->certified) << stage->fit->message;
    ASSERT_EQ(stage->fit_target.size(), stage->radius.size());
    for (Index k = 0; k < stage->radius.size(); ++k) {
      EXPECT_GE(stage->fit_target(k), stage->radius(k)) << k;
      if (k > 0) {
        EXPECT_GE(stage->fit_target(k), stage->fit_target(k - 1)) << k;
      }
    }
    const weights::WeightCertificate certificate =
        weights::certify_weight(stage->weight, stage->frequencies, stage->fit_target);
    EXPECT_TRUE(certificate.certified) << certificate.message;
    const weights::WeightCertificate on_radius =
        weights::certify_weight(stage->weight, stage->frequencies, stage->radius);
    EXPECT_TRUE(on_radius.certified) << on_radius.message;
    EXPECT_GE(on_radius.min_margin_db, certificate.min_margin_db - 1e-9);
    EXPECT_NEAR(stage->fit_min_hz, 3.0, 0.05);
    EXPECT_NEAR(stage->fit_max_hz, 5000.0, 1.0);
  }
}

TEST(DualStageDesign, BundledDesignMeetsThePaperTargets) {
  // Issue targets: coarse bandwidth in [20, 30] Hz, overall in [90, 120] Hz (the paper: below
  // 27 Hz and 104 Hz), the loop stable on the measured model in continuous time and at the
  // 10 kHz control rate, and the winding-number check on every measured run.
  const DesignReport& report = bundled_report();
  EXPECT_GT(report.closed_loop.coarse_bandwidth_hz, 20.0);
  EXPECT_LT(report.closed_loop.coarse_bandwidth_hz, 30.0);
  EXPECT_GT(report.closed_loop.overall_bandwidth_hz, 90.0);
  EXPECT_LT(report.closed_loop.overall_bandwidth_hz, 120.0);
  const RobustnessCheck& check = report.robustness;
  EXPECT_TRUE(check.stable_on_measured) << check.message;
  EXPECT_LT(check.measured_discrete_radius, 1.0) << check.message;
  EXPECT_LT(check.nominal_discrete_radius, 1.0) << check.message;
  EXPECT_TRUE(check.frf_check_passed) << check.message;
  for (int winding : check.frf_winding) EXPECT_EQ(winding, 0);
  // gamma is pinned by the low-frequency level of rho_G W_G: at DC v_y must cancel w_y, so
  // ||T_zw|| >= |rho_G W_G(0)| whatever the gain.
  const double pinned =
      report.rho_gimbal * std::abs(siso_response(report.gimbal_weight.weight, 0.0));
  EXPECT_GE(report.design.gamma_opt, pinned * (1 - 1e-6));
}

TEST(DualStageDesign, LensAdaptationHoldsASoftLensDraw) {
  // Monte-Carlo draw 7 of seed 1 (lens wf x 0.959, Af x 1.037): with theta_y2 alone adapted the
  // bundled design's fine stage runs to its stroke; adapting the lens parameters (the bundled
  // default) holds it within the paper's AH error.
  const Design& design = bundled_report().design;
  const Scenario base = make_scenario(CaseId::experiment, design.nominal, 2.0);
  Scenario scenario = base;
  scenario.truth = draw_truth(base.truth, MonteCarloBounds{}, draw_seed(1, 7));
  ASSERT_LT(scenario.truth.plant.lens.natural_frequency,
            0.97 * design.nominal.lens.natural_frequency);
  Design theta_y2_only = design;
  for (std::size_t i : {std::size_t{kThetaF1}, std::size_t{kThetaF2}, std::size_t{kThetaFu}}) {
    ASSERT_GT(design.adaptation.gains[i], 0.0);
    theta_y2_only.adaptation.gains[i] = 0.0;
  }
  const SimulationMetrics adapted = simulate(make_controller(design), scenario).metrics;
  const SimulationMetrics fixed = simulate(make_controller(theta_y2_only), scenario).metrics;
  EXPECT_FALSE(adapted.stroke_exceeded);
  EXPECT_LT(adapted.max_error_deg, 0.011);
  EXPECT_TRUE(fixed.stroke_exceeded || fixed.max_error_deg > 0.1) << fixed.max_error_deg;
}

TEST(DualStageDesign, FittingTheRadiusItselfLeavesTheCoarseLoopUnpenalized) {
  // The reason for the running-maximum target: fitted to the radius itself, W_G falls by more
  // than 20 dB between its low-frequency peak and the crossover band, so at the same rho the
  // coarse loop is much faster than the paper's.
  DesignConfig config =
      read_config(std::string(KESTREL_SOURCE_DIR) + "/data/dualstage/default.json");
  config.weights.fit_target = FitTarget::radius;
  config.relative_tolerance = 1e-3;
  // Fitted to the radius, the lens weight puts a loop pole at the zero cap (8.5e3 rad/s), too
  // fast for 10 kHz (decision 2 of docs/dualstage.md); the point here is the coarse loop, so the
  // controller runs at 50 kHz.
  config.control_period = 2e-5;
  const DesignReport tight = design_dualstage(config);
  EXPECT_GT(tight.closed_loop.coarse_bandwidth_hz,
            1.5 * bundled_report().closed_loop.coarse_bandwidth_hz);
  const StageWeight& gimbal = tight.gimbal_weight;
  const double at_30_hz = std::abs(siso_response(gimbal.weight, kTwoPi * 30.0));
  EXPECT_GT(gimbal.fit_target.maxCoeff() / at_30_hz, 10.0);
}

TEST(DualStageConfig, BundledConfigurations) {
  // reconstruction.json is exactly the section 7 design (the code defaults with the biquads);
  // default.json the code defaults with fixed rho = (7.7, 34.6) and the measured-FRF fit.
  const std::string dir = std::string(KESTREL_SOURCE_DIR) + "/data/dualstage/";
  EXPECT_EQ(config_to_json(read_config(dir + "reconstruction.json")),
            config_to_json(biquad_config()));
  const DesignConfig bundled = read_config(dir + "default.json");
  DesignConfig expected = default_config(KESTREL_SOURCE_DIR);
  expected.weights.auto_rho = false;
  expected.weights.rho_gimbal = 7.7;
  expected.weights.rho_lens = 34.6;
  // The lens parameters adapt at theta_y2's normalized rate Gamma / theta0^2 = 1e7 / 16.
  expected.adaptation.gains[kThetaF1] = 4.9e17;
  expected.adaptation.gains[kThetaF2] = 1.1e12;
  expected.adaptation.gains[kThetaFu] = 1.2e9;
  for (std::size_t i : {std::size_t{kThetaF1}, std::size_t{kThetaF2}, std::size_t{kThetaFu}}) {
    const double theta0 = expected.adaptation.initial[i];
    EXPECT_NEAR(expected.adaptation.gains[i] / (theta0 * theta0), 1e7 / 16.0, 0.05 * 1e7 / 16.0);
  }
  EXPECT_EQ(config_to_json(bundled), config_to_json(expected));
  EXPECT_EQ(bundled.weights.source, WeightSource::measured_frf);
  EXPECT_EQ(bundled.weights.fit_target, FitTarget::running_max);
  EXPECT_EQ(bundled.weights.gimbal_frf.size(), 4u);
}

TEST(DualStageConfig, JsonRoundTripKeepsEveryField) {
  DesignConfig config = default_config(KESTREL_SOURCE_DIR);
  config.nominal.gimbal.inertia = 0.031;
  config.weights.fit_min_hz = 2.5;
  config.weights.fit_target = FitTarget::radius;
  config.weights.auto_rho = false;
  config.weights.rho_gimbal = 7.5;
  config.adaptation.gains[kThetaY2] = 3e6;
  const nlohmann::json document = config_to_json(config);
  const DesignConfig back = config_from_json(document, "/");
  EXPECT_EQ(config_to_json(back), document);
  EXPECT_DOUBLE_EQ(back.nominal.gimbal.inertia, 0.031);
  EXPECT_DOUBLE_EQ(back.weights.rho_gimbal, 7.5);
  EXPECT_FALSE(back.weights.auto_rho);
  EXPECT_EQ(back.weights.fit_target, FitTarget::radius);
  ASSERT_EQ(back.weights.gimbal_frf.size(), 4u);
  // No mapping given: no frf_columns key (the bundled configuration's JSON is unchanged).
  EXPECT_FALSE(document["weights"].contains("frf_columns"));
}

TEST(DualStageConfig, FrfColumnMappingIsReadAndWritten) {
  nlohmann::json document = config_to_json(default_config(KESTREL_SOURCE_DIR));
  document["weights"]["frf_columns"] = {{"frequency", "Freq(Hz)"}, {"frequency_unit", "Hz"},
                                        {"magnitude", "S21(DB)"}, {"magnitude_unit", "dB"},
                                        {"phase", "S21(DEG)"}, {"phase_unit", "deg"}};
  const DesignConfig config = config_from_json(document, "/");
  const weights::FrfCsvOptions& csv = config.weights.frf_csv;
  EXPECT_EQ(csv.frequency_column, "Freq(Hz)");
  EXPECT_EQ(csv.magnitude_column, "S21(DB)");
  EXPECT_EQ(csv.phase_column, "S21(DEG)");
  EXPECT_EQ(csv.frequency_unit, weights::FrequencyUnit::kHertz);
  EXPECT_EQ(csv.magnitude_unit, weights::MagnitudeUnit::kDecibel);
  EXPECT_EQ(csv.phase_unit, weights::PhaseUnit::kDegrees);
  EXPECT_EQ(csv.layout, weights::ResponseLayout::kMagnitudePhase);
  EXPECT_EQ(config_to_json(config)["weights"]["frf_columns"]["magnitude"], "S21(DB)");
  EXPECT_EQ(config_to_json(config_from_json(config_to_json(config), "/")), config_to_json(config));
}

TEST(DualStageConfig, PerStageFitSettingsOverrideTheSharedOnes) {
  // weights.lens_fit replaces only the keys it gives, for the lens only; the shared keys stay
  // the default of both stages (and of the keys a stage section leaves out).
  nlohmann::json document = config_to_json(default_config(KESTREL_SOURCE_DIR));
  document.merge_patch(nlohmann::json::parse(
      R"({"weights": {"max_order": 5, "lens_fit": {"max_order": 2, "fit_max_hz": 3000,
          "target_excess_db": 4}, "gimbal_fit": {"max_zero_hz": 900}}})"));
  const DesignConfig config = config_from_json(document, "/");
  const StageFitSettings gimbal = stage_fit_settings(config.weights, config.weights.gimbal_fit);
  const StageFitSettings lens = stage_fit_settings(config.weights, config.weights.lens_fit);
  EXPECT_EQ(gimbal.max_order, 5);
  EXPECT_DOUBLE_EQ(gimbal.fit_max_hz, 5000.0);
  EXPECT_DOUBLE_EQ(gimbal.max_zero_hz, 900.0);
  EXPECT_DOUBLE_EQ(gimbal.target_excess_db, 6.0);
  EXPECT_EQ(lens.max_order, 2);
  EXPECT_DOUBLE_EQ(lens.fit_max_hz, 3000.0);
  EXPECT_DOUBLE_EQ(lens.fit_min_hz, 3.0);
  EXPECT_DOUBLE_EQ(lens.max_zero_hz, 1350.0);
  EXPECT_DOUBLE_EQ(lens.target_excess_db, 4.0);
  // Written back only where given, and read back the same.
  const nlohmann::json written = config_to_json(config);
  EXPECT_EQ(written["weights"]["lens_fit"].size(), 3u);
  EXPECT_EQ(config_to_json(config_from_json(written, "/")), written);
  EXPECT_FALSE(config_to_json(default_config(KESTREL_SOURCE_DIR))["weights"].contains("lens_fit"));

  // The design uses them: a lens weight of order 0 (a constant) with the gimbal's left alone.
  DesignConfig constant_lens = default_config(KESTREL_SOURCE_DIR);
  constant_lens.weights.auto_rho = false;
  constant_lens.weights.rho_gimbal = 7.7;
  constant_lens.weights.rho_lens = 34.6;
  constant_lens.weights.lens_fit.max_order = 0;
  const DesignReport report = design_dualstage(constant_lens);
  ASSERT_TRUE(report.lens_weight.fit.has_value());
  EXPECT_EQ(report.lens_weight.fit->order, 0);
  EXPECT_EQ(report.lens_weight.weight.num_states(), 0);
  ASSERT_TRUE(report.gimbal_weight.fit.has_value());
  EXPECT_EQ(report.gimbal_weight.fit->order, bundled_report().gimbal_weight.fit->order);
}

void expect_config_error(const std::string& patch, const std::string& expected) {
  nlohmann::json document = config_to_json(default_config(KESTREL_SOURCE_DIR));
  document.merge_patch(nlohmann::json::parse(patch));
  try {
    config_from_json(document, "/");
    FAIL() << "accepted " << patch;
  } catch (const InvalidInput& error) {
    EXPECT_NE(std::string(error.what()).find(expected), std::string::npos)
        << patch << " -> " << error.what();
  }
}

TEST(DualStageConfig, BadFieldsAreNamed) {
  expect_config_error(R"({"plant": {"gimbal": {"inertia": -1}}})", "plant.gimbal.inertia");
  expect_config_error(R"({"plant": {"lens": {"damping": "x"}}})",
                      "plant.lens.damping: expected a number");
  expect_config_error(R"({"weights": {"source": "guess"}})", "weights.source");
  expect_config_error(R"({"weights": {"fit_max_hz": 1.0}})", "weights.fit_max_hz");
  expect_config_error(R"({"weights": {"lens_fit": {"max_order": 30}}})",
                      "weights.lens_fit.max_order: expected 0..20, got 30");
  expect_config_error(R"({"weights": {"gimbal_fit": {"fit_max_hz": 2.0}}})",
                      "weights.gimbal_fit.fit_max_hz: expected above fit_min_hz");
  expect_config_error(R"({"weights": {"gimbal_fit": {"max_ordr": 3}}})",
                      "weights.gimbal_fit.max_ordr");
  expect_config_error(R"({"weights": {"lens_fit": {"target_excess_db": "tight"}}})",
                      "weights.lens_fit.target_excess_db: expected a number");
  expect_config_error(R"({"weights": {"rho_lens": "big"}})", "weights.rho_lens");
  expect_config_error(R"({"weights": {"fit_target": "envelope"}})", "weights.fit_target");
  expect_config_error(R"({"performance": {"peak_sensitivity": 0.5}})",
                      "performance.peak_sensitivity");
  expect_config_error(R"({"adaptation": {"lower": {"theta_y2": 100}}})", "adaptation");
  expect_config_error(R"({"adaptation": {"gains": {"theta_q": 1}}})",
                      "adaptation.gains.theta_q: unknown parameter");
  expect_config_error(R"({"weights": {"gimbal_frf": []}})", "weights.gimbal_frf");
  expect_config_error(R"({"wieghts": {}})", "wieghts: unknown field");
  expect_config_error(R"({"weights": {"frf_columns": {"freq": "f"}}})",
                      "weights.frf_columns.freq: unknown field");
  expect_config_error(R"({"weights": {"frf_columns": {"frequency_unit": "kHz"}}})",
                      "weights.frf_columns.frequency_unit: expected \"hz\" or \"rad/s\", got \"kHz\"");
  expect_config_error(R"({"weights": {"frf_columns": {"real": "a", "phase": "b"}}})",
                      "expected either magnitude and phase or real and imaginary columns");
  expect_config_error(R"({"weights": {"frf_columns": {"frequency": 3}}})",
                      "weights.frf_columns.frequency: expected a column name");
  expect_config_error(R"({"plant": {"gimbal": {"inertai": 0.03}}})",
                      "plant.gimbal.inertai: unknown field");
}

void expect_config_file_error(const std::filesystem::path& path, const std::string& expected) {
  try {
    read_config(path);
    FAIL() << "accepted " << path;
  } catch (const InvalidInput& error) {
    const std::string what = error.what();
    EXPECT_EQ(what.rfind(path.string(), 0), 0u) << what;  // starts with the path
    EXPECT_NE(what.find(expected), std::string::npos) << what;
  }
}

TEST(DualStageConfig, YamlAndTomlReadLikeJson) {
  // The bundled default written by hand in YAML and TOML reads to the same configuration.
  const std::string dir = std::string(KESTREL_SOURCE_DIR) + "/data/dualstage";
  auto runs = [&](const std::string& stage) {
    std::ostringstream list;
    for (int run = 1; run <= 4; ++run)
      list << (run > 1 ? ", " : "") << '"' << dir << "/../frf/" << stage << "_run" << run
           << ".csv\"";
    return list.str();
  };
  const std::string gimbal = runs("gimbal"), lens = runs("msl");
  const std::string yaml = "weights:\n  source: measured_frf\n  gimbal_frf: [" + gimbal +
                           "]\n  lens_frf: [" + lens +
                           "]\n  fit_min_hz: 3\n  fit_max_hz: 5000\n  fit_target: running_max\n"
                           "  rho_gimbal: 7.7\n  rho_lens: 34.6\nperformance:\n"
                           "  peak_sensitivity: 1.5\n  bandwidth: 50.24\n  dc_sensitivity: 0.01\n"
                           "synthesis: {suboptimality: 1.0, relative_tolerance: 1e-6}\n"
                           "controller:\n  sample_time: 0.0001\nadaptation:\n  gains:\n"
                           "    theta_y2: 1.0e+7\n    theta_f1: 4.9e17\n    theta_f2: 1.1e12\n"
                           "    theta_fu: 1.2e9\n";
  const std::string toml =
      "[weights]\nsource = \"measured_frf\"\ngimbal_frf = [" + gimbal + "]\nlens_frf = [" + lens +
      "]\nfit_min_hz = 3.0\nfit_max_hz = 5000.0\nfit_target = \"running_max\"\n"
      "rho_gimbal = 7.7\nrho_lens = 34.6\n[performance]\n"
      "peak_sensitivity = 1.5\nbandwidth = 50.24\ndc_sensitivity = 0.01\n"
      "[synthesis]\nsuboptimality = 1.0\nrelative_tolerance = 1e-6\n"
      "[controller]\nsample_time = 1e-4\n[adaptation.gains]\n"
      "theta_y2 = 1e7\ntheta_f1 = 4.9e17\ntheta_f2 = 1.1e12\ntheta_fu = 1.2e9\n";
  const std::filesystem::path scratch =
      std::filesystem::temp_directory_path() /
      ("kestrel_yaml_toml_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
       "_" + std::to_string(static_cast<long>(::getpid())));
  std::filesystem::create_directories(scratch);
  const nlohmann::json expected = config_to_json(read_config(dir + "/default.json"));
  for (const auto& [name, text] : {std::pair{"c.yaml", yaml}, std::pair{"c.toml", toml}}) {
    const std::filesystem::path path = scratch / name;
    std::ofstream(path) << text;
    EXPECT_EQ(config_to_json(read_config(path)), expected) << name;
  }
  // A field error names the field in these formats too.
  std::ofstream(scratch / "bad.yaml") << "weights:\n  fit_target: envelope\n";
  expect_config_file_error(scratch / "bad.yaml", "weights.fit_target");
  std::ofstream(scratch / "bad.toml") << "[weights]\nrho_lens = \"big\"\n";
  expect_config_file_error(scratch / "bad.toml", "weights.rho_lens");
  std::ofstream(scratch / "broken.toml") << "[weights\n";
  expect_config_file_error(scratch / "broken.toml", "malformed TOML: line 1");
  std::filesystem::remove_all(scratch);
}

TEST(DualStageConfig, MissingFrfFileIsNamed) {
  DesignConfig config = default_config(KESTREL_SOURCE_DIR);
  config.weights.gimbal_frf.front() = "/nonexistent/gimbal.csv";
  try {
    design_dualstage(config);
    FAIL() << "a missing FRF file was accepted";
  } catch (const std::exception& error) {
    EXPECT_NE(std::string(error.what()).find("/nonexistent/gimbal.csv"), std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace kestrel::dualstage
