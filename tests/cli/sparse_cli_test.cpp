// kestrel care --sparse, kestrel freqresp on sparse models and kestrel bench riccati --suite
// rail, run as a user would: the low-rank result against the dense CLI path on the same
// equation, one-line errors with no output file on bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "cli_fixture.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/csv_table.hpp"
#include "kestrel/io/matrix_market.hpp"
#include "kestrel/io/model_json.hpp"
#include "test_support.hpp"

namespace kestrel {
namespace {

namespace fs = std::filesystem;
using testing::random_matrix;
using testing::relative_difference;

using CliRun = RunResult;

class SparseCli : public Cli {
 protected:
  void SetUp() override {
    Cli::SetUp();
    // 1-D heat equation, linear finite elements on n nodes (A = -stiffness, E = mass).
    const double h = 1.0 / double(n_ + 1);
    A_.resize(n_, n_);
    E_.resize(n_, n_);
    for (Index i = 0; i < n_; ++i) {
      A_.insert(i, i) = -2.0 / h;
      E_.insert(i, i) = 4.0 * h / 6.0;
      if (i + 1 < n_) {
        A_.insert(i, i + 1) = 1.0 / h;
        A_.insert(i + 1, i) = 1.0 / h;
        E_.insert(i, i + 1) = h / 6.0;
        E_.insert(i + 1, i) = h / 6.0;
      }
    }
    B_ = random_matrix(n_, 2, 3);
    C_ = random_matrix(2, n_, 4);
    io::write_matrix_market(dir_ / "a.mtx", A_);
    io::write_matrix_market(dir_ / "e.mtx", E_);
  }
  std::string write(const std::string& name, const std::string& text) {
    return Cli::write(name, text).string();
  }

  // The sparse model JSON: A, E from Matrix Market, B, C inline; with_e false drops E.
  std::string sparse_model(bool with_e = true) {
    nlohmann::json m = {
        {"A_mtx", "a.mtx"}, {"B", io::matrix_to_json(B_)}, {"C", io::matrix_to_json(C_)}};
    if (with_e) m["E_mtx"] = "e.mtx";
    return write(with_e ? "model.json" : "standard.json", m.dump());
  }

  const Index n_ = 60;
  io::SparseMatrix A_, E_;
  Matrix B_, C_;
};

TEST_F(SparseCli, CareSparseAgreesWithTheDenseCareOfTheSameEquation) {
  const std::string model = sparse_model();
  const std::string low_rank = (dir_ / "z.json").string();
  const CliRun r = run("care --sparse --in " + model + " --method radi --verify --out " + low_rank);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto result = io::parse_json(io::read_file(low_rank));
  EXPECT_EQ(result["status"], "ok");
  EXPECT_EQ(result["method"], "radi");
  EXPECT_LE(result["relative_residual"].get<double>(), 1e-10);
  EXPECT_LE(result["verified_residual"].get<double>(), 1e-9);
  EXPECT_GT(result["closed_loop_margin"].get<double>(), 0.0);
  const Index rank = result["rank"].get<Index>();
  EXPECT_EQ(result["shifts"].size(), result["iterations"].get<std::size_t>());
  const Matrix Z = io::matrix_from_json(result["Z"], "Z", n_, rank);
  const Matrix K = io::matrix_from_json(result["K"], "K", 2, n_);

  // The same equation through the dense CLI path: Q = C'C, R = I.
  const nlohmann::json dense_problem = {{"A", io::matrix_to_json(Matrix(A_))},
                                        {"E", io::matrix_to_json(Matrix(E_))},
                                        {"B", io::matrix_to_json(B_)},
                                        {"Q", io::matrix_to_json(C_.transpose() * C_)},
                                        {"R", io::matrix_to_json(Matrix::Identity(2, 2))}};
  const std::string dense_out = (dir_ / "x.json").string();
  ASSERT_EQ(
      run("care --in " + write("p.json", dense_problem.dump()) + " --out " + dense_out).exit_code,
      0);
  const auto dense = io::parse_json(io::read_file(dense_out));
  const Matrix X = io::matrix_from_json(dense["X"], "X", n_, n_);
  EXPECT_LT(relative_difference(K, io::matrix_from_json(dense["K"], "K", 2, n_)), 1e-8);
  EXPECT_LT(relative_difference(Matrix(Z * Z.transpose()), X), 1e-8);

  // --no-factor: K only.
  const CliRun k_only = run("care --sparse --in " + model + " --no-factor");
  ASSERT_EQ(k_only.exit_code, 0) << k_only.err;
  const auto k_result = io::parse_json(k_only.out);
  EXPECT_FALSE(k_result.contains("Z"));
  EXPECT_LT(relative_difference(io::matrix_from_json(k_result["K"], "K", 2, n_), K), 1e-10);
}

TEST_F(SparseCli, CareSparseNewtonAdiAgreesWithRadi) {
  const std::string model = sparse_model();
  const CliRun radi = run("care --sparse --in " + model + " --method radi --tol 1e-12");
  const CliRun newton =
      run("care --sparse --in " + model + " --method newton-adi --tol 1e-12 --verify");
  ASSERT_EQ(radi.exit_code, 0) << radi.err;
  ASSERT_EQ(newton.exit_code, 0) << newton.err;
  const auto a = io::parse_json(radi.out), b = io::parse_json(newton.out);
  EXPECT_EQ(b["method"], "newton-adi");
  EXPECT_EQ(b["closed_loop_method"], "qz");
  EXPECT_GE(b["newton_steps"].get<int>(), 2);
  EXPECT_EQ(b["step_sizes"].size(), b["newton_steps"].get<std::size_t>());
  EXPECT_LE(b["verified_residual"].get<double>(), 1e-11);
  EXPECT_LT(relative_difference(io::matrix_from_json(b["K"], "K", 2, n_),
                                io::matrix_from_json(a["K"], "K", 2, n_)),
            1e-9);
  EXPECT_NEAR(b["closed_loop_margin"].get<double>(), a["closed_loop_margin"].get<double>(),
              1e-8 * a["closed_loop_margin"].get<double>());
  // Too few Newton steps: exit status 2, the result file still written.
  expect_one_line(run("care --sparse --in " + model + " --method newton-adi --max-newton 1"), 2,
                  "not_converged: Newton-ADI: normalized residual");
}

TEST_F(SparseCli, CareSparseReportsNonConvergenceWithExitStatus2) {
  const std::string out = (dir_ / "z.json").string();
  const CliRun r =
      run("care --sparse --in " + sparse_model() + " --method radi --max-iter 1 --out " + out);
  expect_one_line(r, 2, "not_converged: RADI: normalized residual");
  ASSERT_TRUE(fs::exists(out));
  EXPECT_EQ(io::parse_json(io::read_file(out))["status"], "not_converged");
}

TEST_F(SparseCli, CareSparseRejectsBadInputWithOneLineAndNoFile) {
  const std::string out = (dir_ / "z.json").string();
  expect_one_line(run("care --sparse --in " + sparse_model() + " --method schur --out " + out), 1,
                  "method: expected radi, newton-adi, dense or auto, got \"schur\"");
  expect_one_line(run("care --sparse --in " + sparse_model() + " --shifts ritz --out " + out), 1,
                  "shifts: expected hamiltonian, projection or heuristic, got \"ritz\"");
  expect_one_line(run("care --sparse --in " + sparse_model() + " --tol 0 --out " + out), 1,
                  "tolerance: expected a value > 0");
  const std::string bad = write("bad.json", R"({"A_mtx": "a.mtx", "B": [[1]], "C": [[1]]})");
  expect_one_line(run("care --sparse --in " + bad + " --out " + out), 1,
                  "B: expected 60 rows (the size of A), got 1");
  write("a.mtx", "%%MatrixMarket matrix coordinate real general\n60 60 2\n1 1 -1\n");
  expect_one_line(run("care --sparse --in " + sparse_model() + " --out " + out), 1,
                  "a.mtx:3: truncated: expected 2 entries, found 1");
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(SparseCli, FreqrespOfASparseModelMatchesTheDenseModel) {
  // E = I so that the dense JSON model is the same system.
  const std::string sparse = sparse_model(false);
  const nlohmann::json dense = {{"A", io::matrix_to_json(Matrix(A_))},
                                {"B", io::matrix_to_json(B_)},
                                {"C", io::matrix_to_json(C_)},
                                {"D", io::matrix_to_json(Matrix::Zero(2, 2))}};
  const std::string args = " --wmin 0.1 --wmax 1000 --points 30 --format reim";
  const CliRun s = run("freqresp --model " + sparse + args + " --threads 2");
  const CliRun d = run("freqresp --model " + write("dense.json", dense.dump()) + args);
  ASSERT_EQ(s.exit_code, 0) << s.err;
  ASSERT_EQ(d.exit_code, 0) << d.err;
  const io::CsvTable ts = io::parse_csv_table(s.out), td = io::parse_csv_table(d.out);
  EXPECT_EQ(ts.header, td.header);
  ASSERT_EQ(ts.values.rows(), 30);
  EXPECT_LT(relative_difference(ts.values, td.values), 1e-10);
  expect_one_line(run("freqresp --model " + sparse), 1,
                  "--wmin: a sparse model needs --wmin and --wmax (or --grid)");
  // Without the condition estimate the response is the same (only near_pole's basis differs).
  const CliRun fast = run("freqresp --model " + sparse + args + " --threads 2 --no-condest");
  ASSERT_EQ(fast.exit_code, 0) << fast.err;
  const io::CsvTable tf = io::parse_csv_table(fast.out);
  EXPECT_EQ(tf.header, ts.header);
  EXPECT_EQ(tf.values, ts.values);
  expect_one_line(
      run("freqresp --model " + write("dense2.json", dense.dump()) + args + " --no-condest"), 1,
      "--no-condest: only for sparse models");
}

TEST_F(SparseCli, BenchRailRejectsSizesOutsideTheSuite) {
  expect_one_line(run("bench riccati --suite rail --sizes 100"), 1,
                  "--sizes: expected rail sizes among 371, 1357, 5177, 20209, 79841, got \"100\"");
  expect_one_line(run("bench riccati --suite rail --methods newton"), 1,
                  "method: expected radi, newton-adi, dense or auto, got \"newton\"");
}

// data/rail (or ../shared/rail): the low-rank and dense gains on rail_371 and the reference ||K||_F.
TEST_F(SparseCli, BenchRailOn371AgreesWithTheDenseSolver) {
  KESTREL_REQUIRE_SHARED(rail, "rail/rail_371.mat");
  const std::string json = (dir_ / "rail.json").string();
  const CliRun r = run("bench riccati --suite rail --sizes 371 --data " +
                       rail.parent_path().string() + " --json " + json);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("rail_371"), std::string::npos) << r.out;
  const auto rows = io::parse_json(io::read_file(json))["rows"];
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0]["method"], "radi");
  EXPECT_EQ(rows[0]["status"], "ok");
  EXPECT_NEAR(rows[0]["K_norm"].get<double>(), 7.04101117e-02, 1e-9);
  EXPECT_EQ(rows[1]["status"], "ok");
  EXPECT_LT(rows[1]["K_relative_difference"].get<double>(), 1e-8);
}

}  // namespace
}  // namespace kestrel
