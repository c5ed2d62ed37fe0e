// Extreme-scale LTI commands run as a user would (issue 18): each either prints the right
// answer or fails with one line naming the overflow and exit status 1, never a NaN with 0.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "cli_fixture.hpp"
#include "kestrel/io/csv_table.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

class ExtremeScaleCli : public Cli {
 protected:
  // x' = a x + b u, y = c x (continuous).
  std::string scalar_model(const std::string& name, const std::string& a, const std::string& b,
                           const std::string& c) {
    return write(name,
                 "{\"A\": [[" + a + "]], \"B\": [[" + b + "]], \"C\": [[" + c + "]], \"D\": [[0]]}")
        .string();
  }
};

TEST_F(ExtremeScaleCli, NormOfAnOverflowingH2NormIsOneLineNotZero) {
  // Issue 18: h2 = 0 with "Lyapunov relative residual -nan". True value 1e462 / sqrt(2).
  const std::string model = scalar_model("huge.json", "-1e308", "1e308", "1e308");
  const fs::path out = dir_ / "h2.json";
  const RunResult r = run("norm --h2 --model " + model + " --out " + out.string());
  expect_one_line_error(r, "the H2 norm 7.07e461 overflows a double");
  EXPECT_FALSE(fs::exists(out));
  // The same pole with B = C = 1e100 has the representable norm 1e200 / sqrt(2e308) = 7.07e45.
  const RunResult ok =
      run("norm --h2 --model " + scalar_model("big.json", "-1e308", "1e100", "1e100"));
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const auto result = io::parse_json(ok.out);
  EXPECT_EQ(result["status"], "ok");
  EXPECT_NEAR(result["h2"].get<double>() / (1e46 / std::sqrt(2.0)), 1.0, 8 * kEps);
}

TEST_F(ExtremeScaleCli, ZohOfAStiffPoleKeepsItsDcGain) {
  // Issue 18: Bd was 0.996 at a = 1e15 and 6.6e-112 at a = 1e20; 1 - e^{-a Ts} = 1.
  for (const std::string a : {"1e15", "1e20"}) {
    const RunResult r = run("c2d --ts 1 --model " + scalar_model("stiff.json", "-" + a, a, "1"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto model = io::parse_json(r.out);
    EXPECT_EQ(model["A"][0][0].get<double>(), 0.0) << a;
    EXPECT_NEAR(model["B"][0][0].get<double>(), 1.0, 4 * kEps) << a;
  }
  // An unstable pole over a long step: e^{1000} is no double.
  const fs::path out = dir_ / "d.json";
  expect_one_line_error(run("c2d --ts 1000 --out " + out.string() + " --model " +
                            scalar_model("unstable.json", "1", "1", "1")),
                        "overflows");
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(ExtremeScaleCli, LsimWithAHugeStepIsExactAndOverflowIsOneLine) {
  // Issue 18: a 1e308 step printed -nan with exit 0. x' = -x + u, u = 1: y(1e308) = 1.
  const fs::path u = write("u.csv", "t,u1\n0,1\n1e308,1\n");
  const RunResult r =
      run("lsim --model " + scalar_model("lag.json", "-1", "1", "1") + " --input " + u.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::CsvTable table = io::parse_csv_table(r.out);
  ASSERT_EQ(table.values.rows(), 2);
  EXPECT_EQ(table.values(1, 0), 1e308);
  EXPECT_NEAR(table.values(1, 1), 1.0, 4 * kEps);
  // x' = x + u over 1000 s: e^{1000} overflows; one line, exit 1, no file.
  const fs::path out = dir_ / "y.csv";
  const fs::path long_u = write("long.csv", "t,u1\n0,1\n1000,1\n");
  expect_one_line_error(run("lsim --model " + scalar_model("unstable.json", "1", "1", "1") +
                            " --input " + long_u.string() + " --out " + out.string()),
                        "overflows");
  EXPECT_FALSE(fs::exists(out));
  // step of the same model over 1000 s in 1001 samples overflows at t = 710.
  expect_one_line_error(
      run("step --tfinal 1000 --model " + scalar_model("unstable.json", "1", "1", "1") + " --out " +
          out.string()),
      "step: the response overflows a double at sample 710");
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace kestrel
