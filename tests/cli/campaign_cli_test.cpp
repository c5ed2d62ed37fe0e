// Campaigns from the command line (docs/scale-out.md): `dualstage montecarlo` and `bench riccati
// --sweep` threaded and under `mpirun --oversubscribe -np 1 / 2` write the same rows and summary,
// byte for byte for the Monte-Carlo; a run that fails on purpose is recorded with its parameters
// while the rest complete; an interrupted campaign resumed gives the uninterrupted result. The MPI
// cases skip where mpirun is absent or kestrel was built without MPI.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <sstream>

#include "cli_fixture.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel {
namespace {

using nlohmann::json;

class CampaignCli : public Cli {
 protected:
  static bool have_mpirun() {
    const std::string mpirun = KESTREL_MPIRUN;
    return !mpirun.empty() && ::access(mpirun.c_str(), X_OK) == 0;
  }

  // kestrel under mpirun on this machine: more ranks than cores allowed, root allowed (CI runs as
  // root), and the messages over TCP on loopback, the transport between the nodes of a cluster.
  RunResult mpirun(int ranks, const std::string& arguments) {
    return run_command("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 " +
                       std::string(KESTREL_MPIRUN) +
                       " --oversubscribe --mca btl self,tcp --mca btl_tcp_if_include lo --mca "
                       "oob_tcp_if_include lo -np " +
                       std::to_string(ranks) + " " + KESTREL_CLI_PATH + " " + arguments);
  }

  RunResult run_command(const std::string& command) {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const int status = std::system((command + " >" + out.string() + " 2>" + err.string()).c_str());
    RunResult result;
    result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    result.out = io::read_file(out);
    result.err = io::read_file(err);
    return result;
  }

  // The section 7 design, once per test.
  const std::string& design() {
    if (design_.empty()) {
      const fs::path config = write(
          "section7.json", R"({"weights": {"source": "biquad", "rho_gimbal": 8, "rho_lens": 22}})");
      const RunResult r = run("dualstage design --config " + config.string() + " --out " +
                              (dir_ / "design").string());
      EXPECT_EQ(r.exit_code, 0) << r.err;
      design_ = (dir_ / "design" / "design.json").string();
    }
    return design_;
  }

  // A small campaign: 6 draws of 1 s (about 0.05 s each).
  std::string montecarlo(const fs::path& out, const std::string& extra = "") {
    return "dualstage montecarlo --runs 6 --seed 11 --duration 1 --design " + design() + " --out " +
           out.string() + " " + extra;
  }

  static std::vector<json> rows(const fs::path& file) {
    std::vector<json> rows;
    std::istringstream in(io::read_file(file));
    for (std::string line; std::getline(in, line);) rows.push_back(json::parse(line));
    return rows;
  }

  void expect_same_files(const fs::path& a, const fs::path& b) {
    for (const char* name : {"runs.jsonl", "montecarlo.json"})
      EXPECT_EQ(io::read_file(a / name), io::read_file(b / name)) << name << ": " << b;
  }

  std::string design_;
};

TEST_F(CampaignCli, ThreadedAndMpiRanksWriteTheSameBytes) {
  const fs::path one = dir_ / "threads1", two = dir_ / "threads2";
  RunResult r = run(montecarlo(one, "--threads 1"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("montecarlo: 6/6 runs, "), std::string::npos) << r.err;
  r = run(montecarlo(two, "--threads 2"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_files(one, two);

  // The summary agrees with the rows: worst draw, failures, the largest max |e|.
  const std::vector<json> draws = rows(one / "runs.jsonl");
  ASSERT_EQ(draws.size(), 6u);
  const json summary = io::parse_json(io::read_file(one / "montecarlo.json"));
  int worst = -1, failures = 0;
  double largest = -1.0;
  for (std::size_t i = 0; i < draws.size(); ++i) {
    EXPECT_EQ(draws[i]["index"], static_cast<int>(i));
    failures += draws[i]["status"] != "ok";
    const double e = draws[i]["metrics"]["max_error_deg"].get<double>();
    if (e > largest) largest = e, worst = static_cast<int>(i);
    const double inertia = draws[i]["parameters"]["inertia"].get<double>();
    EXPECT_GE(inertia, 0.8);
    EXPECT_LE(inertia, 1.2);
  }
  EXPECT_EQ(summary["worst_index"], worst);
  EXPECT_EQ(summary["failures"], failures);
  EXPECT_EQ(summary["max_error_deg"]["max"].get<double>(), largest);
  EXPECT_EQ(summary["rows"], "runs.jsonl");
  EXPECT_FALSE(fs::exists(one / "runs.journal"));  // removed once the outputs are written

  if (!have_mpirun()) GTEST_SKIP() << "mpirun not found or kestrel built without MPI";
  for (int ranks : {1, 2}) {
    const fs::path out = dir_ / ("np" + std::to_string(ranks));
    r = mpirun(ranks, montecarlo(out));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // Progress and the result line from rank 0 only.
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 2) << r.out;
    expect_same_files(one, out);
  }
}

TEST_F(CampaignCli, AFailingRunIsRecordedWithItsParametersAndTheRestComplete) {
  const fs::path out = dir_ / "mc";
  const bool mpi = have_mpirun();
  const RunResult r =
      mpi ? mpirun(2, montecarlo(out, "--fail-runs 4,1")) : run(montecarlo(out, "--fail-runs 4,1"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<json> draws = rows(out / "runs.jsonl");
  ASSERT_EQ(draws.size(), 6u);
  for (const json& d : draws) {
    const bool injected = d["index"] == 1 || d["index"] == 4;
    EXPECT_EQ(d["status"], injected ? "error" : "ok") << d.dump();
    EXPECT_EQ(d.contains("metrics"), !injected);
    EXPECT_TRUE(d["parameters"].contains("lens_frequency"));
  }
  const json summary = io::parse_json(io::read_file(out / "montecarlo.json"));
  EXPECT_EQ(summary["failures"], 2);
  ASSERT_EQ(summary["failed_draws"].size(), 2u);
  const json& failed = summary["failed_draws"][0];
  EXPECT_EQ(failed["index"], 1);
  EXPECT_EQ(failed["failure"], "simulation failed: injected failure (--fail-runs)");
  EXPECT_EQ(failed["parameters"], draws[1]["parameters"]);
  // The failed draw's plant is its parameters applied to the truth: Js = 1e-3 x factor.
  EXPECT_DOUBLE_EQ(failed["truth"]["plant"]["gimbal"]["inertia"].get<double>() /
                       draws[1]["parameters"]["inertia"].get<double>(),
                   summary["worst_truth"]["plant"]["gimbal"]["inertia"].get<double>() /
                       summary["worst_parameters"]["inertia"].get<double>());
  EXPECT_EQ(summary["worst_index"], 1);  // a run that did not finish is the worst case
  // The percentiles are over the four draws that ran.
  std::vector<double> e;
  for (const json& d : draws)
    if (d.contains("metrics")) e.push_back(d["metrics"]["max_error_deg"].get<double>());
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(summary["max_error_deg"]["max"].get<double>(), *std::max_element(e.begin(), e.end()));
}

TEST_F(CampaignCli, AResumedCampaignGivesTheUninterruptedResult) {
  const fs::path whole = dir_ / "whole", parts = dir_ / "parts";
  ASSERT_EQ(run(montecarlo(whole, "--fail-runs 3")).exit_code, 0);
  RunResult r = run(montecarlo(parts, "--fail-runs 3 --stop-after 2 --threads 1"));
  expect_one_line(RunResult{r.exit_code, "", r.err.substr(r.err.find('\n') + 1)}, 1,
                  "stopped after 2 new runs (--stop-after)");
  EXPECT_FALSE(fs::exists(parts / "montecarlo.json"));
  const std::string journal = io::read_file(parts / "runs.journal");
  EXPECT_EQ(std::count(journal.begin(), journal.end(), '\n'), 3);  // header and two rows
  // A kill during a write leaves a torn last line: it is dropped and the run done again.
  std::ofstream(parts / "runs.journal", std::ios::app) << "5\t{\"index\":5,\"me";
  r = have_mpirun() ? mpirun(2, montecarlo(parts, "--fail-runs 3 --resume"))
                    : run(montecarlo(parts, "--fail-runs 3 --resume"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("6/6 runs (2 resumed)"), std::string::npos) << r.err;
  expect_same_files(whole, parts);
  EXPECT_FALSE(fs::exists(parts / "runs.journal"));

  // A journal of another campaign is refused, and nothing is written.
  const fs::path other = dir_ / "other";
  run(montecarlo(other, "--stop-after 1"));
  expect_one_line_error(
      run(montecarlo(other, "--max-error-deg 0.02 --resume")),
      "--resume: " + (other / "runs.journal").string() + ": written by another campaign");
  EXPECT_FALSE(fs::exists(other / "montecarlo.json"));
  if (!have_mpirun()) GTEST_SKIP() << "mpirun not found or kestrel built without MPI";
  r = mpirun(2, montecarlo(other, "--max-error-deg 0.02 --resume"));  // the workers end too
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("written by another campaign"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(other / "montecarlo.json"));
}

TEST_F(CampaignCli, BadCampaignOptionsGiveOneLine) {
  const fs::path out = dir_ / "never";
  expect_one_line_error(run(montecarlo(out, "--fail-runs 6")),
                        "--fail-runs: expected comma-separated run indices in [0, 6), got \"6\"");
  expect_one_line_error(
      run("bench riccati --suite random --sweep \"size=10\" --out " + out.string()),
      "--sweep: unknown key 'size' (expected method, n, seed, example or repeat)");
  expect_one_line_error(
      run("bench riccati --suite random --sweep \"n=10;n=20\" --out " + out.string()),
      "--sweep: key 'n' given twice");
  expect_one_line_error(run("bench riccati --suite carex --sweep \"n=10\" --out " + out.string()),
                        "--sweep: n and seed: only for the random and random-dare suites");
  expect_one_line_error(run("bench riccati --suite random --sweep \"method=schur\""),
                        "--out: required with --sweep");
  EXPECT_FALSE(fs::exists(out));
  if (!have_mpirun()) GTEST_SKIP() << "mpirun not found or kestrel built without MPI";
  const RunResult r = mpirun(2, montecarlo(out, "--threads 2"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--threads: expected 0 or 1 under mpirun with 2 ranks"), std::string::npos)
      << r.err;
}

// The sweep's rows: the same points, statuses and figures threaded and across ranks; only the
// timings differ (and the last bits of LAPACK's figures: OpenBLAS's kernels depend on how their
// operands happen to be aligned in memory, which differs from one process to the next).
TEST_F(CampaignCli, ARiccatiSweepGivesTheSameRowsThreadedAndAcrossRanks) {
  const std::string sweep =
      "bench riccati --suite random --sweep \"n=8,16;seed=1,2;method=schur,sda\" --fail-runs 6 ";
  const fs::path threaded = dir_ / "threaded", ranks = dir_ / "ranks";
  RunResult r = run(sweep + "--threads 2 --out " + threaded.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("8 runs, 1 failed"), std::string::npos) << r.out;
  const std::vector<json> a = rows(threaded / "runs.jsonl");
  ASSERT_EQ(a.size(), 8u);
  // Problem outermost, then backend: run 6 is n=16 seed=2 with schur.
  EXPECT_EQ(a[6]["point"], json({{"problem", "random n=16 seed=2"},
                                 {"method", "schur"},
                                 {"repeat", 0},
                                 {"n", 16},
                                 {"seed", 2}}));
  EXPECT_EQ(a[6]["status"], "error");
  EXPECT_EQ(a[6]["error"], "injected failure (--fail-runs)");
  const json summary = io::parse_json(io::read_file(threaded / "sweep.json"));
  EXPECT_EQ(summary["failures"], 1);
  EXPECT_EQ(summary["methods"]["sda"]["ok"], 4);
  EXPECT_EQ(summary["methods"]["schur"]["ok"], 3);
  for (const json& row : a)
    if (row["status"] == "ok") EXPECT_LT(row["relative_residual"].get<double>(), 1e-12);

  if (!have_mpirun()) GTEST_SKIP() << "mpirun not found or kestrel built without MPI";
  r = mpirun(2, sweep + "--out " + ranks.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<json> b = rows(ranks / "runs.jsonl");
  ASSERT_EQ(b.size(), a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i]["point"], b[i]["point"]);
    EXPECT_EQ(a[i]["status"], b[i]["status"]);
    if (a[i]["status"] != "ok") continue;
    for (const char* field : {"relative_residual", "forward_error_bound", "rcond"})
      EXPECT_NEAR(a[i][field].get<double>(), b[i][field].get<double>(),
                  1e-9 * std::abs(a[i][field].get<double>()))
          << i << " " << field;
  }
}

}  // namespace
}  // namespace kestrel
