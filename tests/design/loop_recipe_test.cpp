// The loop recipe's stages on both bundled example plants (data/loop/voice-coil.yaml with a
// given nominal and additive W1, data/loop/flex-gimbal.yaml with an identified nominal and
// multiplicative W1), each checked against an independent computation; its configuration
// reader on bad input; and a deliberately fragile controller that the winding check must
// catch.
#include "kestrel/design/loop_recipe.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <numbers>

#include "kestrel/design/loop_config.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/discretization.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/transfer_function.hpp"
#include "kestrel/weights/uncertainty.hpp"

namespace kestrel::design {
namespace {

namespace fs = std::filesystem;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

fs::path example(const std::string& name) {
  return fs::path(KESTREL_SOURCE_DIR) / "data" / "loop" / (name + ".yaml");
}

Complex siso(const lti::StateSpace& sys, double w) {
  return lti::frequency_response(sys, Vector::Constant(1, w)).at(0)(0, 0);
}

// The sampled closed loop built by hand: x_G+ = Ad x_G + Bd u[k - N], e = -Cd x_G, controller
// x_K+ = AK x_K + BK e, u = CK x_K + DK e, N delay states; its spectral radius.
double closed_loop_radius(const lti::StateSpace& G, const lti::StateSpace& K, Index N) {
  const lti::StateSpace Gd = lti::c2d(G, K.sample_time());
  const Index ng = Gd.num_states(), nk = K.num_states(), n = ng + nk + N;
  Matrix A = Matrix::Zero(n, n);
  // u[k] = CK xK - DK Cd xG
  Matrix u_row = Matrix::Zero(1, n);
  u_row.block(0, 0, 1, ng) = -K.D()(0, 0) * Gd.C();
  u_row.block(0, ng, 1, nk) = K.C();
  A.block(0, 0, ng, ng) = Gd.A();
  A.block(ng, 0, nk, ng) = -K.B() * Gd.C();
  A.block(ng, ng, nk, nk) = K.A();
  if (N == 0) {
    A.block(0, 0, ng, n) += Gd.B() * u_row;
  } else {
    A.block(0, ng + nk + N - 1, ng, 1) = Gd.B();  // the oldest delayed u drives the plant
    A.block(ng + nk, 0, 1, n) = u_row;            // d0+ = u[k]
    for (Index i = 1; i < N; ++i) A(ng + nk + i, ng + nk + i - 1) = 1.0;
  }
  return lti::sorted_eigenvalues(A).cwiseAbs().maxCoeff();
}

// Every stage of one example, computed once for all the tests of that plant.
struct ExampleRun {
  LoopConfig config;
  LoopMeasurements measurements;
  LoopNominal nominal;
  LoopUncertainty uncertainty;
  LoopSynthesis synthesis;
  LoopChecks checks;
};

const ExampleRun& run_example(const std::string& name) {
  static std::map<std::string, std::unique_ptr<ExampleRun>> cache;
  auto& slot = cache[name];
  if (!slot) {
    slot = std::make_unique<ExampleRun>();
    ExampleRun& r = *slot;
    r.config = read_loop_config(example(name));
    r.measurements = read_loop_measurements(r.config);
    r.nominal = loop_nominal(r.config, r.measurements);
    r.uncertainty = fit_loop_uncertainty(r.config, r.measurements, r.nominal.model);
    r.synthesis = synthesize_loop(r.config, r.nominal.model, r.uncertainty.fit.weight);
    r.checks =
        check_loop_controller(r.measurements, r.nominal.model, r.uncertainty.fit.weight,
                              r.config.form, r.synthesis.discrete, r.config.computation_delay);
  }
  return *slot;
}

void check_measurements(const ExampleRun& r, const std::string& plant) {
  ASSERT_EQ(r.measurements.runs.size(), 5u);
  const Index points = plant == "voice-coil" ? 600 : 400;
  EXPECT_EQ(r.measurements.frequencies.size(), points);
  for (const auto& run : r.measurements.runs) {
    EXPECT_EQ(run.num_frequencies(), points);
    EXPECT_EQ(run.frequencies(), r.measurements.frequencies);
  }
}

void check_nominal(const ExampleRun& r, const std::string& plant) {
  EXPECT_TRUE(lti::is_stable(r.nominal.model));
  if (plant == "voice-coil") {
    EXPECT_FALSE(r.nominal.identified);
    EXPECT_EQ(r.nominal.model.num_states(), 2);  // nominal.json: the suspension mode
    return;
  }
  ASSERT_TRUE(r.nominal.identified);
  // Truth (data/frf/README.md): modes 82.9..87.5 Hz and 224..236 Hz, delay 0.4 ms.
  EXPECT_NEAR(r.nominal.delay, 0.4e-3, 0.02e-3);
  int near_first = 0, near_second = 0;
  for (const auto& pole : r.nominal.identification->poles) {
    near_first += std::abs(pole.frequency_hz - 85.2) < 3.0;
    near_second += std::abs(pole.frequency_hz - 230.0) < 7.0;
  }
  EXPECT_EQ(near_first, 1);
  EXPECT_EQ(near_second, 1);
}

// W1 over-bounds the radius of the runs, recomputed here from its definition.
void check_w1_overbounds_radius(const ExampleRun& r, const std::string& /*plant*/) {
  ASSERT_TRUE(r.uncertainty.fit.certified);
  const Vector& w = r.measurements.frequencies;
  const lti::FrequencyResponse G = lti::frequency_response(r.nominal.model, w);
  const lti::FrequencyResponse W1 = lti::frequency_response(r.uncertainty.fit.weight, w);
  const bool additive = r.config.form == weights::UncertaintyForm::kAdditive;
  for (Index k = 0; k < w.size(); ++k)
    for (const auto& run : r.measurements.runs) {
      const Complex g = G.at(k)(0, 0);
      const double radius = std::abs(run.at(k)(0, 0) - g) / (additive ? 1.0 : std::abs(g));
      EXPECT_GE(std::abs(W1.at(k)(0, 0)), radius * (1.0 - 1e-9)) << "at " << w(k) << " rad/s";
    }
}

// The synthesized continuous controller meets gamma on the design plant: |Wp S| and the
// weighted K S / T channel below gamma on a grid.
void check_synthesis_meets_gamma(const ExampleRun& r, const std::string& /*plant*/) {
  const LoopSynthesis& s = r.synthesis;
  ASSERT_TRUE(s.hinf.ok()) << s.hinf.message;
  EXPECT_LE(s.hinf.gamma, s.hinf.gamma_opt * (1.0 + r.config.suboptimality) * (1.0 + 1e-9));
  const Vector w = lti::log_frequency_grid(1e-1, 1e5, 2000);
  const bool additive = r.config.form == weights::UncertaintyForm::kAdditive;
  for (Index k = 0; k < w.size(); ++k) {
    const Complex G = siso(s.design_plant, w(k)), K = siso(s.controller, w(k));
    const Complex S = 1.0 / (1.0 + G * K);
    const double Wp = std::abs(siso(s.performance.model, w(k)));
    const double W1 = std::abs(siso(r.uncertainty.fit.weight, w(k)));
    EXPECT_LE(Wp * std::abs(S), s.hinf.gamma * (1.0 + 1e-6));
    EXPECT_LE(W1 * std::abs(additive ? K * S : G * K * S), s.hinf.gamma * (1.0 + 1e-6));
  }
  EXPECT_TRUE(s.discrete.is_discrete());
  EXPECT_DOUBLE_EQ(s.discrete.sample_time(), r.config.sample_time);
}

void check_certificate(const ExampleRun& r, const std::string& /*plant*/) {
  const LoopChecks& c = r.checks;
  EXPECT_TRUE(c.certified());
  EXPECT_LT(c.robust_peak, 1.0);
  for (const RunCheck& run : c.runs) {
    EXPECT_TRUE(run.stable) << run.name << ": " << run.margins.message;
    EXPECT_EQ(run.margins.winding.value_or(99), 0) << run.name;
  }
  // The spectral radius of the sampled loop, from a closed loop assembled by hand.
  EXPECT_NEAR(c.sampled_radius,
              closed_loop_radius(r.nominal.model, r.synthesis.discrete, r.config.computation_delay),
              1e-9);
  EXPECT_LT(c.sampled_radius, 1.0);
  // The worst margins over the runs are the worst of the runs' own.
  double worst_disk = 1e300;
  for (const RunCheck& run : c.runs) worst_disk = std::min(worst_disk, run.margins.disk.alpha);
  EXPECT_DOUBLE_EQ(c.disk.alpha, worst_disk);
  EXPECT_GT(c.disk.gain_db, 6.0);  // the examples keep a textbook disk margin
  EXPECT_GT(c.phase_margin_deg, 30.0);
  // Bandwidth: |S| = 1/sqrt(2) there, from the implemented controller on the nominal.
  const double wb = kTwoPi * c.bandwidth_hz;
  const Complex K = lti::implemented_controller_response(
      r.synthesis.discrete, Vector::Constant(1, wb), r.config.computation_delay)[0](0, 0);
  EXPECT_NEAR(std::abs(1.0 / (1.0 + siso(r.nominal.model, wb) * K)), 1.0 / std::sqrt(2.0), 2e-3);
}

void check_replay(const ExampleRun& r, const std::string& plant) {
  const std::vector<double> errors =
      record_loop_errors(r.nominal.model, r.synthesis.discrete, r.config.computation_delay, 500);
  ASSERT_EQ(errors.size(), 500u);
  EXPECT_DOUBLE_EQ(errors.front(), 1.0);  // the step, before the loop reacts
  // A stable loop with integral-like action drives the error towards 0.
  EXPECT_LT(std::abs(errors.back()), 0.5);
  const fs::path dir = fs::temp_directory_path() /
                       ("kestrel_loop_replay_" + plant + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const LoopReplay replay =
      replay_loop_controller(r.synthesis.discrete, errors, dir, KESTREL_CXX_COMPILER);
  fs::remove_all(dir);
  EXPECT_TRUE(replay.passed()) << replay.message;
  EXPECT_EQ(replay.mismatches, 0);
  EXPECT_EQ(replay.steps, 500);
}

class LoopExample : public ::testing::TestWithParam<std::string> {};

// One test per plant: ctest runs each test in its own process, and the stages (W1 fit ~4 s)
// are computed once per process.
TEST_P(LoopExample, EveryStage) {
  const ExampleRun& r = run_example(GetParam());
  {
    SCOPED_TRACE("check_measurements");
    check_measurements(r, GetParam());
  }
  {
    SCOPED_TRACE("check_nominal");
    check_nominal(r, GetParam());
  }
  {
    SCOPED_TRACE("check_w1_overbounds_radius");
    check_w1_overbounds_radius(r, GetParam());
  }
  {
    SCOPED_TRACE("check_synthesis_meets_gamma");
    check_synthesis_meets_gamma(r, GetParam());
  }
  {
    SCOPED_TRACE("check_certificate");
    check_certificate(r, GetParam());
  }
  {
    SCOPED_TRACE("check_replay");
    check_replay(r, GetParam());
  }
}

INSTANTIATE_TEST_SUITE_P(Examples, LoopExample, ::testing::Values("voice-coil", "flex-gimbal"),
                         [](const auto& info) {
                           return info.param == "voice-coil" ? std::string("VoiceCoil")
                                                             : std::string("FlexGimbal");
                         });

// ---------------------------------------------------------------------------------------------
// A controller that is stable on the nominal but not on one measured run.
lti::StateSpace second_order(double f_hz, double zeta) {
  const double w = kTwoPi * f_hz;
  Vector num(1), den(3);
  num << w * w;
  den << 1.0, 2.0 * zeta * w, w * w;
  return lti::transfer_function(num, den);
}

TEST(LoopChecks, FragileControllerIsNotCertifiedByTheWindingCheck) {
  const lti::StateSpace nominal = second_order(100.0, 0.5);
  const lti::StateSpace shifted = second_order(80.0, 0.02);  // one run: a sharper, lower mode
  const double Ts = 1e-4;
  const Index delay = 1;
  const lti::StateSpace K = lti::StateSpace::gain(Matrix::Constant(1, 1, 3.0), Ts);
  // The premise, from closed loops assembled by hand: stable on the nominal, unstable on the
  // shifted run.
  ASSERT_LT(closed_loop_radius(nominal, K, delay), 1.0);
  ASSERT_GT(closed_loop_radius(shifted, K, delay), 1.0);

  LoopMeasurements measurements;
  measurements.frequencies = lti::log_frequency_grid(kTwoPi * 1.0, kTwoPi * 5000.0, 600);
  for (const auto* model : {&nominal, &shifted}) {
    const lti::FrequencyResponse response =
        lti::frequency_response(*model, measurements.frequencies);
    measurements.runs.emplace_back(response.frequencies(), response.response());
  }
  measurements.names = {"nominal-like", "shifted"};
  // A small W1: the nominal robust-stability test alone passes.
  const lti::StateSpace W1 = lti::StateSpace::gain(Matrix::Constant(1, 1, 1e-3));
  const LoopChecks checks = check_loop_controller(measurements, nominal, W1,
                                                  weights::UncertaintyForm::kAdditive, K, delay);
  EXPECT_TRUE(checks.sampled_stable);
  EXPECT_TRUE(checks.robust_ok);
  ASSERT_EQ(checks.runs.size(), 2u);
  EXPECT_TRUE(checks.runs[0].stable);
  EXPECT_FALSE(checks.runs[1].stable);
  EXPECT_NE(checks.runs[1].margins.winding.value_or(0), 0);
  EXPECT_FALSE(checks.runs_stable);
  EXPECT_FALSE(checks.certified());
}

// Runs that end before the loop's gain crossover cannot show the Nyquist curve whole: the
// winding check then refuses to call the run stable, though the loop is.
TEST(LoopChecks, RunsThatEndBeforeTheCrossoverDecideNothing) {
  const lti::StateSpace nominal = second_order(100.0, 0.5);
  const double Ts = 1e-4;
  const lti::StateSpace K = lti::StateSpace::gain(Matrix::Constant(1, 1, 3.0), Ts);
  ASSERT_LT(closed_loop_radius(nominal, K, 1), 1.0);
  LoopMeasurements measurements;
  // |L| = 3 |G| stays above 1 up to ~140 Hz: a grid ending at 50 Hz misses the crossover.
  measurements.frequencies = lti::log_frequency_grid(kTwoPi * 1.0, kTwoPi * 50.0, 200);
  const lti::FrequencyResponse response =
      lti::frequency_response(nominal, measurements.frequencies);
  measurements.runs.emplace_back(response.frequencies(), response.response());
  measurements.names = {"short"};
  const lti::StateSpace W1 = lti::StateSpace::gain(Matrix::Constant(1, 1, 1e-3));
  const LoopChecks checks = check_loop_controller(measurements, nominal, W1,
                                                  weights::UncertaintyForm::kAdditive, K, 1);
  ASSERT_EQ(checks.runs.size(), 1u);
  EXPECT_EQ(checks.runs[0].margins.winding.value_or(99), 0);
  EXPECT_FALSE(checks.runs[0].crossovers_on_grid);
  EXPECT_FALSE(checks.runs[0].stable);
  EXPECT_FALSE(checks.certified());
}

// ---------------------------------------------------------------------------------------------
// The configuration reader: each bad input one InvalidInput naming the field.
class LoopConfigTest : public ::testing::Test {
 protected:
  nlohmann::json good() const {
    const fs::path frf = fs::path(KESTREL_SOURCE_DIR) / "data" / "frf" / "voice-coil";
    return {{"recipe", "loop"},
            {"plant",
             {{"frf", {(frf / "run1.csv").string(), (frf / "run2.csv").string()}},
              {"nominal", (frf / "nominal.json").string()}}},
            {"performance", {{"crossover_hz", 30.0}}},
            {"effort", {{"gain", 0.01}}},
            {"controller", {{"sample_time", 5e-5}, {"computation_delay", 1}}}};
  }
  std::string error(const nlohmann::json& document) const {
    try {
      loop_config_from_json(document, "/");
    } catch (const InvalidInput& e) {
      return e.what();
    }
    return "";
  }
};

TEST_F(LoopConfigTest, DefaultsAndRoundTrip) {
  const LoopConfig config = loop_config_from_json(good(), "/");
  EXPECT_EQ(config.frf.size(), 2u);
  EXPECT_DOUBLE_EQ(config.dc_gain, 1000.0);
  EXPECT_DOUBLE_EQ(config.hf_gain, 0.5);
  EXPECT_EQ(config.form, weights::UncertaintyForm::kAdditive);
  EXPECT_EQ(config.computation_delay, 1);
  const LoopConfig again = loop_config_from_json(loop_config_to_json(config), "/");
  EXPECT_EQ(loop_config_to_json(again), loop_config_to_json(config));
}

TEST_F(LoopConfigTest, BadInputNamesTheField) {
  nlohmann::json doc = good();
  doc["performance"]["crossover"] = 30.0;
  EXPECT_NE(error(doc).find("performance.crossover: unknown field"), std::string::npos)
      << error(doc);
  doc = good();
  doc["plant"]["frf"][1] = "/no/such/run.csv";
  EXPECT_NE(error(doc).find("plant.frf[1]: cannot open '/no/such/run.csv'"), std::string::npos)
      << error(doc);
  doc = good();
  doc["controller"]["sample_time"] = 0.01;  // 100 Hz for a 30 Hz crossover
  EXPECT_NE(error(doc).find("controller.sample_time: expected a sampling rate of at least 10 x"),
            std::string::npos)
      << error(doc);
  doc = good();
  doc["controller"]["sample_time"] = -1e-4;
  EXPECT_NE(error(doc).find("controller.sample_time: expected a positive value, got -0.0001"),
            std::string::npos)
      << error(doc);
  doc = good();
  doc["effort"]["gain"] = -0.01;
  EXPECT_NE(error(doc).find("effort.gain: expected a positive value, got -0.01"), std::string::npos)
      << error(doc);
  doc = good();
  doc["uncertainty"] = {{"form", "multiplicative"}};
  doc.erase("effort");
  EXPECT_NE(error(doc).find("effort.gain: required with uncertainty.form multiplicative"),
            std::string::npos)
      << error(doc);
  doc = good();
  doc["uncertainty"] = {{"order", 6}, {"max_order", 5}};
  EXPECT_NE(error(doc).find("uncertainty.order: expected at most uncertainty.max_order = 5, got 6"),
            std::string::npos)
      << error(doc);
  doc["uncertainty"] = {{"order", 6}};  // a fixed order above the default search limit
  EXPECT_EQ(loop_config_from_json(doc, "/").uncertainty_max_order, 6);
  doc = good();
  doc["plant"].erase("frf");
  EXPECT_NE(error(doc).find("plant.frf: required"), std::string::npos) << error(doc);
  doc = good();
  doc["controller"]["computation_delay"] = 1.5;
  EXPECT_NE(error(doc).find("controller.computation_delay: expected an integer, got 1.5"),
            std::string::npos)
      << error(doc);
}

TEST(LoopConfigRecipe, RecipeKeyPicksTheMethod) {
  const fs::path dir = fs::temp_directory_path() / ("kestrel_recipe_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "a.yaml") << "recipe: loop\n";
  std::ofstream(dir / "b.json") << "{\"plant\": {}}\n";
  std::ofstream(dir / "c.yaml") << "recipe: triple\n";
  std::ofstream(dir / "d.json") << "{";  // malformed: the dualstage recipe's stage 1 reports it
  EXPECT_EQ(config_recipe(dir / "a.yaml"), Recipe::loop);
  EXPECT_EQ(config_recipe(dir / "b.json"), Recipe::dualstage);
  EXPECT_THROW(config_recipe(dir / "c.yaml"), InvalidInput);
  EXPECT_EQ(config_recipe(dir / "d.json"), Recipe::dualstage);
  EXPECT_EQ(config_recipe(example("voice-coil")), Recipe::loop);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace kestrel::design
