// kestrel margins: the JSON keys, the FRF path on the model's own response, discrete controllers,
// and bad input (one line, exit 1, nothing written).
#include <cmath>
#include <complex>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "cli_fixture.hpp"

namespace kestrel {
namespace {

// G = 2 / (s (s+1) (s+2)) in controllable form.
constexpr const char* kPlant =
    R"({"A": [[0, 1, 0], [0, 0, 1], [0, -2, -3]], "B": [[0], [0], [2]], "C": [[1, 0, 0]],
        "D": [[0]]})";
constexpr const char* kUnitGain = R"({"A": [], "B": [], "C": [], "D": [[1]]})";

double gain_margin_hz() { return std::sqrt(2.0) / (2.0 * std::numbers::pi); }

class MarginsCli : public Cli {
 protected:
  nlohmann::json read_json(const std::string& name) {
    return nlohmann::json::parse(io::read_file(dir_ / name));
  }
  // The plant's own response as a measured run: freq_hz,re,im on a log grid.
  fs::path write_plant_frf(const std::string& name, int points) {
    std::ostringstream csv;
    csv.precision(17);
    csv << "freq_hz,re,im\n";
    for (int k = 0; k < points; ++k) {
      const double f = 1e-3 * std::pow(1e5, static_cast<double>(k) / (points - 1));
      const std::complex<double> s(0.0, 2.0 * std::numbers::pi * f);
      const std::complex<double> g = 2.0 / (s * (s + 1.0) * (s + 2.0));
      csv << f << "," << g.real() << "," << g.imag() << "\n";
    }
    return write(name, csv.str());
  }
};

TEST_F(MarginsCli, ModelMarginsAndKeys) {
  write("G.json", kPlant);
  write("K.json", kUnitGain);
  const RunResult r = run("margins --plant " + (dir_ / "G.json").string() + " --controller " +
                          (dir_ / "K.json").string() + " --out " + (dir_ / "m.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json m = read_json("m.json");
  EXPECT_EQ(m["closed_loop_stable"], true);
  EXPECT_NEAR(m["gain_margin_db"].get<double>(), 20.0 * std::log10(3.0), 1e-9);
  EXPECT_NEAR(m["gain_margin_hz"].get<double>(), gain_margin_hz(), 1e-11);
  EXPECT_TRUE(m["phase_margin_deg"].is_number());
  EXPECT_TRUE(m["phase_margin_hz"].is_number());
  for (const char* key : {"alpha", "gain_db", "phase_deg", "hz"}) {
    EXPECT_TRUE(m["disk"][key].is_number()) << key;
  }
  EXPECT_EQ(m["gain_crossovers"].size(), 1u);
  EXPECT_EQ(m["phase_crossovers"].size(), 1u);
  EXPECT_EQ(m["loops"].size(), 1u);
  EXPECT_EQ(m["loops"][0]["search"]["agree"], true);
  EXPECT_TRUE(m["runs"].empty());
}

TEST_F(MarginsCli, InfiniteMarginsAreTheInfString) {
  // L = 4/s: no phase crossover (GM inf), disk alpha 2 (disk gain margin inf).
  write("G.json", R"({"A": [[0]], "B": [[1]], "C": [[4]], "D": [[0]]})");
  write("K.json", kUnitGain);
  const RunResult r = run("margins --plant " + (dir_ / "G.json").string() + " --controller " +
                          (dir_ / "K.json").string() + " --out " + (dir_ / "m.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json m = read_json("m.json");
  EXPECT_EQ(m["gain_margin_db"], "inf");
  EXPECT_EQ(m["gain_margin_hz"], "nan");
  EXPECT_EQ(m["disk"]["gain_db"], "inf");
  EXPECT_NEAR(m["disk"]["phase_deg"].get<double>(), 90.0, 1e-9);
  EXPECT_NEAR(m["phase_margin_deg"].get<double>(), 90.0, 1e-9);
}

TEST_F(MarginsCli, FrfRunsReproduceTheModel) {
  write("G.json", kPlant);
  write("K.json", kUnitGain);
  write_plant_frf("run1.csv", 20001);
  write_plant_frf("run2.csv", 20001);
  const RunResult r =
      run("margins --plant " + (dir_ / "G.json").string() + " --controller " +
          (dir_ / "K.json").string() + " --frf " + (dir_ / "run1.csv").string() + " --frf " +
          (dir_ / "run2.csv").string() + " --out " + (dir_ / "m.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json m = read_json("m.json");
  ASSERT_EQ(m["runs"].size(), 2u);
  EXPECT_EQ(m["runs"][0]["file"], "run1.csv");
  EXPECT_EQ(m["runs"][1]["file"], "run2.csv");
  for (const auto& run : m["runs"]) {
    EXPECT_EQ(run["closed_loop_stable"], true);
    EXPECT_EQ(run["winding"], 0);
    EXPECT_NEAR(run["gain_margin_db"].get<double>(), m["gain_margin_db"].get<double>(), 1e-5);
    EXPECT_NEAR(run["gain_margin_hz"].get<double>(), m["gain_margin_hz"].get<double>(), 1e-7);
    EXPECT_NEAR(run["phase_margin_deg"].get<double>(), m["phase_margin_deg"].get<double>(), 1e-4);
    EXPECT_NEAR(run["disk"]["alpha"].get<double>(), m["disk"]["alpha"].get<double>(), 1e-6);
    EXPECT_NEAR(run["resolution_decades"].get<double>(), 5.0 / 20000.0, 1e-9);
  }
}

TEST_F(MarginsCli, DiscreteControllerWithDelay) {
  write("G.json", R"({"A": [[0]], "B": [[1]], "C": [[1]], "D": [[0]]})");  // 1/s
  write("K.json", R"({"A": [], "B": [], "C": [], "D": [[100]], "Ts": 0.001})");
  const RunResult r =
      run("margins --plant " + (dir_ / "G.json").string() + " --controller " +
          (dir_ / "K.json").string() + " --ts 0.001 --delay 1 --out " + (dir_ / "m.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json m = read_json("m.json");
  // L = 0.1 z^-1 / (z - 1): PM = 90 - 1.5 theta_c deg with theta_c = 2 asin(0.05).
  const double theta_c = 2.0 * std::asin(0.05);
  EXPECT_NEAR(m["phase_margin_deg"].get<double>(), 90.0 - 1.5 * theta_c * 180.0 / std::numbers::pi,
              1e-8);
  EXPECT_EQ(m["delay_samples"], 1);
  EXPECT_EQ(m["sample_time"], 0.001);
}

TEST_F(MarginsCli, BadInputIsOneLine) {
  write("G.json", kPlant);
  write("K.json", kUnitGain);
  write("K2.json", R"({"A": [], "B": [], "C": [], "D": [[1, 1]]})");
  write("Kd.json", R"({"A": [], "B": [], "C": [], "D": [[1]], "Ts": 0.001})");
  write("bad.csv", "freq_hz,re,im\n1,nan,0\n2,1,0\n");
  const std::string g = " --plant " + (dir_ / "G.json").string();
  const std::string out = " --out " + (dir_ / "m.json").string();
  expect_one_line_error(run("margins" + g + " --controller " + (dir_ / "K2.json").string() + out),
                        "--controller");
  expect_one_line_error(
      run("margins" + g + " --controller " + (dir_ / "K.json").string() + " --ts 0.001" + out),
      "continuous");
  expect_one_line_error(
      run("margins" + g + " --controller " + (dir_ / "Kd.json").string() + " --ts 0.002" + out),
      "--ts");
  expect_one_line_error(
      run("margins" + g + " --controller " + (dir_ / "Kd.json").string() + " --ts nan" + out),
      "--ts");
  expect_one_line_error(
      run("margins" + g + " --controller " + (dir_ / "K.json").string() + " --delay 2" + out),
      "--delay");
  expect_one_line_error(
      run("margins" + g + " --controller " + (dir_ / "missing.json").string() + out),
      "missing.json");
  expect_one_line_error(run("margins" + g + " --controller " + (dir_ / "K.json").string() +
                            " --frf " + (dir_ / "bad.csv").string() + out),
                        "bad.csv");
  EXPECT_FALSE(fs::exists(dir_ / "m.json"));
}

}  // namespace
}  // namespace kestrel
