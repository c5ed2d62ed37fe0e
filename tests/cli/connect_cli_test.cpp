// kestrel connect, kestrel augw and hinfsyn --controller-out, run as a user would: the written
// models against the library's own constructions, the plant of augw through hinfsyn and its
// controller through freqresp, c2d and codegen --model; .mat models wherever a model is read;
// bad input is one line, exit status 1 and no file.
#include <gtest/gtest.h>
#include <matio.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "cli_fixture.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/transfer_function.hpp"
#include "test_support.hpp"

namespace kestrel {
namespace {

namespace fs = std::filesystem;

// G = 1 / (s^2 + 0.4 s + 1) as JSON.
const char* kPlant = R"({"A": [[0, 1], [-1, -0.4]], "B": [[0], [1]], "C": [[1, 0]], "D": [[0]]})";

class ConnectCli : public Cli {
 protected:
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // Writes a model as a v5 .mat file with matio.
  void write_mat(const std::string& name, const lti::StateSpace& sys) {
    mat_t* mat = Mat_CreateVer(path(name).c_str(), nullptr, MAT_FT_MAT5);
    ASSERT_NE(mat, nullptr);
    auto put = [&](const char* variable, Matrix M) {
      std::size_t dims[2] = {static_cast<std::size_t>(M.rows()), static_cast<std::size_t>(M.cols())};
      matvar_t* var = Mat_VarCreate(variable, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, M.data(), 0);
      EXPECT_EQ(Mat_VarWrite(mat, var, MAT_COMPRESSION_ZLIB), 0);
      Mat_VarFree(var);
    };
    put("A", sys.A());
    put("B", sys.B());
    put("C", sys.C());
    put("D", sys.D());
    Mat_Close(mat);
  }
};

double max_response_difference(const lti::StateSpace& a, const lti::StateSpace& b) {
  double worst = 0.0;
  for (int k = 0; k < 30; ++k) {
    const Complex s(0.0, std::pow(10.0, -2.0 + 4.0 * k / 29.0));
    auto eval = [&](const lti::StateSpace& g) {
      ComplexMatrix M = -g.A().cast<Complex>();
      M.diagonal().array() += s;
      ComplexMatrix G = g.D().cast<Complex>();
      if (g.num_states() > 0)
        G += g.C().cast<Complex>() * M.partialPivLu().solve(g.B().cast<Complex>());
      return G;
    };
    worst = std::max(worst, testing::relative_difference(eval(a), eval(b)));
  }
  return worst;
}

TEST_F(ConnectCli, FeedbackLoopFromYamlMatchesTheLibraryFeedback) {
  write("G.json", kPlant);
  const lti::StateSpace G = io::read_model(path("G.json")).model;
  // The controller from a .mat file, the prefilter inline: K = (2 s + 1) / (s + 3).
  const lti::StateSpace K = lti::transfer_function((Vector(2) << 2.0, 1.0).finished(),
                                                   (Vector(2) << 1.0, 3.0).finished());
  write_mat("K.mat", K);
  write("sys.yaml", R"(# unity feedback with a prefilter
inputs: r
outputs: [y, e]
blocks:
  - {name: G, model: G.json, inputs: u, outputs: y}
  - {name: K, model: K.mat, inputs: e, outputs: u}
  - name: F
    tf: {num: [1], den: [0.1, 1]}
    inputs: r
    outputs: rf
sums:
  - e = rf - y
)");
  const RunResult r = run("connect --config " + path("sys.yaml") + " --out " + path("P.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary["states_before"], 4);
  EXPECT_EQ(summary["states_after"], 4);
  const io::ModelFile P = io::read_model(path("P.json"));
  EXPECT_EQ(P.model.input_names(), std::vector<std::string>{"r"});
  EXPECT_EQ(P.model.output_names(), (std::vector<std::string>{"y", "e"}));
  EXPECT_FALSE(P.partition.has_value());
  const lti::StateSpace F = lti::transfer_function(Vector::Ones(1), (Vector(2) << 0.1, 1.0).finished());
  const lti::StateSpace I = lti::StateSpace::gain(Matrix::Identity(1, 1));
  EXPECT_LT(max_response_difference(lti::select(P.model, {0}, {0}), lti::feedback(G * K, I) * F),
            1e-10);
  EXPECT_LT(max_response_difference(lti::select(P.model, {1}, {0}), lti::feedback(I, G * K) * F),
            1e-10);
}

TEST_F(ConnectCli, GeneralizedPlantCarriesItsPartitionToHinfsyn) {
  // z = [W e; u], y = e, e = w - G u: the mixed-sensitivity plant written as connect blocks.
  write("G.json", kPlant);
  write("sys.json", R"({
  "inputs": ["w", "u"], "outputs": ["z1", "z2", "e"],
  "blocks": [
    {"name": "G", "model": "G.json", "inputs": "u", "outputs": "y"},
    {"name": "W1", "tf": {"num": [0.5, 1], "den": [1, 0.01]}, "inputs": "e", "outputs": "z1"},
    {"name": "W2", "gain": 0.1, "inputs": "u", "outputs": "z2"}
  ],
  "sums": ["e = w - y"],
  "ncon": 1, "nmeas": 1
})");
  const RunResult r = run("connect --config " + path("sys.json") + " --out " + path("P.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const io::ModelFile P = io::read_model(path("P.json"));
  ASSERT_TRUE(P.partition.has_value());
  EXPECT_EQ(P.partition->ncon, 1);
  EXPECT_EQ(P.partition->nmeas, 1);
  // The same plant from augw: identical frequency response.
  write("W1.json", R"({"A": [[-0.01]], "B": [[1]], "C": [[0.995]], "D": [[0.5]]})");
  write("W2.json", R"({"A": [], "B": [], "C": [], "D": [[0.1]]})");
  const RunResult a = run("augw --plant " + path("G.json") + " --w1 " + path("W1.json") +
                          " --w2 " + path("W2.json") + " --out " + path("Pa.json"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const io::ModelFile Pa = io::read_model(path("Pa.json"));
  EXPECT_EQ(Pa.model.num_states(), 3);
  EXPECT_LT(max_response_difference(P.model, Pa.model), 1e-10);
  const RunResult h = run("hinfsyn --in " + path("P.json") + " --out " + path("R.json"));
  EXPECT_EQ(h.exit_code, 0) << h.err;
}

TEST_F(ConnectCli, AugwPlantThroughHinfsynAndTheControllerThroughFreqrespC2dAndCodegen) {
  write("G.json", kPlant);
  write("W1.json", R"({"A": [[-0.01]], "B": [[1]], "C": [[0.995]], "D": [[0.5]]})");
  write("W2.json", R"({"A": [], "B": [], "C": [], "D": [[0.1]]})");
  write("W3.json", R"({"A": [[-100]], "B": [[1]], "C": [[-99]], "D": [[1]]})");
  const RunResult a = run("augw --plant " + path("G.json") + " --w1 " + path("W1.json") +
                          " --w2 " + path("W2.json") + " --w3 " + path("W3.json") + " --out " +
                          path("P.json"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const nlohmann::json summary = nlohmann::json::parse(a.out);
  EXPECT_EQ(summary["states"], 2 + 1 + 0 + 1);
  EXPECT_EQ(summary["ncon"], 1);
  EXPECT_EQ(summary["nmeas"], 1);
  const RunResult h = run("hinfsyn --in " + path("P.json") + " --suboptimal 0.05 --out " +
                          path("R.json") + " --controller-out " + path("K.json"));
  ASSERT_EQ(h.exit_code, 0) << h.err;
  const nlohmann::json result = io::parse_json(io::read_file(path("R.json")));
  ASSERT_EQ(result["status"], "ok");
  const io::ModelFile K = io::read_model(path("K.json"));
  const io::ModelFile embedded = io::model_from_json(result["controller"]);
  EXPECT_EQ(K.model.A(), embedded.model.A());
  EXPECT_EQ(K.model.D(), embedded.model.D());
  // The controller closes a stable loop with the verified norm.
  const io::ModelFile P = io::read_model(path("P.json"));
  const lti::StateSpace loop = lti::lft_lower(P.model, K.model, 1, 1);
  EXPECT_TRUE(lti::is_stable(loop));

  const RunResult f = run("freqresp --model " + path("K.json") + " --wmin 0.1 --wmax 10 --points 5");
  EXPECT_EQ(f.exit_code, 0) << f.err;
  EXPECT_EQ(std::count(f.out.begin(), f.out.end(), '\n'), 6) << f.out;  // header + 5 rows
  const RunResult d =
      run("c2d --model " + path("K.json") + " --ts 0.001 --out " + path("Kd.json"));
  ASSERT_EQ(d.exit_code, 0) << d.err;
  EXPECT_EQ(io::read_model(path("Kd.json")).model.sample_time(), 0.001);
  const RunResult g =
      run("codegen --model " + path("K.json") + " --ts 0.001 --out " + path("gen"));
  ASSERT_EQ(g.exit_code, 0) << g.err;
  EXPECT_TRUE(fs::exists(dir_ / "gen" / "controller.hpp"));
  const RunResult gd = run("codegen --model " + path("Kd.json") + " --out " + path("gen_d"));
  EXPECT_EQ(gd.exit_code, 0) << gd.err;
}

TEST_F(ConnectCli, MatModelsAreReadWhereverAModelIs) {
  const lti::StateSpace G = io::read_model((write("G.json", kPlant)).string()).model;
  write_mat("G.mat", G);
  const RunResult info = run("info --model " + path("G.mat"));
  ASSERT_EQ(info.exit_code, 0) << info.err;
  const nlohmann::json j = nlohmann::json::parse(info.out);
  EXPECT_EQ(j["format"], "mat");
  const RunResult json_poles = run("poles --model " + path("G.json"));
  const RunResult mat_poles = run("poles --model " + path("G.mat"));
  EXPECT_EQ(mat_poles.exit_code, 0) << mat_poles.err;
  EXPECT_EQ(json_poles.out, mat_poles.out);
  std::ofstream(path("bad.mat")) << "not a mat file";
  expect_one_line_error(run("info --model " + path("bad.mat")),
                        "bad.mat: cannot open as a MATLAB .mat file");
}

TEST_F(ConnectCli, BadConfigurationsAreOneLineAndNoFile) {
  write("G.json", kPlant);
  const std::string out = path("P.json");
  auto config = [&](const std::string& text) {
    write("bad.yaml", text);
    return run("connect --config " + path("bad.yaml") + " --out " + out);
  };
  const std::string loop = "blocks:\n  - {name: G, model: G.json, inputs: u, outputs: y}\n"
                           "  - {name: K, gain: 2, inputs: e, outputs: u}\n";
  expect_one_line_error(config("inputs: r\noutputs: [y, z]\n" + loop + "sums: [e = r - y]\n"),
                        "outputs: unknown signal 'z' (signals: y, u, e, r)");
  expect_one_line_error(config("inputs: r\noutputs: y\n" + loop + "sums: [e = r - yy]\n"),
                        "sum 'e = r - yy': signal 'yy' is never driven");
  expect_one_line_error(config("inputs: [r, u]\noutputs: y\n" + loop + "sums: [e = r - y]\n"),
                        "signal 'u': driven twice: by block 'K' and by the external inputs");
  expect_one_line_error(
      config("inputs: r\noutputs: y\nblocks:\n  - {name: P, gain: 1, inputs: u, outputs: y}\n"
             "sums: [u = r + y]\n"),
      "algebraic loop through signals y, u: ill-posed: I - D_loop is singular");
  expect_one_line_error(
      config("inputs: r\noutputs: y\nblocks:\n"
             "  - {name: W, tf: {num: [1, 0, 0], den: [1, 1]}, inputs: r, outputs: y}\n"),
      "blocks[0].tf: numerator: degree 2 exceeds the denominator's 1 (improper)");
  expect_one_line_error(
      config("inputs: r\noutputs: y\nblocks:\n"
             "  - {name: D, tf: {num: [1], den: [1, -0.5]}, Ts: 0.01, inputs: e, outputs: y}\n"
             "  - {name: C, tf: {num: [1], den: [1, 1]}, inputs: r, outputs: e}\n"),
      "block 'C': sample time 0 (continuous), but block 'D' has 0.01 s");
  expect_one_line_error(config("inputs: r\noutputs: y\nblocks:\n"
                               "  - {name: G, model: G.json, input: r, outputs: y}\n"),
                        "blocks[0].input: unknown field; did you mean \"inputs\"?");
  expect_one_line_error(config("inputs: r\noutputs: y\nblocks:\n"
                               "  - {name: G, model: nosuch.json, inputs: r, outputs: y}\n"),
                        "blocks[0].model:");
  expect_one_line_error(config("inputs: r\ninputs: s\noutputs: y\n"), "duplicate key");
  expect_one_line_error(config("inputs: &a r\noutputs: *a\n"), "alias");
  expect_one_line_error(config("inputs: r\noutputs: y\n" + loop + "sums: [e = r - y]\n"
                               "ncon: 1\n"),
                        "nmeas: missing (required when ncon is given)");
  expect_one_line_error(config("inputs: r\noutputs: y\n" + loop + "sums: [e = r - y]\n"
                               "ncon: 2\nnmeas: 1\n"),
                        "ncon, nmeas: expected at most the 1 inputs and 1 outputs, got 2 and 1");
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(ConnectCli, AugwRefusalsAreOneLineAndNoFile) {
  write("G.json", kPlant);
  write("W1.json", R"({"A": [[-0.01]], "B": [[1]], "C": [[0.995]], "D": [[0.5]]})");
  write("unstable.json", R"({"A": [[0.2]], "B": [[1]], "C": [[1]], "D": [[0]]})");
  write("wide.json", R"({"A": [], "B": [], "C": [], "D": [[1, 1]]})");
  const std::string out = path("P.json");
  expect_one_line_error(
      run("augw --plant " + path("G.json") + " --w1 " + path("unstable.json") + " --out " + out),
      "W1: unstable weight: pole(s) 0.2+0i with Re >= 0");
  expect_one_line_error(run("augw --plant " + path("G.json") + " --w1 " + path("W1.json") +
                            " --w3 " + path("wide.json") + " --out " + out),
                        "W3: expected 1 inputs (the outputs of G: W3 weighs G u), got 2");
  expect_one_line_error(
      run("augw --plant " + path("G.json") + " --w1 " + path("absent.json") + " --out " + out),
      "absent.json");
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(ConnectCli, HinfsynWithoutASolutionWritesNoController) {
  // D12 = 0: the control is not penalized (assumption failed, exit 2, the result written).
  write("singular.json", R"({"A": [[1]], "B": [[1, 0, 1]], "C": [[1], [0], [1]],
    "D": [[0, 0, 0], [0, 0, 0], [0, 1, 0]], "ncon": 1, "nmeas": 1})");
  const RunResult r = run("hinfsyn --in " + path("singular.json") + " --out " + path("R.json") +
                          " --controller-out " + path("K.json"));
  expect_one_line(r, 2, "(no controller written)");
  EXPECT_TRUE(fs::exists(path("R.json")));
  EXPECT_FALSE(fs::exists(path("K.json")));
}

}  // namespace
}  // namespace kestrel
