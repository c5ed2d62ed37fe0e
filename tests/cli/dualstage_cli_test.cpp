// kestrel dualstage simulate / montecarlo, run as a user would: the section 7 design (biquad
// weights, rho 8 and 22) written by `dualstage design`, then scenarios and a small Monte-Carlo;
// bad arguments give one line on stderr, exit status 1 and no output.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "cli_fixture.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/csv_table.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel {
namespace {

namespace fs = std::filesystem;

using CliRun = RunResult;

class DualstageCli : public Cli {
 protected:
  // The section 7 design, written by `kestrel dualstage design`.
  std::string design() {
    const fs::path config = dir_ / "section7.json";
    std::ofstream(config)
        << R"({"weights": {"source": "biquad", "rho_gimbal": 8, "rho_lens": 22}})";
    const CliRun r = run("dualstage design --config " + config.string() + " --out " +
                         (dir_ / "design").string());
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return (dir_ / "design" / "design.json").string();
  }
};

TEST_F(DualstageCli, SimulateWritesSeriesAndMetrics) {
  const std::string design_path = design();
  const fs::path out = dir_ / "sim";
  const CliRun r = run("dualstage simulate --case 2 --duration 1.5 --design " + design_path +
                       " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto metrics = io::parse_json(io::read_file(out / "metrics.json"));
  EXPECT_EQ(metrics["format"], "kestrel-dualstage-metrics");
  const double ah = metrics["cases"]["case2"]["adaptive"]["max_error_deg"].get<double>();
  const double lin = metrics["cases"]["case2"]["nominal_linear"]["max_error_deg"].get<double>();
  const double raw = metrics["cases"]["case2"]["none"]["max_error_deg"].get<double>();
  EXPECT_GT(ah, 0.0);
  EXPECT_LT(ah, 0.5 * lin);
  EXPECT_LT(lin, raw);
  for (const char* name : {"case2_adaptive.csv", "case2_nominal_linear.csv", "case2_none.csv"}) {
    const io::CsvTable table = io::read_csv_table(out / name);
    EXPECT_EQ(table.values.rows(), 1500) << name;  // 1 ms rows over 1.5 s
    const Index e = table.column("e");
    EXPECT_NEAR(table.values(1499, table.column("t")), 1.499, 1e-12);
    EXPECT_LT(std::abs(table.values(1499, e)), 1e-3);
  }
}

TEST_F(DualstageCli, MonteCarloWritesTheSummary) {
  const std::string design_path = design();
  const fs::path out = dir_ / "mc";
  const CliRun r = run("dualstage montecarlo --runs 3 --seed 5 --threads 2 --duration 1 --design " +
                       design_path + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("montecarlo: 3/3"), std::string::npos) << r.err;  // progress
  const auto summary = io::parse_json(io::read_file(out / "montecarlo.json"));
  EXPECT_EQ(summary["runs"], 3);
  const std::string rows = io::read_file(out / "runs.jsonl");  // one row per draw
  EXPECT_EQ(std::count(rows.begin(), rows.end(), '\n'), 3) << rows;
  EXPECT_LE(summary["max_error_deg"]["p50"].get<double>(),
            summary["max_error_deg"]["max"].get<double>());
  // --bound narrows a range: recorded in the summary's options and honoured by every row.
  const fs::path narrow = dir_ / "mc_narrow";
  const CliRun b =
      run("dualstage montecarlo --runs 2 --duration 0.6 --threads 1 --bound "
          "lens_frequency=1:1 --bound inertia=0.9:1.0 --design " +
          design_path + " --out " + narrow.string());
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const std::string narrow_text = io::read_file(narrow / "montecarlo.json");
  EXPECT_NE(narrow_text.find("lens_frequency"), std::string::npos);
  std::istringstream narrow_rows(io::read_file(narrow / "runs.jsonl"));
  int rows_seen = 0;
  for (std::string line; std::getline(narrow_rows, line); ++rows_seen) {
    const auto row = io::parse_json(line);
    EXPECT_EQ(row["parameters"]["lens_frequency"].get<double>(), 1.0) << line;
    EXPECT_LE(row["parameters"]["inertia"].get<double>(), 1.0) << line;
  }
  EXPECT_EQ(rows_seen, 2);
  expect_one_line_error(
      run("dualstage montecarlo --runs 2 --bound lens_frequency=1.1:0.9 --design " + design_path +
          " --out " + (dir_ / "never_mc").string()),
      "bounds.lens_frequency: inverted range");
  EXPECT_FALSE(fs::exists(dir_ / "never_mc"));
}

// --sensors: the measurement channel from a file of `sensors` keys (or a whole design
// configuration), `default` for the realistic defaults; without it the exact state.
TEST_F(DualstageCli, SensorsOptionSimulatesTheMeasurementChannel) {
  const std::string design_path = design();
  auto case2_ah = [&](const std::string& sensors, const std::string& name) {
    const fs::path out = dir_ / name;
    const CliRun r =
        run("dualstage simulate --case 2 --compensation adaptive --duration 0.8 "
            "--design " +
            design_path + " --out " + out.string() + sensors);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const auto metrics = io::parse_json(io::read_file(out / "metrics.json"));
    return std::pair{metrics["cases"]["case2"]["adaptive"]["max_error_deg"].get<double>(),
                     metrics["sensors"]};
  };
  const auto [ideal, ideal_settings] = case2_ah("", "ideal");
  const auto [sensed, sensed_settings] = case2_ah(" --sensors default", "sensed");
  const fs::path coarse = dir_ / "coarse.json";
  std::ofstream(coarse) << R"({"sensors": {"encoder_bits": 14}})";
  const auto [coarse_error, coarse_settings] = case2_ah(" --sensors " + coarse.string(), "coarse");
  EXPECT_TRUE(ideal_settings["ideal"].get<bool>());
  EXPECT_FALSE(sensed_settings["ideal"].get<bool>());
  EXPECT_EQ(coarse_settings["encoder_bits"], 14);
  EXPECT_GT(sensed, ideal);
  EXPECT_GT(coarse_error, sensed);  // 64 times the encoder step

  const fs::path bad = dir_ / "bad_sensors.json";
  std::ofstream(bad) << R"({"gyro_bandwidth_hz": 9000})";
  expect_one_line_error(run("dualstage simulate --case 2 --design " + design_path + " --out " +
                            (dir_ / "never").string() + " --sensors " + bad.string()),
                        "sensors.gyro_bandwidth_hz: expected in (0, 5000]");
  EXPECT_FALSE(fs::exists(dir_ / "never"));
}

TEST_F(DualstageCli, BadArgumentsGiveOneLineAndNoOutput) {
  const fs::path out = dir_ / "never";
  const std::string missing = (dir_ / "missing.json").string();
  expect_one_line_error(
      run("dualstage simulate --case 4 --design " + missing + " --out " + out.string()),
      "--case: expected 1, 2, 3, experiment or all, got '4'");
  expect_one_line_error(run("dualstage simulate --case 1 --compensation pid --design " + missing +
                            " --out " + out.string()),
                        "--compensation: expected adaptive, nominal_linear, none or all");
  expect_one_line_error(
      run("dualstage simulate --case 1 --design " + missing + " --out " + out.string()), missing);
  expect_one_line_error(
      run("dualstage montecarlo --runs 3 --design " + missing + " --out " + out.string()), missing);
  const fs::path empty = dir_ / "empty_design.json";
  std::ofstream(empty) << "{}";
  expect_one_line_error(
      run("dualstage simulate --case 2 --design " + empty.string() + " --out " + out.string()),
      empty.string());
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace kestrel
