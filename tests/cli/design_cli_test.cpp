// kestrel design, run as a user would: the whole pipeline on the bundled default (short
// simulations, a few Monte-Carlo draws), byte-identical summary.json across runs, every plot of
// report.html with data, failing stages that name themselves; DIR replaced whole or not at all,
// never over files Kestrel did not write, one run at a time.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>
#include <thread>
#include <tuple>

#include "cli_fixture.hpp"
#include "kestrel/io/model_json.hpp"
#include "spawned_process.hpp"

namespace kestrel {
namespace {

const std::string kQuick = " --runs 3 --duration 1.5";

// The last line of a text (the failure line after the progress lines).
std::string last_line(const std::string& text) {
  std::string trimmed = text;
  while (!trimmed.empty() && trimmed.back() == '\n') trimmed.pop_back();
  const std::size_t at = trimmed.rfind('\n');
  return at == std::string::npos ? trimmed : trimmed.substr(at + 1);
}

// The default configuration with its FRF paths made absolute, so that it can live in dir_.
nlohmann::json default_config() {
  const fs::path dir = fs::path(KESTREL_SOURCE_DIR) / "data" / "dualstage";
  nlohmann::json config = io::parse_json(io::read_file(dir / "default.json"));
  for (const char* list : {"gimbal_frf", "lens_frf"})
    for (auto& path : config["weights"][list])
      path = (dir / path.get<std::string>()).lexically_normal().string();
  return config;
}

// What a gnuplot plot element (a curve, the histogram's boxes) draws: its <path> elements and
// their coordinate pairs ("M x,y L x,y ..."), the key sample included.
struct Element {
  int paths = 0;
  int points = 0;
};

struct Plot {
  std::string name;
  std::vector<Element> elements;
};

// The <g ...> element starting at `at`, up to its matching </g>.
std::string group_at(const std::string& text, std::size_t at) {
  int depth = 0;
  for (std::size_t k = at; k < text.size(); ++k) {
    if (text.compare(k, 3, "<g ") == 0 || text.compare(k, 3, "<g>") == 0) ++depth;
    if (text.compare(k, 4, "</g>") == 0 && --depth == 0) return text.substr(at, k + 4 - at);
  }
  return text.substr(at);
}

Element element_of(const std::string& group) {
  Element e;
  for (std::size_t at = group.find("<path"); at != std::string::npos;
       at = group.find("<path", at + 1)) {
    const std::size_t d = group.find(" d='", at);
    const std::size_t end = group.find('\'', d + 4);
    if (d == std::string::npos || end == std::string::npos) break;
    ++e.paths;
    e.points += static_cast<int>(std::count(group.begin() + static_cast<std::ptrdiff_t>(d),
                                            group.begin() + static_cast<std::ptrdiff_t>(end), ','));
  }
  return e;
}

// Every <figure id="plot-NAME"> of the page with its gnuplot plot elements.
std::vector<Plot> plots(const std::string& html) {
  std::vector<Plot> out;
  const std::string open = "<figure id=\"plot-";
  for (std::size_t at = html.find(open); at != std::string::npos; at = html.find(open, at + 1)) {
    const std::size_t name_end = html.find('"', at + open.size());
    const std::size_t figure_end = html.find("</figure>", at);
    Plot plot{html.substr(at + open.size(), name_end - at - open.size()), {}};
    const std::string body = html.substr(at, figure_end - at);
    const std::string marker = "<g id=\"" + plot.name + "_gnuplot_plot_";
    for (std::size_t g = body.find(marker); g != std::string::npos; g = body.find(marker, g + 1))
      plot.elements.push_back(element_of(group_at(body, g)));
    out.push_back(plot);
  }
  return out;
}

// Every file under dir with its bytes: what a failed run must leave exactly as it was.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    out[entry.path().lexically_relative(dir).string()] =
        entry.is_regular_file() ? io::read_file(entry.path()) : "<dir>";
  return out;
}

// Hidden entries beside DIR other than lock files: staging directories left behind.
std::vector<std::string> leftovers_beside(const fs::path& dir) {
  const std::string lock = ".kestrel-lock";
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(dir.parent_path())) {
    const std::string name = entry.path().filename().string();
    const bool is_lock = name.size() > lock.size() &&
                         name.compare(name.size() - lock.size(), lock.size(), lock) == 0;
    if (name.front() == '.' && !is_lock) out.push_back(name);
  }
  return out;
}

class DesignCli : public Cli {};

TEST_F(DesignCli, RunsThePipelineOnTheBundledDefault) {
  const fs::path out = dir_ / "design";
  const RunResult r = run("design --out " + out.string() + kQuick);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* progress :
       {"[1/6] design ...", "[2/6] simulate case2_adaptive ...",
        "[2/6] simulate experiment_nominal_linear ...", "[3/6] monte-carlo (3 runs) ...",
        "[4/6] controller", "[5/6] summary.json ...", "[6/6] report.html ..."})
    EXPECT_NE(r.err.find(progress), std::string::npos) << progress << "\n" << r.err;
  for (const char* file :
       {"design/design.json", "design/W1.json", "design/W2.json", "design/augmented.json",
        "design/closed_loop.csv", "design/summary.json", "design/config.json",
        "simulation/metrics.json", "simulation/case1_adaptive.csv",
        "simulation/case3_nominal_linear.csv", "simulation/experiment_adaptive.csv",
        "simulation/case2_none.csv", "simulation/case2_conventional.csv",
        "montecarlo/montecarlo.json", "controller/kestrel_controller.hpp",
        "controller/kestrel_controller.cpp", "summary.json", "report.html"})
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;

  // The design files are those of `kestrel dualstage design` (one writer for both commands).
  const RunResult single =
      run("dualstage design --config " +
          (fs::path(KESTREL_SOURCE_DIR) / "data/dualstage/default.json").string() + " --out " +
          (dir_ / "single").string());
  ASSERT_EQ(single.exit_code, 0) << single.err;
  for (const char* file : {"design.json", "W1.json", "augmented.json", "closed_loop.csv"})
    EXPECT_EQ(io::read_file(out / "design" / file), io::read_file(dir_ / "single" / file)) << file;

  const auto summary = io::parse_json(io::read_file(out / "summary.json"));
  const auto& verification = summary["controller"]["verification"];
  EXPECT_EQ(verification["status"], "passed");
  EXPECT_EQ(verification["steps"], 3000);
  EXPECT_EQ(verification["mismatches"], 0);
  EXPECT_EQ(verification["max_abs_difference"], 0.0);
  EXPECT_EQ(summary["monte_carlo"]["runs"], 3);
  EXPECT_EQ(summary["monte_carlo"]["draw_max_error_deg"].size(), 3u);
  const std::string rows = io::read_file(out / "montecarlo" / "runs.jsonl");  // one per draw
  EXPECT_EQ(std::count(rows.begin(), rows.end(), '\n'), 3) << rows;
  // The paper table is filled from the computed figures, beside the paper's.
  const auto& paper = summary["paper"];
  ASSERT_EQ(paper.size(), 9u);
  EXPECT_EQ(paper[0]["paper"], 27.0);
  EXPECT_EQ(paper[1]["paper"], 104.0);
  EXPECT_EQ(paper[0]["kestrel"], summary["design"]["closed_loop"]["coarse_bandwidth_hz"]);
  EXPECT_EQ(paper[4]["kestrel"], summary["simulation"]["case2"]["adaptive"]["max_error_deg"]);
  EXPECT_EQ(paper[5]["kestrel"], summary["simulation"]["case2"]["conventional"]["max_error_deg"]);
  // The simulated metrics are those of metrics.json (configured sensors under "cases", ideal
  // sensing under "ideal"); with the sensors AH beats the conventional controller in every case,
  // and ideal sensing is a bound on AH.
  const auto metrics = io::parse_json(io::read_file(out / "simulation" / "metrics.json"));
  EXPECT_EQ(metrics["sensors"]["encoder_bits"], 20);
  for (const char* id : {"case1", "case2", "case3", "experiment"}) {
    const auto& ah = summary["simulation"][id]["adaptive"];
    const auto& ideal = summary["simulation_ideal"][id]["adaptive"];
    EXPECT_EQ(ah["max_error_deg"], metrics["cases"][id]["adaptive"]["max_error_deg"]) << id;
    EXPECT_EQ(ideal["max_error_deg"], metrics["ideal"][id]["adaptive"]["max_error_deg"]) << id;
    EXPECT_LT(ideal["max_error_deg"].get<double>(), ah["max_error_deg"].get<double>()) << id;
    EXPECT_LT(ah["max_error_deg"].get<double>(),
              summary["simulation"][id]["conventional"]["max_error_deg"].get<double>())
        << id;
    for (const char* controller : {"nominal_linear", "none", "conventional"})
      EXPECT_TRUE(metrics["ideal"][id].contains(controller)) << id << " " << controller;
  }
  // Margins and checks are results: the lens loop's thin disk margin, every check passed.
  EXPECT_GT(summary["margins"]["lens"]["disk_gain_db"].get<double>(), 0.0);
  EXPECT_LT(summary["margins"]["lens"]["disk_gain_db"].get<double>(),
            summary["margins"]["gimbal"]["disk_gain_db"].get<double>());
  EXPECT_TRUE(summary["margins"]["multiloop"]["disk_gain_db"].is_number());
  ASSERT_EQ(summary["checks"].size(), 4u);
  for (const auto& check : summary["checks"]) EXPECT_TRUE(check["passed"].get<bool>()) << check;
  // The bandwidths in the report text come from summary.json.
  const std::string html = io::read_file(out / "report.html");
  EXPECT_EQ(html.find("http://www.w3.org/1999/xlink\" href"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("src="), std::string::npos);  // no external assets
  // The paper table shows summary.json's figures (4 significant digits) beside the paper's.
  for (const auto& row : paper) {
    std::ostringstream cells;
    cells << std::setprecision(4) << "<td>" << row["quantity"].get<std::string>() << "</td><td>"
          << row["paper"].get<double>() << "</td><td>" << row["kestrel"].get<double>() << "</td>";
    EXPECT_NE(html.find(cells.str()), std::string::npos) << cells.str();
  }

  // Every plot is there and every curve in it has data.
  const std::set<std::string> expected = {"frf_gimbal",          "frf_lens",       "radius_gimbal",
                                          "radius_lens",         "sensitivity",    "closed_loop",
                                          "tracking_case1",      "tracking_case2", "tracking_case3",
                                          "tracking_experiment", "coulomb",        "montecarlo"};
  std::set<std::string> found;
  for (const Plot& plot : plots(html)) {
    found.insert(plot.name);
    EXPECT_FALSE(plot.elements.empty()) << plot.name;
    for (std::size_t k = 0; k < plot.elements.size(); ++k) {
      // A curve: far more points than its key sample (2); the histogram: boxes beside the key.
      if (plot.name == "montecarlo")
        EXPECT_GE(plot.elements[k].paths, 3) << plot.name;
      else
        EXPECT_GE(plot.elements[k].points, 20) << plot.name << " element " << k;
    }
  }
  EXPECT_EQ(found, expected);

  // A --skip-compile rerun into the same directory replaces it whole: no verify/ of the first.
  ASSERT_TRUE(fs::is_directory(out / "controller" / "verify"));
  const RunResult rerun = run("design --skip-compile --out " + out.string() + kQuick);
  ASSERT_EQ(rerun.exit_code, 0) << rerun.err;
  EXPECT_FALSE(fs::exists(out / "controller" / "verify"));
  EXPECT_EQ(
      io::parse_json(io::read_file(out / "summary.json"))["controller"]["verification"]["status"],
      "skipped");
}

TEST_F(DesignCli, SummaryIsIdenticalAcrossRuns) {
  const RunResult a = run("design --out " + (dir_ / "a").string() + kQuick);
  const RunResult b = run("design --out " + (dir_ / "b").string() + kQuick);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const std::string first = io::read_file(dir_ / "a" / "summary.json");
  EXPECT_GT(first.size(), 1000u);
  EXPECT_EQ(first, io::read_file(dir_ / "b" / "summary.json"));
}

TEST_F(DesignCli, SkipCompileMarksTheVerificationSkipped) {
  const RunResult r = run("design --skip-compile --out " + (dir_ / "out").string() + kQuick);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = io::parse_json(io::read_file(dir_ / "out" / "summary.json"));
  EXPECT_EQ(summary["controller"]["verification"]["status"], "skipped");
  EXPECT_EQ(summary["controller"]["verification"]["reason"], "--skip-compile");
  EXPECT_TRUE(fs::is_regular_file(dir_ / "out" / "controller" / "kestrel_controller.cpp"));
  EXPECT_NE(io::read_file(dir_ / "out" / "report.html").find("skipped"), std::string::npos);
}

TEST_F(DesignCli, ImpossibleSampleTimeStopsTheDesignStage) {
  nlohmann::json config = default_config();
  config["controller"]["sample_time"] = 0.02;  // Ts |lambda| = 6 with the fastest pole, 307 rad/s
  const fs::path path = write("slow.json", config.dump(2));
  const RunResult r =
      run("design --config " + path.string() + " --out " + (dir_ / "out").string() + kQuick);
  EXPECT_EQ(r.exit_code, 1);
  const std::string line = last_line(r.err);
  EXPECT_EQ(line.rfind("kestrel design: stage 1/6 (design) failed: controller.sample_time: Ts = "
                       "0.02 s is too slow",
                       0),
            0u)
      << r.err;
  // A failed first run leaves no directory at all, and nothing beside it.
  EXPECT_FALSE(fs::exists(dir_ / "out"));
  EXPECT_EQ(leftovers_beside(dir_ / "out"), std::vector<std::string>{});
}

// Verification checks are errors: a 1 V gimbal amplifier keeps the Monte-Carlo draws in
// saturation; a 4 ms sample time passes the design's checks (Ts |lambda| = 1.3) but its sampled
// loop with the one-period computation delay is unstable (radius 1.11). Without
// --allow-unverified: exit 1, one line naming the check, nothing written; with it: the outputs,
// the failure recorded, exit 0.
TEST_F(DesignCli, FailedChecksAreErrorsUnlessAllowed) {
  nlohmann::json weak = default_config();
  weak["plant"]["gimbal"]["voltage_limit"] = 1.0;
  nlohmann::json slow = default_config();
  slow["controller"]["sample_time"] = 4e-3;
  slow["sensors"] = {{"gyro_bandwidth_hz", 110.0},
                     {"relative_rate_cutoff_hz", 50.0},
                     {"lens_rate_cutoff_hz", 110.0}};
  for (const auto& [name, config, check] : {std::tuple{"weak.json", weak, "montecarlo_saturation"},
                                            std::tuple{"slow.json", slow, "sampled_loop"}}) {
    const fs::path path = write(name, config.dump(2));
    const std::string args = "design --skip-compile --runs 1 --duration 0.6 --config " +
                             path.string() + " --out " + (dir_ / "out").string();
    const RunResult refused = run(args);
    EXPECT_EQ(refused.exit_code, 1) << name;
    EXPECT_EQ(last_line(refused.err)
                  .rfind(std::string("kestrel design: check ") + check + " failed: ", 0),
              0u)
        << refused.err;
    EXPECT_FALSE(fs::exists(dir_ / "out")) << name;
    if (std::string(check) != "sampled_loop") continue;  // one kept run is enough
    const RunResult allowed = run(args + " --allow-unverified");
    ASSERT_EQ(allowed.exit_code, 0) << allowed.err;
    const auto summary = io::parse_json(io::read_file(dir_ / "out" / "summary.json"));
    bool recorded = false;
    for (const auto& c : summary["checks"])
      if (c["name"] == check) recorded = !c["passed"].get<bool>();
    EXPECT_TRUE(recorded) << summary["checks"];
    fs::remove_all(dir_ / "out");
  }
}

TEST_F(DesignCli, AFailedRunLeavesThePreviousDirectoryAsItWas) {
  const fs::path out = dir_ / "out";
  // A run killed outright before (its writer is gone) left its staging directory.
  const std::string dead_run = ".out.kestrel-new-" + std::to_string(dead_pid());
  fs::create_directories(dir_ / dead_run / "design");
  write(dead_run + "/design/design.json", "{}");
  const RunResult first = run("design --skip-compile --out " + out.string() + kQuick);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_TRUE(fs::is_regular_file(out / ".kestrel-manifest"));
  EXPECT_EQ(leftovers_beside(out), std::vector<std::string>{});
  const auto before = snapshot(out);

  ::setenv("CXX", "false", 1);
  const RunResult r = run("design --out " + out.string() + kQuick);
  ::unsetenv("CXX");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err).rfind("kestrel design: stage 4/6 (controller (generate, compile, "
                                   "replay)) failed: compiling the generated module with false "
                                   "failed",
                                   0),
            0u)
      << r.err;
  // Stages 1-3 of the failed run were complete, but none of their files replaced the old ones.
  EXPECT_EQ(snapshot(out), before);
  EXPECT_EQ(leftovers_beside(out), std::vector<std::string>{});
}

TEST_F(DesignCli, FilesKestrelDidNotWriteAreNeverDeleted) {
  // A directory of someone else's files.
  const fs::path theirs = dir_ / "theirs";
  fs::create_directories(theirs);
  write("theirs/notes.txt", "mine\n");
  expect_one_line_error(run("design --out " + theirs.string() + kQuick),
                        "theirs: exists and is not a Kestrel output directory (no "
                        ".kestrel-manifest)");
  EXPECT_EQ(io::read_file(theirs / "notes.txt"), "mine\n");

  // A Kestrel directory to which a file was added after the run (a fake one: the manifest is
  // all that decides, and a real run would take a minute).
  const fs::path ours = dir_ / "ours";
  fs::create_directories(ours);
  write("ours/summary.json", "{}\n");
  write("ours/.kestrel-manifest", "# Written by Kestrel\nsummary.json\n");
  write("ours/plot.png", "added by hand");
  expect_one_line_error(run("design --out " + ours.string() + kQuick),
                        "ours: holds plot.png, which Kestrel did not write");
  EXPECT_EQ(io::read_file(ours / "plot.png"), "added by hand");

  // A file where the directory would go.
  write("file", "x");
  expect_one_line_error(run("design --out " + (dir_ / "file").string() + kQuick),
                        "exists and is not a directory");
  EXPECT_EQ(io::read_file(dir_ / "file"), "x");
  EXPECT_EQ(leftovers_beside(theirs).size(), 0u);
}

TEST_F(DesignCli, ASecondRunIntoTheSameDirectoryRefuses) {
  const fs::path out = dir_ / "out";
  SpawnedProcess first({"design", "--out", out.string(), "--runs", "3", "--duration", "1.5"},
                       dir_ / "first.log");
  // The first run holds the lock once its staging directory exists.
  const fs::path staging = dir_ / (".out.kestrel-new-" + std::to_string(first.pid));
  for (int k = 0; k < 2000 && !fs::exists(staging); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(fs::exists(staging)) << io::read_file(dir_ / "first.log");
  expect_one_line_error(
      run("design --out " + out.string() + kQuick),
      "out: another Kestrel run (pid " + std::to_string(first.pid) + ") is writing it");
  EXPECT_TRUE(fs::exists(staging));  // the second run touched nothing of the first's
  ::kill(first.pid, SIGTERM);
  const int status = first.wait();
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM) << status;
  EXPECT_FALSE(fs::exists(out));
  // The lock went with the process: a third run may start (it then removes the dead staging
  // directory); it is stopped at once by a bad configuration, which needs no full run.
  write("broken.json", "{");
  const RunResult third =
      run("design --config " + (dir_ / "broken.json").string() + " --out " + out.string());
  EXPECT_EQ(third.exit_code, 1);
  EXPECT_NE(third.err.find("stage 1/6 (design) failed"), std::string::npos) << third.err;
  EXPECT_FALSE(fs::exists(staging));
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(DesignCli, BadArgumentsAreOneLine) {
  expect_one_line_error(run("design --runs 0 --out " + (dir_ / "out").string()),
                        "kestrel design: --runs: expected >= 1, got 0");
  expect_one_line_error(run("design --duration -1 --out " + (dir_ / "out").string()),
                        "kestrel design: --duration: expected > 0, got -1");
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

}  // namespace
}  // namespace kestrel
