// kestrel weights fit, run as a user would: the --plot SVG (every curve drawn with its points,
// written only when gnuplot succeeded), the centre-of-cloud nominal and the report's diagnostics.
#include <gtest/gtest.h>

#include <gmock/gmock.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numbers>
#include <sstream>

#include "cli_fixture.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel {
namespace {

// The <g ...> element starting at `at`, up to its matching </g>.
std::string group_at(const std::string& text, std::size_t at) {
  int depth = 0;
  for (std::size_t k = at; k < text.size(); ++k) {
    if (text.compare(k, 3, "<g ") == 0 || text.compare(k, 3, "<g>") == 0) ++depth;
    if (text.compare(k, 4, "</g>") == 0 && --depth == 0) return text.substr(at, k + 4 - at);
  }
  return text.substr(at);
}

// Per gnuplot plot element (by its key text): coordinate pairs of its paths, the key sample's
// two included, and its point markers (<use>).
struct Curve {
  int points = 0, markers = 0;
};

std::map<std::string, Curve> curves(const std::string& svg) {
  std::map<std::string, Curve> out;
  const std::string marker = "<g id=\"gnuplot_plot_";
  for (std::size_t g = svg.find(marker); g != std::string::npos; g = svg.find(marker, g + 1)) {
    const std::string group = group_at(svg, g);
    // The key entry's text (gnuplot's noenhanced SVG puts the title there, not in <title>).
    const std::size_t t = group.find("<text>");
    const std::string title = group.substr(t + 6, group.find("</text>") - t - 6);
    Curve& c = out[title];
    for (std::size_t at = group.find(" d='"); at != std::string::npos;
         at = group.find(" d='", at + 1)) {
      const std::size_t end = group.find('\'', at + 4);
      c.points +=
          static_cast<int>(std::count(group.begin() + static_cast<std::ptrdiff_t>(at),
                                      group.begin() + static_cast<std::ptrdiff_t>(end), ','));
    }
    for (std::size_t at = group.find("<use"); at != std::string::npos;
         at = group.find("<use", at + 1))
      ++c.markers;
  }
  return out;
}

// The rows of a bundled freq_hz,re,im[,coherence] file (comment lines skipped).
struct FrfRows {
  std::vector<double> hz;
  std::vector<std::complex<double>> h;
};
FrfRows read_rows(const fs::path& path) {
  FrfRows rows;
  std::istringstream in(io::read_file(path));
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    double f = 0, re = 0, im = 0;
    EXPECT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf", &f, &re, &im), 3) << line;
    rows.hz.push_back(f);
    rows.h.emplace_back(re, im);
  }
  return rows;
}

class WeightsCli : public Cli {
 protected:
  std::string gimbal_runs(int count) const {
    std::string args;
    const fs::path data = fs::path(KESTREL_SOURCE_DIR) / "data" / "frf";
    for (int i = 1; i <= count; ++i)
      args += " --frf " + (data / ("gimbal_run" + std::to_string(i) + ".csv")).string();
    return args;
  }
};

TEST_F(WeightsCli, MissedTargetIsOneLineAndExitZero) {
  // No order up to 1 gets within 1 dB of the gimbal radius: exit 0, the weight written, the
  // report's status target_not_reached and one stderr line saying so.
  const fs::path report = dir_ / "fit.json", weight = dir_ / "w1.json";
  const RunResult r = run("weights fit" + gimbal_runs(2) + " --nominal " +
                          model_path("gimbal_nominal.json") +
                          " --max-order 1 --target-db 1 --optimizer nlopt --out " +
                          weight.string() + " --report " + report.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(weight));
  const auto fit = io::parse_json(io::read_file(report));
  EXPECT_EQ(fit["status"].get<std::string>(), "target_not_reached");
  const std::string line = "kestrel weights fit: target_not_reached: no order up to 1 reaches";
  const std::size_t at = r.err.find(line);
  ASSERT_NE(at, std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(line, at + 1), std::string::npos) << "printed twice: " << r.err;
}

TEST_F(WeightsCli, PlotDrawsEveryCurveWithItsPoints) {
  const fs::path plot = dir_ / "w1.svg", report = dir_ / "fit.json", weight = dir_ / "w1.json";
  const RunResult r =
      run("weights fit" + gimbal_runs(2) + " --nominal " + model_path("gimbal_nominal.json") +
          " --order 3 --optimizer nlopt --out " + weight.string() + " --report " + report.string() +
          " --plot " + plot.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string svg = io::read_file(plot);
  ASSERT_NE(svg.rfind("</svg>"), std::string::npos) << "not a whole SVG";
  EXPECT_EQ(svg.find_first_not_of(" \n", svg.rfind("</svg>") + 6), std::string::npos);
  const auto fit = io::parse_json(io::read_file(report));
  EXPECT_NE(svg.find("W1 of order 3"), std::string::npos);
  const std::map<std::string, Curve> c = curves(svg);
  ASSERT_EQ(c.size(), 4u) << svg.substr(0, 400);
  // 300 grid points (2 more for the key sample). The envelope's 2 x 299 corners lose those
  // where c_k = c_{k+1} (a repeated point), so at least one per interval remains; |W1| has 8
  // points per interval.
  EXPECT_EQ(c.at("r (radius at the grid points)").points, 300 + 2);
  EXPECT_GE(c.at("step envelope max(r_k, r_k+1)").points, 299 + 2);
  EXPECT_LE(c.at("step envelope max(r_k, r_k+1)").points, 2 * 299 + 2);
  EXPECT_EQ(c.at("|W1|").points, 8 * 299 + 1 + 2);
  EXPECT_EQ(c.at("tightest point").markers, 2);  // the point and its key sample
  EXPECT_TRUE(fit["certified"].get<bool>());
  // No scratch folder is left beside the plot.
  for (const auto& entry : fs::directory_iterator(dir_))
    EXPECT_EQ(entry.path().filename().string().find(".w1.svg.plot-"), std::string::npos)
        << entry.path();
}

TEST_F(WeightsCli, PlotFailureWritesNothing) {
  const fs::path weight = dir_ / "w1.json", report = dir_ / "fit.json";
  const std::string common =
      "weights fit" + gimbal_runs(1) + " --nominal " + model_path("gimbal_nominal.json") +
      " --order 1 --optimizer nlopt --out " + weight.string() + " --report " + report.string();
  // A plot into a missing folder fails before the report and the weight are written.
  expect_one_line_error(run(common + " --plot " + (dir_ / "missing" / "w1.svg").string()),
                        "missing");
  EXPECT_FALSE(fs::exists(weight));
  EXPECT_FALSE(fs::exists(report));
  // Without gnuplot on PATH the command stops before the fit.
  const char* path = std::getenv("PATH");
  const std::string saved = path != nullptr ? path : "";
  ::setenv("PATH", dir_.c_str(), 1);
  const RunResult r = run(common + " --plot " + (dir_ / "w1.svg").string());
  ::setenv("PATH", saved.c_str(), 1);
  expect_one_line_error(r, "--plot: gnuplot is not on PATH");
  EXPECT_FALSE(fs::exists(dir_ / "w1.svg"));
  EXPECT_FALSE(fs::exists(weight));
}

TEST_F(WeightsCli, CentreOfTheCloudIsTheNominalWhenAsked) {
  // Order 0: W1 is the constant max_k r_k (plus 1e-5 dB). The minimax centre minimizes the
  // radius at every frequency over all centres, the nominal model's response among them, so its
  // constant weight can only be smaller.
  const auto constant_weight = [&](const std::string& nominal, const std::string& name) {
    const fs::path report = dir_ / (name + ".report.json"), weight = dir_ / (name + ".json");
    const RunResult r = run("weights fit" + gimbal_runs(4) + " " + nominal + " --order 0 --out " +
                            weight.string() + " --report " + report.string());
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const auto fit = io::parse_json(io::read_file(report));
    EXPECT_TRUE(fit["certified"].get<bool>());
    return std::make_pair(io::read_model(weight).model.D()(0, 0), fit);
  };
  const auto [centre, centre_fit] = constant_weight("--centre minimax", "centre");
  const auto [nominal, nominal_fit] =
      constant_weight("--nominal " + model_path("gimbal_nominal.json"), "nominal");
  EXPECT_EQ(centre_fit["nominal"], "centre (minimax)");
  EXPECT_EQ(nominal_fit["nominal"], model_path("gimbal_nominal.json"));
  EXPECT_GT(centre, 0.0);
  EXPECT_LE(centre, nominal);
  expect_one_line_error(run("weights fit" + gimbal_runs(1) + " --order 1"),
                        "give --nominal MODEL.json or --centre minimax|mean");
  // CLI11's own validation is a usage error: exit status 1, on one line naming the option.
  expect_one_line(run("weights fit" + gimbal_runs(1) + " --centre median"), 1,
                  "--centre: median not in {minimax,mean}");
}

TEST_F(WeightsCli, ControllerGivesTheClosedLoopCostOfTheFit) {
  // K = 1 around G = 2/(s (s + 1.2)): a stable loop s^2 + 1.2 s + 2.
  const fs::path k = write("k.json", R"({"A": [], "B": [], "C": [], "D": [[1.0]]})");
  const fs::path report = dir_ / "fit.json";
  const std::string common = "weights fit" + gimbal_runs(2) + " --nominal " +
                             model_path("gimbal_nominal.json") +
                             " --order 2 --optimizer nlopt --out " + (dir_ / "w1.json").string() +
                             " --report " + report.string() + " --controller " + k.string();
  const RunResult r = run(common);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto loop = io::parse_json(io::read_file(report))["closed_loop"];
  EXPECT_EQ(loop["transfer"], "K S");
  EXPECT_TRUE(loop["stable"].get<bool>());
  // |W1| >= r on the grid, and the H-inf norm is >= any grid value.
  const double raw = loop["raw_radius_peak"].get<double>();
  EXPECT_GT(raw, 0.0);
  EXPECT_GE(loop["fit_grid_peak"].get<double>(), raw);
  EXPECT_GE(loop["fit_hinf"].get<double>(), loop["fit_grid_peak"].get<double>() * (1 - 1e-9));
  EXPECT_NEAR(loop["cost_db"].get<double>(), 20 * std::log10(loop["fit_hinf"].get<double>() / raw),
              1e-12);
  // u = K y with K = 1 is positive feedback around a double integrator: unstable, no norm.
  const RunResult p = run(common + " --positive-feedback");
  ASSERT_EQ(p.exit_code, 0) << p.err;
  const auto unstable = io::parse_json(io::read_file(report))["closed_loop"];
  EXPECT_FALSE(unstable["stable"].get<bool>());
  EXPECT_TRUE(unstable["fit_hinf"].is_null());
  EXPECT_NE(unstable["message"].get<std::string>().find("unstable"), std::string::npos);
  // The controller needs a nominal model (not the cloud's centre); a usage error, status 1.
  expect_one_line(
      run("weights fit" + gimbal_runs(1) + " --centre minimax --controller " + k.string()), 1,
      "--controller requires --nominal");
}

TEST_F(WeightsCli, RelativeDegreeGivesAStrictlyProperWeight) {
  const fs::path weight = dir_ / "w1.json";
  const RunResult r =
      run("weights fit" + gimbal_runs(1) + " --nominal " + model_path("gimbal_nominal.json") +
          " --order 2 --relative-degree 1 --optimizer nlopt --out " + weight.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto w1 = io::read_model(weight).model;
  EXPECT_EQ(w1.num_states(), 2);
  EXPECT_EQ(w1.D()(0, 0), 0.0);  // one zero fewer than poles: strictly proper
  expect_one_line_error(
      run("weights fit" + gimbal_runs(1) + " --nominal " + model_path("gimbal_nominal.json") +
          " --order 1 --relative-degree 2 --out " + weight.string() + "x"),
      "options.relative_degree: expected <= order = 1, got 2");
}

// Run 1 of the gimbal rewritten as an instrument would export it, with names nothing
// recognises: mapped by --freq-col ... it gives the fit of the original file.
TEST_F(WeightsCli, ExplicitCsvMappingGivesTheFitOfTheDefaultLayout) {
  const fs::path original = fs::path(KESTREL_SOURCE_DIR) / "data" / "frf" / "gimbal_run1.csv";
  const FrfRows rows = read_rows(original);
  std::string text = "x,y,z\n";
  char line[128];
  for (std::size_t k = 0; k < rows.hz.size(); ++k) {
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g\n", 2 * std::numbers::pi * rows.hz[k],
                  20 * std::log10(std::abs(rows.h[k])), std::arg(rows.h[k]));
    text += line;
  }
  const fs::path mapped = dir_ / "mapped.csv";
  io::write_file_atomically(mapped, text);
  const std::string fit = " --nominal " + model_path("gimbal_nominal.json") + " --order 0 --out ";
  const RunResult a = run("weights fit --frf " + original.string() + fit + (dir_ / "a.json").string());
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const std::string mapping = " --freq-col x --freq-unit rad/s --mag-col y --mag-unit dB "
                              "--phase-col Z --phase-unit rad";
  const RunResult b =
      run("weights fit --frf " + mapped.string() + mapping + fit + (dir_ / "b.json").string());
  ASSERT_EQ(b.exit_code, 0) << b.err;
  // Order 0: W1 = max_k r_k; the dB/phase round trip costs a few ulps of each H_k.
  const double wa = io::read_model(dir_ / "a.json").model.D()(0, 0);
  const double wb = io::read_model(dir_ / "b.json").model.D()(0, 0);
  EXPECT_NEAR(wb, wa, 1e-12 * wa);
  // Without the mapping: the columns found and the names recognised, on one line.
  expect_one_line_error(run("weights fit --frf " + mapped.string() + fit + (dir_ / "c.json").string()),
                        "no frequency column (columns: x, y, z; recognised");
  expect_one_line_error(run("weights fit --frf " + mapped.string() + " --freq-col q" + fit +
                            (dir_ / "c.json").string()),
                        "no frequency column named 'q' (columns: x, y, z)");
  expect_one_line(run("weights fit --frf " + mapped.string() + " --freq-unit furlongs" + fit +
                      (dir_ / "c.json").string()),
                  1, "--freq-unit");
  expect_one_line(run("weights fit --frf " + mapped.string() + " --mag-col y --re-col x" + fit +
                      (dir_ / "c.json").string()),
                  1, "excludes");
  EXPECT_FALSE(fs::exists(dir_ / "c.json"));
}

// rad/s values under a Hz column: a WARNING line on stderr, the fit still done; none for the
// right units (the gimbal's integrator is not an unstable pole).
TEST_F(WeightsCli, UnitMixUpGivesAWarningLine) {
  const fs::path original = fs::path(KESTREL_SOURCE_DIR) / "data" / "frf" / "gimbal_run1.csv";
  const FrfRows rows = read_rows(original);
  std::string text = "freq_hz,re,im\n";
  char line[128];
  for (std::size_t k = 0; k < rows.hz.size(); ++k) {
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g\n", 2 * std::numbers::pi * rows.hz[k],
                  rows.h[k].real(), rows.h[k].imag());  // rad/s written under freq_hz
    text += line;
  }
  const fs::path wrong = dir_ / "wrong.csv";
  io::write_file_atomically(wrong, text);
  const std::string fit = " --nominal " + model_path("gimbal_nominal.json") + " --order 0 --out ";
  const RunResult bad = run("weights fit --frf " + wrong.string() + fit + (dir_ / "w.json").string());
  EXPECT_EQ(bad.exit_code, 0) << bad.err;
  EXPECT_THAT(bad.err, ::testing::HasSubstr("WARNING: " + wrong.string() +
                                            ": the measurement differs from the nominal model"));
  EXPECT_THAT(bad.err, ::testing::HasSubstr("divided by 2 pi: the frequencies may be in rad/s"));
  const RunResult good =
      run("weights fit --frf " + original.string() + fit + (dir_ / "g.json").string());
  EXPECT_EQ(good.exit_code, 0) << good.err;
  EXPECT_EQ(good.err.find("WARNING"), std::string::npos) << good.err;
}

}  // namespace
}  // namespace kestrel
