// kestrel identify, run as a user would: FRF files in, a model file (with its delay) and a report
// out; the bundled synthetic MSL runs (known order and delay); bad input as one line, exit 1 and
// nothing written.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "cli_fixture.hpp"
#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "three_mode_plant.hpp"

namespace kestrel {
namespace {

using testing::three_modes;  // tests/support/three_mode_plant.hpp

// "freq_hz,re,im" of sys e^{-s tau} on count log-spaced points in [1, 1e4] rad/s, each point
// times (1 + scale) (a run-to-run gain difference).
std::string frf_csv(double tau, Index count = 400, double scale = 0.0) {
  const Vector w = lti::log_frequency_grid(1.0, 1e4, count);
  const lti::FrequencyResponse h = lti::frequency_response(three_modes(), w);
  std::string text = "freq_hz,re,im\n";
  char line[128];
  for (Index k = 0; k < w.size(); ++k) {
    const Complex z = h.at(k)(0, 0) * std::polar(1.0 + scale, -w(k) * tau);
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g\n", w(k) / (2 * std::numbers::pi), z.real(),
                  z.imag());
    text += line;
  }
  return text;
}

class IdentifyCli : public Cli {};

TEST_F(IdentifyCli, TwoRunsWithDelayGiveTheModelTheDelayAndTheReport) {
  const double tau = 1.5e-4;
  const fs::path a = write("a.csv", frf_csv(tau, 400, 0.01));
  const fs::path b = write("b.csv", frf_csv(tau, 400, -0.01));
  const RunResult r = run("identify --frf " + a.string() + " --frf " + b.string() +
                          " --order 6 --delay auto --out " + (dir_ / "G.json").string() +
                          " --report " + (dir_ / "fit.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const nlohmann::json model = io::parse_json(io::read_file(dir_ / "G.json"));
  EXPECT_NEAR(model["delay_s"].get<double>(), tau, 0.01 * tau);
  const io::ModelFile file = io::read_model(dir_ / "G.json");  // the delay key does not disturb it
  ASSERT_EQ(file.model.num_states(), 6);
  EXPECT_TRUE(lti::is_stable(file.model));
  // The mean of the runs (gains 1.01 and 0.99) is the plant itself.
  const Vector w = lti::log_frequency_grid(1.0, 1e4, 50);
  const lti::FrequencyResponse g = lti::frequency_response(file.model, w);
  const lti::FrequencyResponse t = lti::frequency_response(three_modes(), w);
  for (Index k = 0; k < w.size(); ++k)
    EXPECT_LT(std::abs(g.at(k)(0, 0) / t.at(k)(0, 0) - 1.0), 1e-4) << k;

  const nlohmann::json report = io::parse_json(io::read_file(dir_ / "fit.json"));
  EXPECT_EQ(report["order"], 6);
  EXPECT_EQ(report["centre"], "mean of 2 runs");
  EXPECT_EQ(report["delay"]["mode"], "auto");
  EXPECT_EQ(report["delay"]["in_model"], false);
  EXPECT_EQ(report["stable"], true);
  ASSERT_EQ(report["runs"].size(), 2u);
  // Each run is 1 % off the mean: relative to the run, |0.01 H| / |1.01 H| and |0.01 H| / |0.99 H|.
  EXPECT_NEAR(report["runs"][0]["rms_relative_error"].get<double>(), 0.01 / 1.01, 1e-5);
  EXPECT_NEAR(report["runs"][1]["rms_relative_error"].get<double>(), 0.01 / 0.99, 1e-5);
  ASSERT_EQ(report["poles"].size(), 3u);
  EXPECT_NEAR(report["poles"][1]["frequency_hz"].get<double>(), 100 / (2 * std::numbers::pi), 1e-3);
  EXPECT_NEAR(report["poles"][1]["damping"].get<double>(), 0.01, 1e-4);
  ASSERT_EQ(report["order_table"].size(), 1u);
  EXPECT_EQ(report["files"].size(), 2u);
  EXPECT_FALSE(report["fit"]["bands"].empty());
}

TEST_F(IdentifyCli, BundledMslRunsGiveTheirOrderPolesAndDelay) {
  // data/frf/README.md: 888.2/(s^2 + 1319.47 s + 888264) P(s; 700 Hz, 900 Hz, zeta 0.05)
  // / (s/(2 pi 2000) + 1) e^{-0.3 ms s}: five poles (150 Hz zeta 0.7, 900 Hz, 2000 Hz real).
  std::string files;
  for (int i = 1; i <= 4; ++i)
    files += " --frf " + (fs::path(KESTREL_SOURCE_DIR) / "data" / "frf" /
                          ("msl_run" + std::to_string(i) + ".csv"))
                             .string();
  const RunResult r = run("identify" + files + " --order auto --max-order 7 --delay auto --out " +
                          (dir_ / "G.json").string() + " --report " + (dir_ / "fit.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json report = io::parse_json(io::read_file(dir_ / "fit.json"));
  EXPECT_EQ(report["order"], 5) << report["message"];
  ASSERT_EQ(report["poles"].size(), 3u);
  EXPECT_NEAR(report["poles"][0]["frequency_hz"].get<double>(), 150.0, 1.5);
  EXPECT_NEAR(report["poles"][0]["damping"].get<double>(), 0.70, 0.01);
  EXPECT_NEAR(report["poles"][1]["frequency_hz"].get<double>(), 900.0, 9.0);
  EXPECT_NEAR(report["poles"][1]["damping"].get<double>(), 0.05, 0.005);
  EXPECT_NEAR(report["poles"][2]["frequency_hz"].get<double>(), 2000.0, 40.0);
  // The noise (coherence-derived, largest at high frequency) leaves the delay to about 10 %.
  EXPECT_NEAR(report["delay"]["seconds"].get<double>(), 3e-4, 3e-5);
  // The error is the noise's: close to the floor estimated from the spread of the four runs.
  const double floor = report["noise_floor"].get<double>();
  EXPECT_GT(floor, 0.0);
  EXPECT_LT(report["fit"]["rms_relative_error"].get<double>(), 1.1 * floor);
  EXPECT_GT(report["fit"]["rms_relative_error"].get<double>(), 0.7 * floor);
}

TEST_F(IdentifyCli, BadInputIsOneLineAndWritesNothing) {
  const fs::path small = write("small.csv", frf_csv(0.0, 10));
  const std::string out = (dir_ / "G.json").string(), report = (dir_ / "fit.json").string();
  write("G.json", "keep");
  const std::string outputs = " --out " + out + " --report " + report;
  const auto expect_untouched = [&] {
    EXPECT_EQ(io::read_file(out), "keep");
    EXPECT_FALSE(fs::exists(report));
  };
  expect_one_line_error(run("identify --frf " + small.string() + " --order 12" + outputs),
                        "order: 12 needs 26 unknowns, the data give 20 real equations (10 "
                        "frequencies)");
  expect_untouched();
  expect_one_line_error(run("identify --frf " + small.string() + " --order -3" + outputs),
                        "--order: expected a positive integer or auto, got -3");
  expect_one_line_error(run("identify --frf " + small.string() + " --order six" + outputs),
                        "--order: expected a positive integer or auto, got 'six'");
  expect_one_line_error(run("identify --frf " + small.string() + " --delay -1e-3" + outputs),
                        "--delay: expected auto or a delay >= 0 in seconds, got '-1e-3'");
  expect_one_line_error(run("identify --frf " + small.string() + " --centre 1" + outputs),
                        "--centre: expected a run index in [0, 0] (1 runs read), got 1");
  const fs::path nan = write("nan.csv", "freq_hz,re,im\n1,1,0\n2,nan,0\n3,1,1\n");
  expect_one_line_error(run("identify --frf " + nan.string() + outputs), "nan.csv:3");
  const fs::path single = write("single.csv", "freq_hz,re,im\n1,1,0.5\n");
  expect_one_line_error(run("identify --frf " + single.string() + outputs),
                        "order: 1 needs 4 unknowns, the data give 2 real equations (1 "
                        "frequencies)");
  expect_untouched();
}

}  // namespace
}  // namespace kestrel
