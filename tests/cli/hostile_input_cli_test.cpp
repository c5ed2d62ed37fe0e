// Hostile inputs through the command line (issue 19, "Inputs"): a truncated or
// dimension-corrupted .mat, a YAML alias bomb, duplicate JSON keys, sizes no data carry and
// near-miss keys are each one line on stderr naming the problem, exit status 1, within a time
// and memory limit; usage errors exit 1 as the README says; running out of memory is one line
// naming the input.
#include <gtest/gtest.h>
#include <matio.h>

#include <cmath>
#include <complex>
#include <cstring>

#include "cli_fixture.hpp"

namespace kestrel {
namespace {

class HostileInputCli : public Cli {
 protected:
  // The command under `ulimit -v` (KiB) and a 60 s timeout: a memory bomb or a hang fails the
  // test instead of the machine.
  RunResult run_limited(const std::string& arguments, long kib = 2'000'000) {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string command = "ulimit -v " + std::to_string(kib) + "; OPENBLAS_NUM_THREADS=1 timeout 60 " +
                                std::string(KESTREL_CLI_PATH) + " " + arguments + " >" +
                                out.string() + " 2>" + err.string();
    const int status = std::system(command.c_str());
    RunResult result;
    result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    result.out = io::read_file(out);
    result.err = io::read_file(err);
    return result;
  }

  // A one-channel FRF as matio writes it: w (rad/s) and H (1 x 1 x nw, complex).
  fs::path write_frf_mat(const std::string& name, matio_compression compression) {
    const fs::path path = dir_ / name;
    constexpr std::size_t nw = 60;
    std::vector<double> w(nw), re(nw), im(nw);
    for (std::size_t k = 0; k < nw; ++k) {
      w[k] = std::pow(10.0, 0.5 + 3.0 * static_cast<double>(k) / (nw - 1));  // 3 .. 3000 rad/s
      const std::complex<double> s(0.0, w[k]);
      const std::complex<double> g = 1.0 / (s * (0.01 * s + 1.0));
      re[k] = g.real();
      im[k] = g.imag();
    }
    mat_t* mat = Mat_CreateVer(path.string().c_str(), nullptr, MAT_FT_MAT5);
    std::size_t h_dims[3] = {1, 1, nw}, w_dims[2] = {nw, 1};
    mat_complex_split_t split{re.data(), im.data()};
    matvar_t* h = Mat_VarCreate("H", MAT_C_DOUBLE, MAT_T_DOUBLE, 3, h_dims, &split, MAT_F_COMPLEX);
    matvar_t* wv = Mat_VarCreate("w", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, w_dims, w.data(), 0);
    Mat_VarWrite(mat, h, compression);
    Mat_VarWrite(mat, wv, compression);
    Mat_VarFree(h);
    Mat_VarFree(wv);
    Mat_Close(mat);
    return path;
  }

  fs::path truncated_copy(const fs::path& from, double fraction) {
    const std::string bytes = io::read_file(from);
    const fs::path to = dir_ / ("cut_" + std::to_string(static_cast<int>(fraction * 100)) + "_" +
                                from.filename().string());
    std::ofstream(to, std::ios::binary)
        .write(bytes.data(), static_cast<std::streamsize>(bytes.size() * fraction));
    return to;
  }

  std::string fit(const fs::path& frf) {
    return "weights fit --frf " + frf.string() + " --nominal " + model_path("gimbal_nominal.json") +
           " --order 1 --out " + (dir_ / "w1.json").string() + " --report " +
           (dir_ / "fit.json").string();
  }
};

TEST_F(HostileInputCli, TruncatedMatIsRefusedNotReadAsZeros) {
  for (matio_compression compression : {MAT_COMPRESSION_NONE, MAT_COMPRESSION_ZLIB}) {
    const fs::path whole = write_frf_mat("frf.mat", compression);
    for (double fraction : {0.25, 0.5, 0.75, 0.99}) {
      const fs::path cut = truncated_copy(whole, fraction);
      expect_one_line_error(run_limited(fit(cut)), cut.string() + ": variable ");
      EXPECT_NE(run_limited(fit(cut)).err.find("(truncated)"), std::string::npos);
      EXPECT_FALSE(fs::exists(dir_ / "w1.json"));
    }
  }
}

TEST_F(HostileInputCli, CorruptedMatDimensionIsRefusedWithoutAllocating) {
  std::string bytes = io::read_file(write_frf_mat("frf.mat", MAT_COMPRESSION_NONE));
  const std::int32_t dims[3] = {1, 1, 60};
  const std::size_t at = bytes.find(std::string(reinterpret_cast<const char*>(dims), 12));
  ASSERT_NE(at, std::string::npos);
  const std::int32_t huge = 0x7fffffff;  // 2^31 - 1 complex doubles: 34 GB
  std::memcpy(bytes.data() + at + 8, &huge, 4);
  const fs::path corrupt = write("corrupt.mat", "");
  std::ofstream(corrupt, std::ios::binary | std::ios::trunc) << bytes;
  // Under a 2 GB address-space limit: refused from the declared size, nothing allocated.
  expect_one_line_error(run_limited(fit(corrupt)),
                        "dimensions 1 x 1 x 2147483647 declare 2147483647 values");
}

TEST_F(HostileInputCli, YamlAliasBombIsRefused) {
  std::string bomb = "a0: &a0 [x, x, x, x, x, x, x, x, x]\n";
  for (int k = 1; k < 9; ++k) {
    bomb += "a" + std::to_string(k) + ": &a" + std::to_string(k) + " [";
    for (int j = 0; j < 9; ++j) bomb += std::string(j ? ", " : "") + "*a" + std::to_string(k - 1);
    bomb += "]\n";
  }
  const fs::path config = write("bomb.yaml", bomb);
  expect_one_line_error(
      run_limited("dualstage design --config " + config.string() + " --out " +
                  (dir_ / "d").string()),
      "bomb.yaml: line 1, column 5: YAML anchors and aliases (& and *) are not allowed");
}

TEST_F(HostileInputCli, DuplicateJsonKeysAreRefused) {
  // A second "A" would turn this stable model unstable.
  const fs::path model =
      write("dup.json", R"({"A": [[-1]], "B": [[1]], "C": [[1]], "D": [[0]], "A": [[1]]})");
  expect_one_line_error(run_limited("info --model " + model.string()),
                        "dup.json: duplicate key \"A\" in the object at the top level");
  // A second controller block in a configuration.
  const std::string text = io::read_file(fs::path(KESTREL_SOURCE_DIR) / "data/dualstage/default.json");
  const fs::path config = write("dup_config.json", text.substr(0, text.rfind('}')) +
                                                       ", \"controller\": {\"sample_time\": 2e-4}}");
  expect_one_line_error(run_limited("dualstage design --config " + config.string() + " --out " +
                                    (dir_ / "d").string()),
                        "duplicate key \"controller\"");
  const fs::path problem = write("dup_care.json",
                                 R"({"A": [[1]], "B": [[1]], "Q": [[1]], "R": [[1]], "Q": [[0]]})");
  expect_one_line_error(run_limited("care --in " + problem.string()),
                        "dup_care.json: duplicate key \"Q\"");
}

TEST_F(HostileInputCli, HugeDeclaredSizesAreRefusedAtOnce) {
  for (const char* m : {"1000000000000", "100000000"}) {
    const fs::path model = write("huge.json", std::string(R"({"A":[],"B":[],"C":[],"D":[],"n":0,"m":)") +
                                                  m + R"(,"p":0})");
    expect_one_line_error(run_limited("info --model " + model.string(), 500'000),
                          std::string("huge.json: m: ") + m + " declared, but B and D are empty");
  }
}

TEST_F(HostileInputCli, NearMissKeysAreRefusedNamingTheKnownKey) {
  const fs::path ts = write("ts.json", R"({"A": [[0.5]], "B": [[1]], "C": [[1]], "D": [[0]], "TS": 0.1})");
  expect_one_line_error(run_limited("info --model " + ts.string()),
                        "TS: unknown field; did you mean \"Ts\"?");
  const fs::path ncon = write("ncon.json", R"({"A": [[-1]], "B": [[1, 1]], "C": [[1], [1]],
    "D": [[0, 0], [0, 0]], "NCON": 1, "nmeas": 1})");
  expect_one_line_error(run_limited("info --model " + ncon.string()),
                        "NCON: unknown field; did you mean \"ncon\"?");
}

TEST_F(HostileInputCli, UsageErrorsExitOneAsDocumented) {
  expect_one_line(run("info --no-such-option"), 1, "kestrel: ");
  expect_one_line(run("info"), 1, "--model is required");
  expect_one_line(run("no-such-command"), 1, "kestrel: ");
  expect_one_line(run("freqresp --model " + model_path("gimbal_nominal.json") + " --format x"), 1,
                  "--format");
  EXPECT_EQ(run("--help").exit_code, 0);
  EXPECT_EQ(run("--version").exit_code, 0);
  const RunResult help = run("info --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("Exit status: 0 success; 1 invalid input, usage error"), std::string::npos)
      << help.out;
}

TEST_F(HostileInputCli, OutOfMemoryIsOneLineNamingTheInput) {
  // A valid 1500-state model (2.25 million entries, 9 MB) under an address-space limit just
  // above what a small model needs: the JSON tree cannot be built.
  std::string row = "[0.5";
  for (int j = 1; j < 1500; ++j) row += ",0.5";
  row += "]";
  std::string a = "[" + row;
  for (int i = 1; i < 1500; ++i) a += "," + row;
  a += "]";
  const fs::path big = write("big.json", R"({"A":)" + a + R"(,"B":[],"C":[],"D":[],"m":0,"p":0})");
  // The smallest limit (in steps of 16 MiB) at which the small model's info runs.
  long limit = 0;
  for (long kib = 64 * 1024; kib <= 2048 * 1024; kib += 16 * 1024) {
    if (run_limited("info --model " + model_path("gimbal_nominal.json"), kib).exit_code == 0) {
      limit = kib;
      break;
    }
  }
  ASSERT_GT(limit, 0);
  const RunResult r = run_limited("info --model " + big.string(), limit + 32 * 1024);
  expect_one_line_error(r, "kestrel info: out of memory");
  EXPECT_NE(r.err.find("--model " + big.string()), std::string::npos) << r.err;
}

}  // namespace
}  // namespace kestrel
