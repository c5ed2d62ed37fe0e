// kestrel care on the badly scaled problem of the trust report: the stabilizing gain with status
// ok and the new certificate fields, and --refine on auto.
#include <gtest/gtest.h>

#include "cli_fixture.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel {
namespace {

class RiccatiTrustCli : public Cli {};

constexpr const char* kBadlyScaled =
    R"({"A":[[1e-6,0],[0,-1]],"B":[[1e-8],[1]],"Q":[[1,0],[0,1]],"R":[[1]]})";

// Before: status ok, relative_residual 2.5e-17, K = [200.007, 2.2e-5]. The stabilizing gain is
// [282.846165, 0.414212734] (long-double Newton, tests/solvers/riccati_scaling_test.cpp).
TEST_F(RiccatiTrustCli, BadlyScaledCareReturnsTheStabilizingGain) {
  const std::string in = write("p.json", kBadlyScaled).string();
  for (const std::string flags : {"", " --refine"}) {
    const RunResult r = run("care --in " + in + flags);
    ASSERT_EQ(r.exit_code, 0) << flags << ": " << r.err;
    const auto result = io::parse_json(r.out);
    EXPECT_EQ(result["status"], "ok") << flags;
    const Matrix K = io::matrix_from_json(result["K"], "K", 1, 2);
    EXPECT_NEAR(K(0, 0), 282.846165, 1e-5 * 282.846165) << flags;
    EXPECT_NEAR(K(0, 1), 0.414212734, 1e-6) << flags;
    EXPECT_TRUE(result["balanced"].get<bool>());
    EXPECT_LE(result["componentwise_residual"].get<double>(), 1e-10);
    EXPECT_LE(result["gain_error_bound"].get<double>(), 1e-8);
    EXPECT_NE(result["method"].get<std::string>(), "sda") << "the doubling's X is 1e-7 off";
  }
}

// --method sda alone keeps the doubling's X, and its certificate says how far off the gain is.
TEST_F(RiccatiTrustCli, DoublingAloneReportsItsGainError) {
  const std::string in = write("p.json", kBadlyScaled).string();
  const RunResult r = run("care --in " + in + " --method sda");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto result = io::parse_json(r.out);
  const Matrix K = io::matrix_from_json(result["K"], "K", 1, 2);
  const double error = std::abs(K(0, 0) - 282.846165122) / 282.846165122;
  EXPECT_GE(result["gain_error_bound"].get<double>(), 0.3 * error);
  EXPECT_GE(result["componentwise_residual"].get<double>(), 1e-9);
}

}  // namespace
}  // namespace kestrel
