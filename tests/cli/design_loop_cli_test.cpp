// kestrel design with recipe: loop, run as a user would: the bundled voice-coil example end to
// end (summary keys, controller.json, controller source, the report's verdict banner); bad
// configurations (one line, exit 1, nothing written); a design that fails a check (WARNING
// lines, exit 2, nothing written; --allow-unverified keeps the files and exits 0).
#include <gtest/gtest.h>

#include "cli_fixture.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel {
namespace {

fs::path source(const std::string& relative) { return fs::path(KESTREL_SOURCE_DIR) / relative; }

// The voice-coil example with absolute paths, the given section contents and `extra` lines.
std::string voice_coil_config(
    const std::string& performance = "crossover_hz: 30",
    const std::string& uncertainty = "form: additive, max_order: 6",
    const std::string& controller = "sample_time: 5.0e-5, computation_delay: 1",
    const std::string& extra = "") {
  const std::string frf = source("data/frf/voice-coil").string();
  std::string runs;
  for (int r = 1; r <= 5; ++r)
    runs += (r > 1 ? ", " : "") + frf + "/run" + std::to_string(r) + ".csv";
  return "recipe: loop\nplant:\n  frf: [" + runs + "]\n  nominal: " + frf +
         "/nominal.json\nuncertainty: {" + uncertainty + "}\nperformance: {dc_gain: 1000, " +
         performance + ", hf_gain: 0.5}\neffort: {gain: 0.01}\ncontroller: {" + controller + "}\n" +
         extra;
}

// Entries of dir besides the fixture's captured stdout.txt and stderr.txt.
std::size_t entries(const fs::path& dir) {
  std::size_t n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    n += name != "stdout.txt" && name != "stderr.txt";
  }
  return n;
}

using DesignLoopCli = Cli;

TEST_F(DesignLoopCli, VoiceCoilExampleIsCertifiedAndWritesItsFiles) {
  const fs::path out = dir_ / "vc";
  const RunResult r = run("design --config " + source("data/loop/voice-coil.yaml").string() +
                          " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find("WARNING"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.rfind("certified: bandwidth", 0), 0u) << r.out;
  const nlohmann::json s = io::parse_json(io::read_file(out / "summary.json"));
  EXPECT_EQ(s["recipe"], "loop");
  EXPECT_TRUE(s["robust_stability"]["certified"].get<bool>());
  EXPECT_LT(s["robust_stability"]["peak"].get<double>(), 1.0);
  for (const char* key : {"gain_db", "phase_deg"}) {
    EXPECT_TRUE(s["margins"][key].is_number()) << key;
    EXPECT_TRUE(s["margins"]["disk"][key].is_number()) << key;
  }
  EXPECT_GT(s["bandwidth_hz"].get<double>(), 5.0);
  EXPECT_LT(s["controller"]["discrete_radius"].get<double>(), 1.0);
  EXPECT_TRUE(s["verification"]["replay_passed"].get<bool>());
  EXPECT_EQ(s["robust_stability"]["runs"].size(), 5u);
  // controller.json: the discrete controller e -> u at the configured sample time.
  const io::ModelFile controller = io::read_model(out / "controller.json");
  EXPECT_DOUBLE_EQ(controller.model.sample_time(), 5e-5);
  EXPECT_EQ(controller.model.num_inputs(), 1);
  EXPECT_EQ(controller.model.num_outputs(), 1);
  EXPECT_TRUE(fs::is_regular_file(out / "controller" / "loop_controller.hpp"));
  EXPECT_TRUE(fs::is_regular_file(out / "controller" / "loop_controller.cpp"));
  // The report opens with the verdict banner, and has no paper table.
  const std::string html = io::read_file(out / "report.html");
  const std::size_t banner = html.find("<div class=\"verdict pass\">");
  ASSERT_NE(banner, std::string::npos);
  EXPECT_LT(banner, html.find("<h1>"));
  EXPECT_EQ(html.find("against the paper"), std::string::npos);
  EXPECT_NE(html.find("id=\"plot-loop_radius\""), std::string::npos);
}

TEST_F(DesignLoopCli, BadConfigurationIsOneLineAndWritesNothing) {
  struct Case {
    std::string config, fragment;
  };
  const std::vector<Case> cases = {
      {voice_coil_config("crossover_hz: 30", "form: additive", "sample_time: 5.0e-5",
                         "colour: blue\n"),
       "colour: unknown field"},
      {voice_coil_config("crossover_hz: 30", "form: additive, max_ordr: 3"),
       "uncertainty.max_ordr: unknown field; did you mean \"max_order\"?"},
      {voice_coil_config("crossover_hz: 30", "form: additive", "sample_time: 0.01"),
       "controller.sample_time: expected a sampling rate of at least 10 x"},
      {voice_coil_config("crossover_hz: -30"),
       "performance.crossover_hz: expected a positive value, got -30"},
      {"recipe: loop\nplant: {frf: [no-such-run.csv]}\nperformance: {crossover_hz: 30}\n"
       "controller: {sample_time: 1.0e-4}\n",
       "plant.frf[0]: cannot open"},
  };
  for (const Case& c : cases) {
    const fs::path config = write("bad.yaml", c.config);
    const std::size_t before = entries(dir_);
    const RunResult r =
        run("design --config " + config.string() + " --out " + (dir_ / "out").string());
    expect_one_line_error(r, c.fragment);
    EXPECT_FALSE(fs::exists(dir_ / "out"));
    EXPECT_EQ(entries(dir_), before) << "a file appeared beside the output";
  }
}

TEST_F(DesignLoopCli, DualstageOptionsAreRefused) {
  const std::string config = source("data/loop/voice-coil.yaml").string();
  const std::string out = (dir_ / "out").string();
  expect_one_line_error(run("design --config " + config + " --out " + out + " --runs 5"),
                        "kestrel design: --runs: applies to recipe dualstage only");
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

// A 80 Hz crossover with a 4th-order W1: the synthesis cannot meet it, and the implemented
// controller's ||W1 K S|| is above 1, which the recipe reports instead of hiding.
TEST_F(DesignLoopCli, FailedCheckIsAWarningAndExitStatusTwo) {
  const fs::path config =
      write("fast.yaml", voice_coil_config("crossover_hz: 80", "form: additive, max_order: 4"));
  const fs::path out = dir_ / "out";
  RunResult r = run("design --config " + config.string() + " --out " + out.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("WARNING: robust stability: ||W1 K S|| = "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nothing written"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));

  r = run("design --config " + config.string() + " --out " + out.string() + " --allow-unverified");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("WARNING: robust stability"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.rfind("NOT certified", 0), 0u) << r.out;
  const nlohmann::json s = io::parse_json(io::read_file(out / "summary.json"));
  EXPECT_FALSE(s["robust_stability"]["certified"].get<bool>());
  EXPECT_GT(s["robust_stability"]["peak"].get<double>(), 1.0);
  EXPECT_NE(io::read_file(out / "report.html").find("<div class=\"verdict fail\">"),
            std::string::npos);
}

}  // namespace
}  // namespace kestrel
