// Readers against hostile files (issue 19): duplicate JSON keys, near-miss field names,
// dimensions no data carry, YAML aliases, and .mat files cut at every offset or with a corrupted
// dimension field, each refused with InvalidInput naming the problem.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <matio.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/json_fields.hpp"
#include "kestrel/io/mat_file.hpp"
#include "kestrel/io/model_json.hpp"
#include "kestrel/io/sparse_model.hpp"
#include "kestrel/io/structured_document.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::io {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(DuplicateKeys, AreRefusedAtEveryDepthWithTheirPath) {
  EXPECT_EQ(error_of([] { parse_json(R"({"A": [[-1]], "B": 1, "A": [[1]]})"); }),
            "duplicate key \"A\" in the object at the top level");
  EXPECT_EQ(error_of([] { parse_json(R"({"controller": {"sample_time": 1, "sample_time": 2}})"); }),
            "duplicate key \"sample_time\" in the object at /controller");
  // The same key in sibling objects, or in an object inside an array, is no repeat.
  EXPECT_EQ(parse_json(R"({"a": {"x": 1}, "b": {"x": 2}, "c": [{"x": 3}, {"x": 4}]})")["c"][1]["x"],
            4);
  EXPECT_THAT(error_of([] { parse_json(R"({"c": [{"x": 3, "x": 4}]})"); }),
              HasSubstr("duplicate key \"x\""));
  // Configuration documents read JSON through the same parser.
  EXPECT_THAT(error_of([] { parse_document(R"({"a": 1, "a": 1})", DocumentFormat::json); }),
              HasSubstr("duplicate key \"a\""));
}

TEST(NearMissFields, NameTheKnownFieldAndLeaveOthersAlone) {
  const auto check = [](const char* text) {
    return error_of([&] {
      reject_near_miss_fields(nlohmann::json::parse(text), {"A", "B", "Ts", "ncon", "outputs"});
    });
  };
  EXPECT_EQ(check(R"({"TS": 0.1})"), "TS: unknown field; did you mean \"Ts\"?");
  EXPECT_EQ(check(R"({"NCON": 1})"), "NCON: unknown field; did you mean \"ncon\"?");
  EXPECT_EQ(check(R"({"a": 1})"), "a: unknown field; did you mean \"A\"?");
  EXPECT_EQ(check(R"({"outptus": []})"), "outptus: unknown field; did you mean \"outputs\"?");
  EXPECT_EQ(check(R"({"ncn": 1})"), "ncn: unknown field; did you mean \"ncon\"?");
  EXPECT_EQ(check(R"({"T": 1})"), "T: unknown field; did you mean \"Ts\"?");
  // One-letter names match only by case: "E" is not a typo of "A"; far names pass.
  EXPECT_EQ(check(R"({"E": 1, "description": "x", "A": 1, "Ts": 0})"), "");
}

TEST(ModelFiles, RefuseNearMissKeysSoADiscreteModelIsNotReadAsContinuous) {
  EXPECT_THAT(error_of([] {
                model_from_json(parse_json(R"({"A": [[0.5]], "B": [[1]], "C": [[1]], "D": [[0]],
                                               "TS": 0.1})"));
              }),
              HasSubstr("TS: unknown field; did you mean \"Ts\"?"));
  EXPECT_THAT(error_of([] {
                model_from_json(parse_json(R"({"nx": 1, "nw": 1, "nu": 1, "nz": 1, "ny": 1,
                  "A": [[-1]], "B1": [[1]], "B": [[1]], "C1": [[1]], "C": [[1]], "D11": [[0]],
                  "D12": [[1]], "D21": [[1]], "D22": [[0]]})"));
              }),
              HasSubstr("D22: unknown field; did you mean \"D12\"?"));
}

TEST(ModelFiles, DimensionsNeedTheirData) {
  // 60 bytes declaring 10^12 inputs: refused at once instead of 10^12 default names.
  EXPECT_EQ(
      error_of([] {
        model_from_json(parse_json(R"({"A":[],"B":[],"C":[],"D":[],"n":0,"m":1000000000000,"p":0})"));
      }),
      "m: 1000000000000 declared, but B and D are empty and no names are given: a dimension "
      "needs its data");
  EXPECT_THAT(error_of([] {
                model_from_json(parse_json(R"({"A":[],"B":[],"C":[],"D":[],"n":0,"m":0,"p":100000000})"));
              }),
              HasSubstr("p: 100000000 declared"));
  EXPECT_THAT(error_of([] {
                model_from_json(parse_json(R"({"A":[],"B":[],"C":[],"D":[],"n":5,"m":0,"p":0})"));
              }),
              HasSubstr("A: expected 5 x 5, got []"));
  EXPECT_THAT(error_of([] {
                model_from_json(parse_json(R"({"nx": 0, "nw": 1000000000000, "nu": 0, "nz": 0,
                  "ny": 0, "A": [], "B1": [], "B": [], "C1": [], "C": [], "D11": [], "D12": [],
                  "D21": []})"));
              }),
              HasSubstr("nw: 1000000000000 declared"));
  // Carried by data or by names: read as before.
  const ModelFile gain = model_from_json(parse_json(R"({"A":[],"B":[],"C":[],"D":[[2, 3]]})"));
  EXPECT_EQ(gain.model.num_inputs(), 2);
  const ModelFile named =
      model_from_json(parse_json(R"({"A":[],"B":[],"C":[],"D":[],"m":2,"inputs":["u","v"]})"));
  EXPECT_EQ(named.model.num_inputs(), 2);
}

TEST(YamlDocuments, RefuseAnchorsAliasesAndSecondDocuments) {
  // Nine levels of nine aliases: 9^9 nodes once expanded.
  std::string bomb = "a0: &a0 [x, x, x, x, x, x, x, x, x]\n";
  for (int k = 1; k < 9; ++k) {
    bomb += "a" + std::to_string(k) + ": &a" + std::to_string(k) + " [";
    for (int j = 0; j < 9; ++j) bomb += std::string(j ? ", " : "") + "*a" + std::to_string(k - 1);
    bomb += "]\n";
  }
  EXPECT_EQ(error_of([&] { parse_document(bomb, DocumentFormat::yaml); }),
            "line 1, column 5: YAML anchors and aliases (& and *) are not allowed in a "
            "configuration");
  EXPECT_THAT(error_of([] { parse_document("a: &x 1\nb: *x\n", DocumentFormat::yaml); }),
              HasSubstr("anchors and aliases"));
  EXPECT_THAT(error_of([] { parse_document("a: 1\n---\nb: 2\n", DocumentFormat::yaml); }),
              HasSubstr("a second YAML document"));
  EXPECT_EQ(parse_document("a: [1, 2]\nb: {c: d}\n", DocumentFormat::yaml)["b"]["c"], "d");
}

// .mat files written by matio itself, then cut or corrupted.
class HostileMat : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("kestrel_hostile_mat_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // w (nw x 1), H (1 x 1 x nw, complex) and a sparse A (nw x nw, diagonal).
  fs::path write_sample(const std::string& name, matio_compression compression, std::size_t nw) {
    const fs::path path = dir_ / name;
    mat_t* mat = Mat_CreateVer(path.string().c_str(), nullptr, MAT_FT_MAT5);
    EXPECT_NE(mat, nullptr);
    std::vector<double> w(nw), re(nw), im(nw);
    for (std::size_t k = 0; k < nw; ++k) {
      w[k] = 1.0 + static_cast<double>(k);
      re[k] = 1.0 / w[k];
      im[k] = -0.5 / w[k];
    }
    std::size_t h_dims[3] = {1, 1, nw}, w_dims[2] = {nw, 1}, a_dims[2] = {nw, nw};
    mat_complex_split_t split{re.data(), im.data()};
    std::vector<mat_uint32_t> ir(nw), jc(nw + 1);
    std::vector<double> values(nw);
    for (std::size_t k = 0; k < nw; ++k) {
      ir[k] = static_cast<mat_uint32_t>(k);
      jc[k] = static_cast<mat_uint32_t>(k);
      values[k] = -w[k];
    }
    jc[nw] = static_cast<mat_uint32_t>(nw);
    mat_sparse_t sparse{};
    sparse.nzmax = sparse.nir = sparse.ndata = static_cast<mat_uint32_t>(nw);
    sparse.njc = static_cast<mat_uint32_t>(nw + 1);
    sparse.ir = ir.data();
    sparse.jc = jc.data();
    sparse.data = values.data();
    matvar_t* vars[3] = {
        Mat_VarCreate("H", MAT_C_DOUBLE, MAT_T_DOUBLE, 3, h_dims, &split, MAT_F_COMPLEX),
        Mat_VarCreate("w", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, w_dims, w.data(), 0),
        Mat_VarCreate("A", MAT_C_SPARSE, MAT_T_DOUBLE, 2, a_dims, &sparse, 0)};
    for (matvar_t* v : vars) {
      EXPECT_EQ(Mat_VarWrite(mat, v, compression), 0);
      Mat_VarFree(v);
    }
    Mat_Close(mat);
    return path;
  }

  fs::path copy_prefix(const fs::path& from, std::size_t bytes) {
    const std::string text = read_file(from);
    const fs::path to = dir_ / ("cut_" + std::to_string(bytes) + ".mat");
    std::ofstream(to, std::ios::binary).write(text.data(), static_cast<std::streamsize>(bytes));
    return to;
  }

  // Every variable present reads exactly as written; a missing one is absent, never zeros.
  static void expect_intact_or_absent(MatReader& file, std::size_t nw) {
    if (MatVariable w = file.read("w")) {
      ASSERT_EQ(w->dims[0], nw);
      const auto* values = static_cast<const double*>(w->data);
      for (std::size_t k = 0; k < nw; ++k) ASSERT_EQ(values[k], 1.0 + static_cast<double>(k));
    }
    if (MatVariable h = file.read("H")) {
      const auto* split = static_cast<const mat_complex_split_t*>(h->data);
      for (std::size_t k = 0; k < nw; ++k)
        ASSERT_EQ(static_cast<const double*>(split->Im)[k], -0.5 / (1.0 + static_cast<double>(k)));
    }
    if (MatVariable a = file.read("A")) {
      const auto* s = static_cast<const mat_sparse_t*>(a->data);
      ASSERT_EQ(s->ndata, nw);
      ASSERT_EQ(static_cast<const double*>(s->data)[nw - 1], -static_cast<double>(nw));
    }
  }

  fs::path dir_;
};

TEST_F(HostileMat, EveryTruncationIsRefusedOrLosesWholeVariables) {
  for (matio_compression compression : {MAT_COMPRESSION_NONE, MAT_COMPRESSION_ZLIB}) {
    constexpr std::size_t nw = 40;
    const fs::path whole = write_sample("whole.mat", compression, nw);
    {
      MatReader file(whole);
      expect_intact_or_absent(file, nw);
      EXPECT_NE(file.read("w"), nullptr);
      EXPECT_NE(file.read("H"), nullptr);
      EXPECT_NE(file.read("A"), nullptr);
    }
    const std::size_t size = fs::file_size(whole);
    std::string accepted;
    for (std::size_t cut = 0; cut < size; ++cut) {
      const fs::path part = copy_prefix(whole, cut);
      try {
        MatReader file(part);
        expect_intact_or_absent(file, nw);
        // Only a cut between two variables can leave a readable file, without the later ones.
        EXPECT_EQ(file.read("A"), nullptr) << "cut at " << cut;
        accepted += " " + std::to_string(cut);
      } catch (const InvalidInput& e) {
        EXPECT_THAT(e.what(), HasSubstr(part.string())) << "cut at " << cut;
      }
      fs::remove(part);
    }
    // Only the cuts at the header's end and after H and after w (whole variables) are accepted.
    EXPECT_EQ(std::count(accepted.begin(), accepted.end(), ' '), 3) << accepted;
    EXPECT_EQ(accepted.rfind(" 128 ", 0), 0u) << accepted;
  }
}

TEST_F(HostileMat, CorruptedDimensionIsRefusedBeforeMatioAllocates) {
  constexpr std::size_t nw = 40;
  const fs::path whole = write_sample("whole.mat", MAT_COMPRESSION_NONE, nw);
  std::string bytes = read_file(whole);
  // H's dimensions (1, 1, nw) as int32: make the last 2^31 - 1 (34 GB of complex doubles).
  const std::int32_t dims[3] = {1, 1, static_cast<std::int32_t>(nw)};
  const std::size_t at = bytes.find(std::string(reinterpret_cast<const char*>(dims), 12));
  ASSERT_NE(at, std::string::npos);
  const std::int32_t huge = 0x7fffffff;
  std::memcpy(bytes.data() + at + 8, &huge, 4);
  const fs::path corrupt = dir_ / "corrupt.mat";
  std::ofstream(corrupt, std::ios::binary) << bytes;
  EXPECT_THAT(error_of([&] { MatReader file(corrupt); }),
              HasSubstr("variable 1 (at byte 128) ('H'): dimensions 1 x 1 x 2147483647 declare "
                        "2147483647 values, its real part holds 40 (truncated or corrupt)"));
  // The sparse A with its column count corrupted: the column pointers do not match.
  bytes = read_file(whole);
  const std::int32_t a_dims[2] = {static_cast<std::int32_t>(nw), static_cast<std::int32_t>(nw)};
  const std::size_t a_at = bytes.rfind(std::string(reinterpret_cast<const char*>(a_dims), 8));
  ASSERT_NE(a_at, std::string::npos);
  std::memcpy(bytes.data() + a_at + 4, &huge, 4);
  std::ofstream(corrupt, std::ios::binary | std::ios::trunc) << bytes;
  EXPECT_THAT(error_of([&] { MatReader file(corrupt); }), HasSubstr("column pointers"));
}

TEST_F(HostileMat, CompressedStreamsAreCheckedToTheirEnd) {
  constexpr std::size_t nw = 40;
  const fs::path whole = write_sample("whole.mat", MAT_COMPRESSION_ZLIB, nw);
  const std::string bytes = read_file(whole);
  // A flipped byte inside a compressed variable: zlib's checksum or the structure catches it.
  int refused = 0, total = 0;
  for (std::size_t at = 140; at < bytes.size(); at += 7) {
    std::string flipped = bytes;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x5a);
    const fs::path path = dir_ / "flipped.mat";
    std::ofstream(path, std::ios::binary | std::ios::trunc) << flipped;
    ++total;
    try {
      MatReader file(path);
      expect_intact_or_absent(file, nw);
    } catch (const InvalidInput&) {
      ++refused;
    }
  }
  EXPECT_GE(refused, total - 6);  // a flipped tag outside the streams may still be valid
}

}  // namespace
}  // namespace kestrel::io
