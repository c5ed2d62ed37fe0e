// Extreme-scale hinfnorm and freqresp run as a user would (issue 18): the right answer, or one
// line naming the overflow with exit status 1.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "cli_fixture.hpp"
#include "kestrel/io/csv_table.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel {
namespace {

class ExtremeScaleMoreCli : public Cli {
 protected:
  std::string huge_lag() {
    return write("huge.json", R"({"A": [[-1e308]], "B": [[1e308]], "C": [[1e308]], "D": [[0]]})")
        .string();
  }
};

TEST_F(ExtremeScaleMoreCli, HinfnormOfAHugeLagIsItsDcGain) {
  // Was "pole -1e+308 lies on the imaginary axis (distance 1e+308 <= inf)".
  const RunResult r = run("hinfnorm --model " + huge_lag());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto result = io::parse_json(r.out);
  EXPECT_EQ(result["status"], "ok");
  EXPECT_NEAR(result["norm"].get<double>() / 1e308, 1.0, 1e-9);
  EXPECT_EQ(result["peak_frequency"].get<double>(), 0.0);
  // Poles 300 decades apart: G = 1/(s + 1e300) + 1/(s + 1), norm 1 at w = 0.
  const std::string two = write("two.json", R"({"A": [[-1e300, 0], [0, -1]], "B": [[1], [1]],
                                                "C": [[1, 1]], "D": [[0]]})")
                              .string();
  const RunResult r2 = run("hinfnorm --model " + two);
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_NEAR(io::parse_json(r2.out)["norm"].get<double>(), 1.0, 1e-9);
  // 1e400 is no double.
  const std::string over =
      write("over.json", R"({"A": [[-1]], "B": [[1e200]], "C": [[1e200]], "D": [[0]]})").string();
  expect_one_line_error(run("hinfnorm --model " + over), "overflows a double");
}

TEST_F(ExtremeScaleMoreCli, FreqrespAtAHugeFrequencyIsFinite) {
  // Was -inf dB with near_pole = 1. |G(j 1e308)| = 1e616 / |1e308 + j 1e308| = 1e308 / sqrt 2.
  const RunResult r =
      run("freqresp --model " + huge_lag() + " --wmin 1e306 --wmax 1e308 --points 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::CsvTable table = io::parse_csv_table(r.out);
  ASSERT_EQ(table.values.rows(), 3);
  const auto value = [&](Index k, const char* name) { return table.values(k, table.column(name)); };
  for (Index k = 0; k < 3; ++k) {
    const double w = std::pow(10.0, 306.0 + double(k));
    const double expected = 20.0 * (308.0 - std::log10(std::hypot(1.0, w / 1e308)));
    EXPECT_NEAR(value(k, "y1_u1_mag_db"), expected, 1e-9) << w;
    EXPECT_NEAR(value(k, "y1_u1_phase_deg"), -std::atan2(w, 1e308) * 180.0 / 3.141592653589793,
                1e-9);
    EXPECT_EQ(value(k, "near_pole"), 0.0);
  }
  const fs::path out = dir_ / "fr.csv";
  const std::string over =
      write("over.json", R"({"A": [[-1]], "B": [[1e200]], "C": [[1e200]], "D": [[0]]})").string();
  expect_one_line_error(
      run("freqresp --model " + over + " --wmin 1 --wmax 10 --points 2 --out " + out.string()),
      "overflows a double");
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace kestrel
