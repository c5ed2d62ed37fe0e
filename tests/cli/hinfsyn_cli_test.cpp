// kestrel hinfsyn, run as a user would: closed-form optima, the controller read back and
// verified independently, exit status 2 with the result written when an assumption fails,
// exit status 1 with one line and no file on bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "cli_fixture.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/hinf_norm.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "test_support.hpp"

namespace kestrel {
namespace {

namespace fs = std::filesystem;

using CliRun = RunResult;

class HinfsynCli : public Cli {
 protected:
  std::string write(const std::string& name, const std::string& text) {
    return Cli::write(name, text).string();
  }
};

// x' = a x + w1 + u, z = [x; u], y = x + w2 (inputs [w1 w2 u], outputs [z1 z2 y]): both AREs
// are 2 a P - (1 - gamma^-2) P^2 + 1 = 0 and gamma_opt = a + sqrt(a^2 + 2) (derivation in
// tests/lib/hinf_output_feedback_test.cpp). a = 1: 1 + sqrt(3).
const char* kFirstOrderPlant = R"({"A": [[1]], "B": [[1, 0, 1]], "C": [[1], [0], [1]],
  "D": [[0, 0, 0], [0, 0, 1], [0, 1, 0]], "Ts": 0, "ncon": 1, "nmeas": 1})";

// The controller in the result closes a stable loop with ||T_zw|| <= gamma (1 + 1e-6).
void expect_verified(const nlohmann::json& result, const lti::StateSpace& plant, Index nmeas,
                     Index ncon) {
  const io::ModelFile controller = io::model_from_json(result["controller"]);
  const lti::StateSpace loop = lti::lft_lower(plant, controller.model, nmeas, ncon);
  EXPECT_TRUE(lti::is_stable(loop));
  const double norm = lti::hinf_norm(loop).norm;
  EXPECT_LE(norm, result["gamma"].get<double>() * (1.0 + 1e-6));
  EXPECT_NEAR(norm / result["closed_loop_hinf"].get<double>(), 1.0, 1e-8);
  EXPECT_LT(result["closed_loop_max_real_pole"].get<double>(), 0.0);
}

TEST_F(HinfsynCli, FirstOrderPlantReachesTheClosedFormOptimum) {
  const std::string in = write("plant.json", kFirstOrderPlant);
  const std::string out = (dir_ / "result.json").string();
  const CliRun r = run("hinfsyn --in " + in + " --suboptimal 0.01 --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  const nlohmann::json result = io::parse_json(io::read_file(out));
  EXPECT_EQ(result["status"], "ok");
  EXPECT_NEAR(result["gamma_opt"].get<double>() / (1.0 + std::sqrt(3.0)), 1.0, 1.5e-6);
  EXPECT_NEAR(result["gamma"].get<double>() / result["gamma_opt"].get<double>(), 1.01, 1e-12);
  for (const auto& check : result["assumptions"]) EXPECT_TRUE(check["holds"].get<bool>());
  EXPECT_EQ(result["assumptions"].size(), 6u);
  ASSERT_GT(result["log"].size(), 5u);
  for (const auto& t : result["log"]) {
    EXPECT_TRUE(t.contains("gamma") && t.contains("feasible") && t.contains("failed_test"));
    EXPECT_EQ(t["feasible"].get<bool>(), t["failed_test"].get<std::string>().empty());
  }
  expect_verified(result, io::model_from_json(io::parse_json(kFirstOrderPlant)).model, 1, 1);
}

TEST_F(HinfsynCli, VerboseLogsEveryGammaOnStderrAndTheJsonOnStdout) {
  const std::string in = write("plant.json", kFirstOrderPlant);
  const CliRun r = run("hinfsyn --in " + in + " --rel-tol 1e-3 --verbose");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json result = io::parse_json(r.out);
  // One line per gamma, then the summary.
  EXPECT_EQ(static_cast<std::size_t>(std::count(r.err.begin(), r.err.end(), '\n')),
            result["log"].size() + 1)
      << r.err;
  EXPECT_NE(r.err.find("[spectral_radius]"), std::string::npos) << r.err;
  EXPECT_NEAR(result["gamma_opt"].get<double>() / (1.0 + std::sqrt(3.0)), 1.0, 1.1e-3);
}

TEST_F(HinfsynCli, StateFeedbackOnTheDisturbanceFeedforwardPlant) {
  // x' = -2 x + 1.5 w + 0.7 u, z = [3 x; 0.4 u]: gamma_opt = b1 c d / sqrt(a^2 d^2 + b2^2 c^2).
  const std::string in = write("sf.json", R"({"A": [[-2]], "B": [[1.5, 0.7]],
    "C": [[3], [0], [1]], "D": [[0, 0], [0, 0.4], [1, 0]], "ncon": 1, "nmeas": 1})");
  const std::string out = (dir_ / "sf_result.json").string();
  const double exact = 1.5 * 3.0 * 0.4 / std::sqrt(4.0 * 0.16 + 0.49 * 9.0);
  for (const std::string mode : {"--state-feedback", ""}) {
    const CliRun r = run("hinfsyn --in " + in + " " + mode + " --out " + out);
    ASSERT_EQ(r.exit_code, 0) << mode << ": " << r.err;
    const nlohmann::json result = io::parse_json(io::read_file(out));
    EXPECT_NEAR(result["gamma_opt"].get<double>() / exact, 1.0, 3e-6) << mode;
    EXPECT_EQ(result["mode"], mode.empty() ? "output_feedback" : "state_feedback");
  }
}

TEST_F(HinfsynCli, CompleibAc4MatchesTheVerifiedOptimum) {
  KESTREL_REQUIRE_SHARED(path, "compleib/json/AC4.json");
  const std::string out = (dir_ / "ac4.json").string();
  const CliRun r =
      run("hinfsyn --in " + path.string() + " --rel-tol 1e-7 --suboptimal 0.001 --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json result = io::parse_json(io::read_file(out));
  EXPECT_NEAR(result["gamma_opt"].get<double>() / 0.557291, 1.0, 2e-6);
  const io::ModelFile plant = io::read_model(path);
  expect_verified(result, plant.model, plant.partition->nmeas, plant.partition->ncon);
}

TEST_F(HinfsynCli, FailedAssumptionExitsTwoWithTheResultWritten) {
  // D12 = 0: the control is not penalized.
  const std::string in = write("singular.json", R"({"A": [[1]], "B": [[1, 0, 1]],
    "C": [[1], [0], [1]], "D": [[0, 0, 0], [0, 0, 0], [0, 1, 0]], "ncon": 1, "nmeas": 1})");
  const std::string out = (dir_ / "result.json").string();
  const CliRun r = run("hinfsyn --in " + in + " --out " + out);
  expect_one_line(r, 2,
                  "kestrel hinfsyn: assumption_failed: assumption failed: D12 full column rank");
  ASSERT_TRUE(fs::exists(out));
  const nlohmann::json result = io::parse_json(io::read_file(out));
  EXPECT_EQ(result["status"], "assumption_failed");
  EXPECT_TRUE(result["controller"].is_null());
  EXPECT_TRUE(result["log"].empty());
  // Regularized on request it is solved, with the eps reported.
  const CliRun fixed = run("hinfsyn --in " + in + " --regularize 1e-3 --out " + out);
  ASSERT_EQ(fixed.exit_code, 0) << fixed.err;
  const nlohmann::json regularized = io::parse_json(io::read_file(out));
  EXPECT_EQ(regularized["regularization"].get<double>(), 1e-3);
  EXPECT_NE(regularized["message"].get<std::string>().find("upper bound"), std::string::npos);
}

TEST_F(HinfsynCli, BadInputExitsOneWithOneLineAndNoFile) {
  const std::string out = (dir_ / "never.json").string();
  const std::string unpartitioned =
      write("g.json", R"({"A": [[-1]], "B": [[1]], "C": [[1]], "D": [[0]]})");
  expect_one_line(run("hinfsyn --in " + unpartitioned + " --out " + out), 1,
                  "--ncon, --nmeas: the model has no ncon/nmeas partition");
  const std::string in = write("plant.json", kFirstOrderPlant);
  expect_one_line(run("hinfsyn --in " + in + " --ncon 3 --nmeas 1 --out " + out), 1,
                  "ncon: expected 1..2 controls (the plant has 3 inputs), got 3");
  expect_one_line(run("hinfsyn --in " + in + " --ncon 1 --out " + out), 1, "give both or neither");
  expect_one_line(run("hinfsyn --in " + in + " --regularize tiny --out " + out), 1,
                  "--regularize: expected \"auto\" or an eps > 0, got \"tiny\"");
  const CliRun tol = run("hinfsyn --in " + in + " --rel-tol 0 --out " + out);
  EXPECT_NE(tol.exit_code, 0);
  EXPECT_NE(tol.err.find("--rel-tol"), std::string::npos) << tol.err;
  expect_one_line(run("hinfsyn --in " + (dir_ / "absent.json").string() + " --out " + out), 1,
                  "absent.json");
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(HinfsynCli, BenchRunsTheChosenCompleibPlants) {
  KESTREL_REQUIRE_SHARED(data, "compleib/json");
  const std::string json = (dir_ / "rows.json").string();
  const CliRun r = run("bench hinfsyn --suite compleib --data " + data.string() +
                       " --plants AC4,REA4 --json " + json);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("AC4"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("assumption_failed"), std::string::npos) << r.out;
  const nlohmann::json rows = io::parse_json(io::read_file(json))["rows"];
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0]["plant"], "AC4");
  EXPECT_EQ(rows[0]["status"], "ok");
  EXPECT_NEAR(rows[0]["gamma_opt"].get<double>() / 0.557291, 1.0, 2e-6);
  EXPECT_EQ(rows[1]["status"], "assumption_failed");
  EXPECT_NE(rows[1]["message"].get<std::string>().find("(A, B2) stabilizable"), std::string::npos);
  expect_one_line(run("bench hinfsyn --suite nosuch --data " + data.string()), 1, "--suite");
  expect_one_line(run("bench hinfsyn --data " + data.string() + " --plants XX9"), 1,
                  "--plants: no plant XX9");
}

}  // namespace
}  // namespace kestrel
