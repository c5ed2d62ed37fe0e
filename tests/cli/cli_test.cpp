// Runs the kestrel executable as a user would and checks outputs, exit codes and the
// one-line error contract.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <complex>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "cli_fixture.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/csv_table.hpp"
#include "kestrel/io/model_json.hpp"
#include "test_support.hpp"

namespace kestrel {
namespace {

namespace fs = std::filesystem;

TEST_F(Cli, InfoDescribesTheBundledGimbal) {
  const RunResult r = run("info --model " + model_path("gimbal_nominal.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto info = io::parse_json(r.out);
  EXPECT_EQ(info["n"], 2);
  EXPECT_EQ(info["inputs"][0], "umy");
  EXPECT_EQ(info["stable"], false);  // the integrator
  EXPECT_EQ(info["minimal"], true);
  EXPECT_EQ(info["controllable_dimension"], 2);
  EXPECT_NEAR(info["poles"][0]["re"].get<double>(), -1.2, 1e-12);
}

TEST_F(Cli, InfoReadsCompleibPlants) {
  KESTREL_REQUIRE_SHARED(path, "compleib/json/AC1.json");
  const RunResult r = run("info --model " + path.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto info = io::parse_json(r.out);
  EXPECT_EQ(info["format"], "compleib");
  EXPECT_EQ(info["n"], 5);
  EXPECT_EQ(info["m"], 6);  // nw + nu
  EXPECT_EQ(info["partition"]["ncon"], 3);
  EXPECT_EQ(info["partition"]["nmeas"], 3);
}

TEST_F(Cli, FreqrespMatchesTheClosedForm) {
  const fs::path out = dir_ / "bode.csv";
  const RunResult r =
      run("freqresp --model " + model_path("gimbal_nominal.json") +
          " --wmin 0.1 --wmax 1000 --points 50 --format reim --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::CsvTable table = io::read_csv_table(out);
  ASSERT_EQ(table.values.rows(), 50);
  for (Index k = 0; k < 50; ++k) {
    const double w = table.values(k, table.column("w_rad_s"));
    const std::complex<double> s(0.0, w);
    const std::complex<double> expected = 2.0 / (s * (s + 1.2));
    const std::complex<double> got(table.values(k, table.column("theta_umy_re")),
                                   table.values(k, table.column("theta_umy_im")));
    EXPECT_LT(std::abs(got - expected), 1e-12 * std::abs(expected)) << "w = " << w;
    EXPECT_NEAR(table.values(k, table.column("freq_hz")), w / (2 * std::numbers::pi), 1e-12 * w);
  }
}

TEST_F(Cli, BodePhaseIsUnwrappedAcrossTheResonance) {
  const RunResult r = run("freqresp --model " + model_path("gimbal_measured.json") +
                          " --wmin 1 --wmax 1e5 --points 400");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::CsvTable table = io::parse_csv_table(r.out);
  const Index phase = table.column("theta_umy_phase_deg");
  for (Index k = 1; k < table.values.rows(); ++k) {
    EXPECT_LT(std::abs(table.values(k, phase) - table.values(k - 1, phase)), 180.0);
  }
  // Double integrator-like at high frequency: -180 degrees after the pair returns the phase.
  EXPECT_NEAR(table.values(table.values.rows() - 1, phase), -180.0, 2.0);
}

TEST_F(Cli, C2dThenD2cRoundTrips) {
  const fs::path discrete = dir_ / "d.json", back = dir_ / "c.json";
  ASSERT_EQ(
      run("c2d --model " + model_path("msl_nominal.json") + " --ts 1e-4 --out " + discrete.string())
          .exit_code,
      0);
  ASSERT_EQ(run("d2c --model " + discrete.string() + " --out " + back.string()).exit_code, 0);
  const auto original = io::read_model(model_path("msl_nominal.json")).model;
  const auto d = io::read_model(discrete).model;
  const auto c = io::read_model(back).model;
  EXPECT_DOUBLE_EQ(d.sample_time(), 1e-4);
  EXPECT_LT(testing::relative_difference(c.A(), original.A()), 1e-9);
  EXPECT_LT(testing::relative_difference(c.B(), original.B()), 1e-9);
  EXPECT_EQ(c.input_names(), original.input_names());
}

TEST_F(Cli, StepOfTheLensSettlesAtTheDcGain) {
  const RunResult r = run("step --model " + model_path("msl_nominal.json") + " --tfinal 0.05");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::CsvTable table = io::parse_csv_table(r.out);
  const double wf = 2 * std::numbers::pi * 150;
  // theta_f / uf at DC = Ag Af / wf^2.
  EXPECT_NEAR(table.values(table.values.rows() - 1, 1), 20.0 * 44.41 / (wf * wf), 1e-9);
}

TEST_F(Cli, LsimReadsInputsByName) {
  const fs::path input = write("u.csv", "t,umy\n0,1\n0.5,1\n1,1\n1.5,1\n2,1\n");
  const RunResult r = run("lsim --model " + model_path("gimbal_nominal.json") + " --input " +
                          input.string() + " --x0 0.5,0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::CsvTable table = io::parse_csv_table(r.out);
  // theta(t) = 0.5 + (2/1.2) (t - (1 - e^{-1.2 t}) / 1.2) for a unit step.
  for (Index k = 0; k < table.values.rows(); ++k) {
    const double t = table.values(k, 0);
    const double expected = 0.5 + (2.0 / 1.2) * (t - (1.0 - std::exp(-1.2 * t)) / 1.2);
    EXPECT_NEAR(table.values(k, 1), expected, 1e-12);
  }
}

TEST_F(Cli, BadInputGivesOneLineAndWritesNothing) {
  const fs::path out = dir_ / "never.csv";
  expect_one_line_error(run("info --model " + (dir_ / "missing.json").string()), "missing.json");
  const fs::path ragged =
      write("ragged.json", R"({"A": [[1, 2], [3]], "B": [[1], [1]], "C": [[1, 0]], "D": [[0]]})");
  expect_one_line_error(run("freqresp --model " + ragged.string() + " --out " + out.string()),
                        "A: row 1 has 1 entries, expected 2 (ragged matrix)");
  const fs::path malformed = write("bad.json", "{\"A\": [[1]],\n\"B\": ");
  expect_one_line_error(run("poles --model " + malformed.string()), "malformed JSON");
  const fs::path negative =
      write("ts.json", R"({"A": [[0.5]], "B": [[1]], "C": [[1]], "D": [[0]], "Ts": -1})");
  expect_one_line_error(run("info --model " + negative.string()), "Ts: expected 0 (continuous)");
  expect_one_line_error(
      run("c2d --model " + model_path("msl_nominal.json") + " --ts -1 --out " + out.string()),
      "Ts");
  const fs::path grid = write("grid.csv", "w_rad_s\n1\n3\n2\n");
  expect_one_line_error(run("freqresp --model " + model_path("msl_nominal.json") + " --grid " +
                            grid.string() + " --out " + out.string()),
                        "increasing");
  expect_one_line_error(run("freqresp --model " + model_path("msl_nominal.json") +
                            " --wmin 10 --wmax 1 --out " + out.string()),
                        "w");
  const fs::path u = write("u.csv", "t,umy\n0,1\n0.5,1\n1.1,1\n");
  expect_one_line_error(run("lsim --model " + model_path("gimbal_nominal.json") + " --input " +
                            u.string() + " --out " + out.string()),
                        "uniform");
  EXPECT_FALSE(fs::exists(out));
  const RunResult usage = run("freqresp --no-such-option");
  EXPECT_EQ(usage.exit_code, 1);  // usage errors exit 1 like other bad input (README)
  EXPECT_EQ(std::count(usage.err.begin(), usage.err.end(), '\n'), 1) << usage.err;
}

TEST_F(Cli, EverySubcommandHasHelp) {
  for (const char* command :
       {"info", "poles", "zeros", "freqresp", "c2d", "d2c", "norm", "lsim", "step"}) {
    const RunResult r = run(std::string(command) + " --help");
    EXPECT_EQ(r.exit_code, 0) << command;
    EXPECT_NE(r.out.find("--model"), std::string::npos) << command;
  }
}

}  // namespace
}  // namespace kestrel

namespace kestrel {
namespace {

TEST_F(Cli, StaticGainsAndUnboundedNormsStayValidJson) {
  const fs::path gain = write("gain.json", R"({"A": [], "B": [], "C": [], "D": [[2, 0], [0, 3]]})");
  const RunResult info = run("info --model " + gain.string());
  ASSERT_EQ(info.exit_code, 0) << info.err;
  EXPECT_EQ(io::parse_json(info.out)["n"], 0);
  const RunResult norm = run("norm --h2 --model " + gain.string());
  ASSERT_EQ(norm.exit_code, 0) << norm.err;
  EXPECT_EQ(io::parse_json(norm.out)["h2"], "inf");  // continuous, D != 0
  const RunResult lens = run("norm --h2 --model " + model_path("msl_nominal.json"));
  ASSERT_EQ(lens.exit_code, 0) << lens.err;
  // ||Ag Af / (s^2 + 2 d wf s + wf^2)||_2 = Ag Af / sqrt(4 d wf^3).
  const double wf = 2 * std::numbers::pi * 150, d = 0.7;
  EXPECT_NEAR(io::parse_json(lens.out)["h2"].get<double>(),
              20.0 * 44.41 / std::sqrt(4 * d * wf * wf * wf), 1e-12);
}

}  // namespace
}  // namespace kestrel

namespace kestrel {
namespace {

TEST_F(Cli, FreqrespOnACompleibPlantCoversEveryChannel) {
  KESTREL_REQUIRE_SHARED(path, "compleib/json/HE1.json");
  const RunResult r = run("freqresp --model " + path.string() + " --format reim --points 30");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::CsvTable table = io::parse_csv_table(r.out);
  const io::ModelFile plant = io::read_model(path);
  const Index channels = plant.model.num_inputs() * plant.model.num_outputs();
  EXPECT_EQ(table.values.rows(), 30);
  EXPECT_EQ(table.values.cols(), 2 + 2 * channels + 1);  // w, Hz, re/im per channel, near_pole
  // Spot-check one channel (z1 <- u1) against a dense solve at every frequency.
  const Index re = table.column("z1_u1_re"), im = table.column("z1_u1_im");
  const Index u1 = plant.model.num_inputs() - plant.partition->ncon;
  for (Index k = 0; k < table.values.rows(); ++k) {
    const double w = table.values(k, 0);
    const ComplexMatrix resolvent =
        (Complex(0.0, w) *
             ComplexMatrix::Identity(plant.model.num_states(), plant.model.num_states()) -
         plant.model.A().cast<Complex>())
            .partialPivLu()
            .solve(plant.model.B().col(u1).cast<Complex>());
    const Complex expected =
        (plant.model.C().row(0).cast<Complex>() * resolvent)(0, 0) + plant.model.D()(0, u1);
    const Complex got(table.values(k, re), table.values(k, im));
    EXPECT_LT(std::abs(got - expected), 1e-10 * std::max(1.0, std::abs(expected))) << "w = " << w;
  }
}

}  // namespace
}  // namespace kestrel

namespace kestrel {
namespace {

TEST_F(Cli, HinfnormOfTheLensResonanceMatchesTheClosedForm) {
  const RunResult r = run("hinfnorm --model " + model_path("msl_nominal.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto result = io::parse_json(r.out);
  EXPECT_EQ(result["status"], "ok");
  // zeta = 0.7 < 1/sqrt(2): the peak is (Ag Af / wf^2) / (2 zeta sqrt(1 - zeta^2)) at
  // wf sqrt(1 - 2 zeta^2).
  const double wf = 2 * std::numbers::pi * 150, zeta = 0.7;
  const double dc = 20.0 * 44.41 / (wf * wf);
  EXPECT_NEAR(result["norm"].get<double>(), dc / (2 * zeta * std::sqrt(1 - zeta * zeta)),
              1e-9 * dc);
  EXPECT_NEAR(result["peak_frequency"].get<double>(), wf * std::sqrt(1 - 2 * zeta * zeta),
              1e-3 * wf);
  const RunResult integrator = run("hinfnorm --model " + model_path("gimbal_nominal.json"));
  ASSERT_EQ(integrator.exit_code, 0) << integrator.err;
  EXPECT_EQ(io::parse_json(integrator.out)["norm"], "inf");
  EXPECT_EQ(io::parse_json(integrator.out)["status"], "pole_on_boundary");
}

TEST_F(Cli, HinfnormOfCompleibP11MatchesTheReference) {
  KESTREL_REQUIRE_SHARED(path, "compleib/json/AGS.json");
  const RunResult r = run("hinfnorm --p11 --model " + path.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // docs/algorithms.md section 3: AB13DD gives 8.182027455 at w = 0.
  EXPECT_NEAR(io::parse_json(r.out)["norm"].get<double>(), 8.182027455, 1e-8);
}

TEST_F(Cli, WeightsPerfBuildsTheSeedW2) {
  const fs::path out = dir_ / "w2.json";
  const RunResult r = run("weights perf --ms 1.5 --wb 50.24 --a 0.01 --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto w2 = io::read_model(out).model;
  ASSERT_EQ(w2.num_states(), 1);
  // W2(0) = wb / (wb A) = 1/A; W2(inf) = 1/Ms; pole at -wb A.
  EXPECT_NEAR((w2.D() - w2.C() * w2.A().inverse() * w2.B())(0, 0), 100.0, 1e-9);
  EXPECT_NEAR(w2.D()(0, 0), 1 / 1.5, 1e-15);
  EXPECT_NEAR(w2.A()(0, 0), -50.24 * 0.01, 1e-12);
  expect_one_line_error(run("weights perf --ms 0.5 --wb 50 --a 0.01 --out " + out.string() + "x"),
                        "");
  EXPECT_FALSE(fs::exists(dir_ / "w2.jsonx"));
}

}  // namespace
}  // namespace kestrel

namespace kestrel {
namespace {

TEST_F(Cli, WeightsFitCertifiesW1OnTheBundledGimbalData) {
  const fs::path weight = dir_ / "w1.json", report = dir_ / "w1.report.json";
  const std::string data = (fs::path(KESTREL_SOURCE_DIR) / "data" / "frf").string();
  const RunResult r =
      run("weights fit --frf " + data + "/gimbal_run1.csv --frf " + data +
          "/gimbal_run2.csv --nominal " + model_path("gimbal_nominal.json") +
          " --max-order 4 --out " + weight.string() + " --report " + report.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto fit = io::parse_json(io::read_file(report));
  EXPECT_EQ(fit["certified"], true);
  EXPECT_GE(fit["min_margin_db"].get<double>(), 0.0);
  EXPECT_LE(fit["order"].get<int>(), 4);
  const auto w1 = io::read_model(weight).model;
  EXPECT_EQ(w1.num_states(), fit["order"].get<Index>());
  // A missing FRF file fails before anything is written.
  const fs::path never = dir_ / "never.json";
  expect_one_line_error(run("weights fit --frf " + (dir_ / "none.csv").string() + " --nominal " +
                            model_path("gimbal_nominal.json") + " --out " + never.string()),
                        "none.csv");
  EXPECT_FALSE(fs::exists(never));
}

TEST_F(Cli, DualstageDesignWritesADesignThatReadsBack) {
  const RunResult r = run("dualstage design --out " + (dir_ / "design").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The bundled design's optimum (a regression pin). 0.000379477 with the W1 fit before issue
  // 23 and rho (4, 37); the tighter certified W1 (gimbal order 2, mean excess 1.93 dB) with rho
  // (7.7, 34.6), re-chosen by rho: auto for the same bandwidths, gives 0.000580995.
  EXPECT_NE(r.out.find("gamma_opt 0.000580995"), std::string::npos) << r.out;
  for (const char* name :
       {"design.json", "W1.json", "W2.json", "augmented.json", "summary.json", "closed_loop.csv"})
    EXPECT_TRUE(fs::exists(dir_ / "design" / name)) << name;
  const nlohmann::json summary =
      nlohmann::json::parse(io::read_file(dir_ / "design" / "summary.json"));
  EXPECT_NEAR(summary["closed_loop"]["overall_bandwidth_hz"].get<double>(), 103.0, 1.5);
  EXPECT_TRUE(summary["robustness"]["stable_on_measured"].get<bool>());
  // The augmented plant is a model every other command reads.
  const RunResult info = run("info --model " + (dir_ / "design" / "augmented.json").string());
  EXPECT_EQ(info.exit_code, 0) << info.err;
}

TEST_F(Cli, DualstageDesignRejectsABadConfigurationAndWritesNothing) {
  const fs::path config = write("bad.json", R"({"plant": {"gimbal": {"inertia": -0.05}}})");
  const RunResult r =
      run("dualstage design --config " + config.string() + " --out " + (dir_ / "out").string());
  expect_one_line_error(r, "plant.gimbal.inertia");
  EXPECT_FALSE(fs::exists(dir_ / "out"));
  const fs::path typo = write("typo.json", R"({"weights": {"rho_gimabl": 8}})");
  expect_one_line_error(
      run("dualstage design --config " + typo.string() + " --out " + (dir_ / "out").string()),
      "weights.rho_gimabl: unknown field");
  const fs::path truncated = write("truncated.json", R"({"weights": {"source": "biq)");
  expect_one_line_error(
      run("dualstage design --config " + truncated.string() + " --out " + (dir_ / "out").string()),
      "truncated.json");
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

TEST_F(Cli, CodegenWritesAModuleAndRejectsBadRequests) {
  const std::string model = model_path("msl_nominal.json");
  const RunResult r =
      run("codegen --model " + model + " --ts 1e-4 --name lens --precision float --out " +
          (dir_ / "gen").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string header = io::read_file(dir_ / "gen" / "lens.hpp");
  EXPECT_NE(header.find("using lens_real = float;"), std::string::npos);
  EXPECT_NE(header.find("static_assert(sizeof(float) == 4"), std::string::npos);
  // Same request, same bytes.
  ASSERT_EQ(run("codegen --model " + model + " --ts 1e-4 --name lens --precision float --out " +
                (dir_ / "gen2").string())
                .exit_code,
            0);
  EXPECT_EQ(io::read_file(dir_ / "gen2" / "lens.cpp"), io::read_file(dir_ / "gen" / "lens.cpp"));
  expect_one_line_error(run("codegen --model " + model + " --out " + (dir_ / "bad").string()),
                        "expected a discrete model");
  expect_one_line_error(
      run("codegen --model " + model + " --ts 1e-4 --name 9lives --out " + (dir_ / "bad").string()),
      "name: expected a C identifier");
  expect_one_line_error(run("codegen --model " + model +
                            " --ts 1e-4 --y-min 1,2 --y-max 3,4 --out " + (dir_ / "bad").string()),
                        "output limits");
  EXPECT_FALSE(fs::exists(dir_ / "bad"));
}

TEST_F(Cli, CodegenFromADualstageDesign) {
  ASSERT_EQ(run("dualstage design --out " + (dir_ / "design").string()).exit_code, 0);
  const RunResult r = run("codegen --design " + (dir_ / "design" / "design.json").string() +
                          " --name isp --out " + (dir_ / "gen").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string source = io::read_file(dir_ / "gen" / "isp.cpp");
  EXPECT_NE(source.find("std::tanh"), std::string::npos);  // the adaptive law
  expect_one_line_error(run("codegen --design " + (dir_ / "missing.json").string() + " --out " +
                            (dir_ / "bad").string()),
                        "missing.json");
  expect_one_line_error(run("codegen --out " + (dir_ / "bad").string()), "give --design");
  EXPECT_FALSE(fs::exists(dir_ / "bad"));
}

}  // namespace
}  // namespace kestrel
