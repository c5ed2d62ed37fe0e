// kestrel care / dare / bench riccati, run as a user would: known solutions, exit status 2 with
// the result written when there is no stabilizing solution, exit status 1 with one line and no
// file on bad input, and the benchmark table on a small suite subset.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "cli_fixture.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/model_json.hpp"
#include "test_support.hpp"

namespace kestrel {
namespace {

namespace fs = std::filesystem;

using CliRun = RunResult;

class RiccatiCli : public Cli {
 protected:
  std::string write(const std::string& name, const std::string& text) {
    return Cli::write(name, text).string();
  }
};

// CAREX 1.1: X = [2 1; 1 2], rcond ~ 0.13, so any backend is accurate to ~ u / rcond; 1e-12
// leaves two digits of headroom over the 1e-14 residual target.
TEST_F(RiccatiCli, CareSolvesCarex11WithEveryBackend) {
  const std::string in = write(
      "p.json", R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 0], [0, 2]], "R": [[1]]})");
  // (newton needs a stabilizing initial gain when A is unstable, which the CLI does not take.)
  for (const std::string method : {"auto", "schur", "gschur", "sign", "sda"}) {
    const std::string out = (dir_ / ("x_" + method + ".json")).string();
    const CliRun r = run("care --in " + in + " --method " + method + " --out " + out);
    ASSERT_EQ(r.exit_code, 0) << method << ": " << r.err;
    const auto result = io::parse_json(io::read_file(out));
    EXPECT_EQ(result["status"], "ok") << method;
    const Matrix X = io::matrix_from_json(result["X"], "X", 2, 2);
    EXPECT_LE(::kestrel::testing::relative_difference(X, Matrix{{2, 1}, {1, 2}}), 1e-12) << method;
    const Matrix K = io::matrix_from_json(result["K"], "K", 1, 2);  // K = B'X = [1 2]
    EXPECT_NEAR(K(0, 0), 1.0, 1e-12);
    EXPECT_NEAR(K(0, 1), 2.0, 1e-12);
    for (const char* field :
         {"message", "relative_residual", "rcond", "forward_error_bound", "closed_loop_margin",
          "symmetry_defect", "method", "iterations", "seconds"})
      EXPECT_TRUE(result.contains(field)) << field;
    EXPECT_LE(result["relative_residual"].get<double>(), 1e-14);
    EXPECT_GT(result["closed_loop_margin"].get<double>(), 0.0);
  }
}

TEST_F(RiccatiCli, CareGFormAndRefineToStdout) {
  // 0 = Q + A'X + XA - XGX with G = [0 0; 0 1]: same X as CAREX 1.1, no K.
  const std::string in =
      write("g.json", R"({"A": [[0, 1], [0, 0]], "G": [[0, 0], [0, 1]], "Q": [[1, 0], [0, 2]]})");
  const CliRun r = run("care --in " + in + " --refine");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto result = io::parse_json(r.out);
  EXPECT_LE(::kestrel::testing::relative_difference(io::matrix_from_json(result["X"], "X", 2, 2),
                                                    Matrix{{2, 1}, {1, 2}}),
            1e-12);
}

TEST_F(RiccatiCli, DareSolvesDarex13) {
  // DAREX 1.3 (Jonckheere 1981): X = [1 2; 2 2 + sqrt 5].
  const std::string in = write(
      "d.json", R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 2], [2, 4]], "R": [[1]]})");
  const std::string out = (dir_ / "x.json").string();
  const CliRun r = run("dare --in " + in + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto result = io::parse_json(io::read_file(out));
  EXPECT_EQ(result["status"], "ok");
  EXPECT_LE(::kestrel::testing::relative_difference(io::matrix_from_json(result["X"], "X", 2, 2),
                                                    Matrix{{1, 2}, {2, 2 + std::sqrt(5.0)}}),
            1e-12);
}

TEST_F(RiccatiCli, UnstabilizableProblemExitsTwoWithTheResultWritten) {
  // The unstable mode s = 1 is not controllable: no stabilizing solution exists.
  const std::string in = write(
      "u.json", R"({"A": [[1, 0], [0, -1]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]], "R": [[1]]})");
  const std::string out = (dir_ / "u_out.json").string();
  const CliRun r = run("care --in " + in + " --method gschur --out " + out);
  expect_one_line(r, 2, "kestrel care: ");
  ASSERT_TRUE(fs::exists(out));
  const auto result = io::parse_json(io::read_file(out));
  EXPECT_NE(result["status"], "ok");
  EXPECT_FALSE(result["message"].get<std::string>().empty());
}

TEST_F(RiccatiCli, BadInputExitsOneWithOneLineAndNoFile) {
  const std::string out = (dir_ / "never.json").string();
  const std::string nonsymmetric = write(
      "q.json", R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 5], [0, 2]], "R": [[1]]})");
  expect_one_line(run("care --in " + nonsymmetric + " --out " + out), 1, "Q");
  const std::string wrong_size =
      write("s.json",
            R"({"A": [[0, 1], [0, 0]], "B": [[0], [1], [2]], "Q": [[1, 0], [0, 2]], "R": [[1]]})");
  expect_one_line(run("care --in " + wrong_size + " --out " + out), 1, "B");
  const std::string missing = write("m.json", R"({"A": [[0, 1], [0, 0]], "Q": [[1, 0], [0, 2]]})");
  expect_one_line(run("dare --in " + missing + " --out " + out), 1, "missing field \"B\"");
  const std::string typo =
      write("t.json", R"({"A": [[1]], "B": [[1]], "Q": [[1]], "R": [[1]], "s": [[0]]})");
  expect_one_line(run("care --in " + typo + " --out " + out), 1, "unknown field \"s\"");
  const std::string ok = write("ok.json", R"({"A": [[1]], "B": [[1]], "Q": [[1]], "R": [[1]]})");
  expect_one_line(run("care --in " + ok + " --method fastest --out " + out), 1, "fastest");
  expect_one_line(run("care --in " + (dir_ / "absent.json").string() + " --out " + out), 1,
                  "absent.json");
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(RiccatiCli, BenchPrintsTableAndJsonForASuiteSubset) {
  const std::string json = (dir_ / "bench.json").string();
  const CliRun r =
      run("bench riccati --suite carex --examples 1.1,2.3 --methods auto,schur --json " + json);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("carex 1.1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("carex 2.3"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("t/base"), std::string::npos) << r.out;
  const auto document = io::parse_json(io::read_file(json));
  ASSERT_EQ(document["rows"].size(), 4u);
  EXPECT_EQ(document["baseline"], "auto");
  for (const auto& row : document["rows"]) {
    EXPECT_EQ(row["status"], "ok") << row.dump();
    // Both examples have a known X: the forward error is reported and within 10x the bound
    // (plus rounding of X itself, 1e-15) -- the collection's accuracy claim for these two.
    ASSERT_TRUE(row["forward_error"].is_number()) << row.dump();
    EXPECT_LE(row["forward_error"].get<double>(),
              10 * row["forward_error_bound"].get<double>() + 1e-15)
        << row.dump();
  }
  const CliRun random = run("bench riccati --suite random --sizes 20 --methods sda,newton");
  ASSERT_EQ(random.exit_code, 0) << random.err;
  EXPECT_NE(random.out.find("random care n=20"), std::string::npos) << random.out;
  expect_one_line(run("bench riccati --suite nosuch"), 1, "--suite");
  expect_one_line(run("bench riccati --suite random --sizes 10,x"), 1, "--sizes");
}

}  // namespace
}  // namespace kestrel
