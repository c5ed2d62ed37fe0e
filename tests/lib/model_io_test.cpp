#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/matrix_market.hpp"
#include "kestrel/io/model_json.hpp"
#include "test_support.hpp"

namespace kestrel::io {
namespace {

using nlohmann::json;

// Message of the InvalidInput that parsing `text` throws ("" if none).
std::string parse_error(const std::string& text) {
  try {
    model_from_json(parse_json(text));
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(ModelJson, RoundTripsEveryBitOfRandomModels) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Index n = static_cast<Index>(seed % 7), m = 1 + static_cast<Index>(seed % 3),
                p = 1 + static_cast<Index>(seed % 4);
    // Scale over many decades so that shortest round-trip formatting is exercised.
    Matrix A = testing::random_matrix(n, n, seed) * std::pow(10.0, double(seed) - 10.0);
    const lti::StateSpace original(
        A, testing::random_matrix(n, m, seed + 100), testing::random_matrix(p, n, seed + 200) / 3.0,
        testing::random_matrix(p, m, seed + 300) * 1e-7, seed % 2 ? 0.0 : 1e-4);
    const std::string text = model_to_json(original).dump();
    const ModelFile back = model_from_json(parse_json(text));
    EXPECT_EQ(back.model.A(), original.A());
    EXPECT_EQ(back.model.B(), original.B());
    EXPECT_EQ(back.model.C(), original.C());
    EXPECT_EQ(back.model.D(), original.D());
    EXPECT_EQ(back.model.sample_time(), original.sample_time());
    EXPECT_EQ(back.model.input_names(), original.input_names());
    EXPECT_FALSE(back.partition.has_value());
  }
}

TEST(ModelJson, StaticGainWithEmptyMatricesUsesDimensionFields) {
  const ModelFile file = model_from_json(
      parse_json(R"({"A": [], "B": [], "C": [], "D": [[1, 2], [3, 4], [5, 6]], "Ts": 0.5})"));
  EXPECT_TRUE(file.model.is_static());
  EXPECT_EQ(file.model.num_inputs(), 2);
  EXPECT_EQ(file.model.num_outputs(), 3);
  const ModelFile no_inputs =
      model_from_json(parse_json(R"({"A": [[-1]], "B": [], "C": [[1]], "D": [], "m": 0})"));
  EXPECT_EQ(no_inputs.model.num_inputs(), 0);
  EXPECT_EQ(no_inputs.model.num_outputs(), 1);
}

TEST(ModelJson, ReadsGeneralizedPlantPartitionAndNames) {
  const ModelFile file = model_from_json(parse_json(
      R"({"A": [[-1]], "B": [[1, 2]], "C": [[1], [0]], "D": [[0, 0], [1, 0]],
          "inputs": ["w", "u"], "outputs": ["z", "y"], "ncon": 1, "nmeas": 1})"));
  ASSERT_TRUE(file.partition.has_value());
  EXPECT_EQ(file.partition->ncon, 1);
  EXPECT_EQ(file.partition->nmeas, 1);
  EXPECT_EQ(file.model.input_names(), (std::vector<std::string>{"w", "u"}));
  const json written = model_to_json(file.model, file.partition);
  EXPECT_EQ(written["ncon"], 1);
  EXPECT_EQ(written["nmeas"], 1);
}

TEST(ModelJson, BadInputNamesFieldExpectedAndActual) {
  EXPECT_EQ(parse_error(R"({"A": [[1, 0], [0]], "B": [[1], [1]], "C": [[1, 1]], "D": [[0]]})"),
            "A: row 1 has 1 entries, expected 2 (ragged matrix)");
  EXPECT_EQ(parse_error(R"({"A": [[1, 0], [0, 1]], "B": [[1]], "C": [[1, 1]], "D": [[0]]})"),
            "B: expected 2 x 1, got 1 x 1");
  EXPECT_EQ(parse_error(R"({"A": [[1]], "B": [[1]], "C": [[1]], "D": [[null]]})"),
            "D: entry (0, 0): expected a number, got null (NaN and Inf are not JSON numbers)");
  EXPECT_EQ(parse_error(R"({"A": [[1]], "B": [[1]], "C": [["x"]], "D": [[0]]})"),
            "C: entry (0, 0): expected a number, got string");
  EXPECT_EQ(parse_error(R"({"A": [[1e999]], "B": [[1]], "C": [[1]], "D": [[0]]})"),
            "malformed JSON: number overflow parsing '1e999'");
  EXPECT_EQ(parse_error(R"({"A": [[1]], "B": [[1]], "C": [[1]], "D": [[0]], "Ts": -0.1})"),
            "Ts: expected 0 (continuous) or a positive sample time, got -0.1");
  EXPECT_EQ(parse_error(R"({"A": [[1]], "B": [[1]], "C": [[1]]})"), "D: missing (required)");
  EXPECT_EQ(parse_error(R"({"A": [1, 2], "B": [[1]], "C": [[1]], "D": [[0]]})"),
            "A: expected a row-major nested array such as [[1, 2]], got a flat array");
  EXPECT_EQ(
      parse_error(R"({"A": [[1]], "B": [[1]], "C": [[1]], "D": [[0]], "ncon": 2, "nmeas": 1})"),
      "ncon: expected at most m = 1, got 2");
  EXPECT_EQ(parse_error(R"({"A": [[1]], "B": [[1]], "C": [[1]], "D": [[0]], "n": -1})"),
            "n: expected a non-negative integer, got -1");
  EXPECT_EQ(parse_error(R"({"A": [[1]], "B": [[1]], "C": [[1]], "D": [[0]], "inputs": ["a", 1]})"),
            "inputs: entry 1: expected a string, got number");
  EXPECT_EQ(parse_error(R"([1, 2])"), "model: expected a JSON object, got array");
  const std::string syntax = parse_error("{\"A\": [[1]],\n \"B\": [[1]] \"C\"}");
  EXPECT_EQ(syntax.rfind("malformed JSON: parse error at line 2, column", 0), 0u) << syntax;
  EXPECT_EQ(parse_error("{\"A\": [[1"), parse_error("{\"A\": [[1")) << "deterministic";
  EXPECT_NE(parse_error("{\"A\": [[1").find("malformed JSON"), std::string::npos);
}

TEST(ModelJson, ReadModelPrefixesThePathAndMissingFileIsAnError) {
  const auto path = std::filesystem::temp_directory_path() / "kestrel_bad_model.json";
  { std::ofstream(path) << R"({"A": [[1]], "B": [[1, 2]], "C": [[1]], "D": [[0]]})"; }
  try {
    read_model(path);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()), path.string() + ": D: expected 1 x 2, got 1 x 1");
  }
  std::filesystem::remove(path);
  EXPECT_THROW(read_model("/nonexistent/kestrel/model.json"), std::runtime_error);
}

TEST(ModelJson, ReadsEveryCompleibPlantWithItsPartition) {
  KESTREL_REQUIRE_SHARED(dir, "compleib/json");
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().filename().string());
    const json raw = parse_json(read_file(entry.path()));
    const ModelFile file = read_model(entry.path());
    EXPECT_EQ(file.format, "compleib");
    ASSERT_TRUE(file.partition.has_value());
    const Index nx = raw["nx"], nw = raw["nw"], nu = raw["nu"], nz = raw["nz"], ny = raw["ny"];
    EXPECT_EQ(file.model.num_states(), nx);
    EXPECT_EQ(file.model.num_inputs(), nw + nu);
    EXPECT_EQ(file.model.num_outputs(), nz + ny);
    EXPECT_EQ(file.partition->ncon, nu);
    EXPECT_EQ(file.partition->nmeas, ny);
    // D22 = 0 and the blocks sit where hinfsyn expects them.
    EXPECT_TRUE(file.model.D().bottomRightCorner(ny, nu).isZero(0.0));
    EXPECT_EQ(file.model.B().rightCols(nu), matrix_from_json(raw["B"], "B", nx, nu));
    EXPECT_EQ(file.model.C().bottomRows(ny), matrix_from_json(raw["C"], "C", ny, nx));
    ++count;
  }
  // 81 in ../shared; the repository ships 79 (TL and NN18 left out: data/README.md).
  EXPECT_EQ(count, dir == ::kestrel::testing::bundled_path("compleib/json") ? 79 : 81);
}

TEST(MatrixMarket, RoundTripsSparseMatricesExactly) {
  std::vector<Eigen::Triplet<double>> entries;
  for (int k = 0; k < 40; ++k)
    entries.emplace_back(k % 9, (k * 7) % 11, std::ldexp(1.0 + k / 3.0, k - 20));
  SparseMatrix M(9, 11);
  M.setFromTriplets(entries.begin(), entries.end());
  const SparseMatrix back = parse_matrix_market(format_matrix_market(M));
  EXPECT_EQ(Matrix(back), Matrix(M));
}

TEST(MatrixMarket, ExpandsSymmetricStorageAndReadsArrays) {
  const SparseMatrix S = parse_matrix_market(
      "%%MatrixMarket matrix coordinate real symmetric\n% comment\n3 3 3\n1 1 2\n3 1 -1\n2 2 "
      "4.5\n");
  Matrix expected(3, 3);
  expected << 2, 0, -1, 0, 4.5, 0, -1, 0, 0;
  EXPECT_EQ(Matrix(S), expected);
  const SparseMatrix A =
      parse_matrix_market("%%MatrixMarket matrix array real general\n2 2\n1\n2\n3\n4\n");
  Matrix dense(2, 2);
  dense << 1, 3, 2, 4;
  EXPECT_EQ(Matrix(A), dense);
}

TEST(MatrixMarket, RejectsDefectsWithTheLineNumber) {
  auto message = [](const std::string& text) {
    try {
      parse_matrix_market(text, "m.mtx");
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(message("%%MatrixMarket matrix coordinate real general\n2 2 3\n1 1 1\n2 2 2\n"),
            "m.mtx:4: truncated: expected 3 entries, found 2");
  EXPECT_EQ(message("%%MatrixMarket matrix coordinate real general\n2 2 1\n3 1 1\n"),
            "m.mtx:3: index (3, 1) outside the 2 x 2 matrix");
  EXPECT_EQ(message("%%MatrixMarket matrix coordinate real general\n2 2 1\n1 1 abc\n"),
            "m.mtx:3: expected a real value, got 'abc'");
  EXPECT_EQ(message("%%MatrixMarket matrix coordinate complex general\n2 2 1\n1 1 1 0\n"),
            "m.mtx:1: unsupported field 'complex' (expected real, integer or pattern)");
  EXPECT_EQ(message(""), "m.mtx:0: empty file (expected a %%MatrixMarket banner)");
  EXPECT_EQ(message("%%MatrixMarket matrix coordinate real general\n2 2 1\n1 1 1\n2 2 2\n"),
            "m.mtx:4: unexpected data after the last entry");
  EXPECT_EQ(message("%%MatrixMarket matrix coordinate real symmetric\n2 2 1\n1 2 1\n"),
            "m.mtx:3: symmetric storage expects the lower triangle (i >= j)");
}

TEST(AtomicFile, WritesWholeFileAndLeavesNoTemporaries) {
  const auto dir = std::filesystem::temp_directory_path() / "kestrel_atomic_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto path = dir / "out.txt";
  write_file_atomically(path, "first");
  write_file_atomically(path, "second version");
  EXPECT_EQ(read_file(path), "second version");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1);
  // A target in a missing directory fails and creates nothing.
  EXPECT_THROW(write_file_atomically(dir / "missing" / "x.txt", "data"), std::runtime_error);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace kestrel::io
