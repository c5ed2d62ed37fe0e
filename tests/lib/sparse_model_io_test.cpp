// Sparse descriptor models from files: the JSON layout with Matrix Market pointers
// (docs/formats.md), and every way a file can be wrong.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <matio.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include "kestrel/io/matrix_market.hpp"
#include "kestrel/io/sparse_model.hpp"
#include "test_support.hpp"

namespace kestrel::io {
namespace {

using ::testing::HasSubstr;
using testing::random_matrix;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

class SparseModelFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("kestrel_sparse_io_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::create_directories(dir_);
    A_.resize(n_, n_);
    E_.resize(n_, n_);
    for (Index i = 0; i < n_; ++i) {
      A_.insert(i, i) = -3.0 - double(i);
      if (i + 1 < n_) A_.insert(i + 1, i) = 0.25;
      E_.insert(i, i) = 2.0 + 0.5 * double(i);
    }
    write_matrix_market(dir_ / "a.mtx", A_);
    write_matrix_market(dir_ / "e.mtx", E_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // A model JSON whose A and E point to a.mtx and e.mtx, B and C inline.
  std::filesystem::path json_model(const std::string& extra = "") {
    const std::filesystem::path path = dir_ / "model.json";
    write_text(path, R"({"A_mtx": "a.mtx", "E_mtx": "e.mtx",
      "B": [[1], [0], [2], [0], [1], [0]], "C": [[1, 1, 0, 0, 0, 3]],
      "inputs": ["force"], "outputs": ["temperature"])" +
                         extra + "}");
    return path;
  }

  const Index n_ = 6;
  std::filesystem::path dir_;
  SparseMatrix A_, E_;
};

TEST_F(SparseModelFiles, ReadsTheJsonLayoutWithMatrixMarketFiles) {
  const std::filesystem::path path = json_model(R"(, "D": [[0.5]], "Ts": 0)");
  ASSERT_TRUE(is_sparse_model_path(path));
  const lti::SparseStateSpace sys = read_sparse_model(path);
  EXPECT_EQ(Matrix(sys.A()), Matrix(A_));
  EXPECT_EQ(Matrix(sys.E()), Matrix(E_));
  EXPECT_FALSE(sys.has_identity_e());
  Matrix B(6, 1);
  B << 1, 0, 2, 0, 1, 0;
  EXPECT_EQ(sys.B(), B);
  EXPECT_EQ(sys.C(), (Matrix(1, 6) << 1, 1, 0, 0, 0, 3).finished());
  EXPECT_EQ(sys.D(), Matrix::Constant(1, 1, 0.5));
  EXPECT_EQ(sys.input_names(), std::vector<std::string>{"force"});
  EXPECT_EQ(sys.output_names(), std::vector<std::string>{"temperature"});
}

TEST_F(SparseModelFiles, WithoutEItIsTheIdentity) {
  const std::filesystem::path path = dir_ / "standard.json";
  write_text(path, R"({"A_mtx": "a.mtx", "B_mtx": "a.mtx", "C": [[1, 0, 0, 0, 0, 0]]})");
  const lti::SparseStateSpace sys = read_sparse_model(path);
  EXPECT_TRUE(sys.has_identity_e());
  EXPECT_EQ(Matrix(sys.E()), Matrix(Matrix::Identity(6, 6)));
  EXPECT_EQ(sys.B(), Matrix(A_));
}

TEST_F(SparseModelFiles, JsonErrorsNameTheFileAndTheField) {
  const std::string base = (dir_ / "model.json").string();
  EXPECT_EQ(error_of([&] { read_sparse_model(json_model(R"(, "F": 1)")); }),
            base + ": unknown field \"F\"");
  EXPECT_EQ(error_of([&] { read_sparse_model(json_model(R"(, "Ts": 0.1)")); }),
            base + ": Ts: expected 0 (sparse models are continuous time)");
  EXPECT_EQ(error_of([&] { read_sparse_model(json_model(R"(, "A": [[1]])")); }),
            base + ": A: expected either \"A\" or \"A_mtx\", not both");
  EXPECT_EQ(error_of([&] { read_sparse_model(json_model(R"(, "D": [[1, 2]])")); }),
            base + ": D: expected 1 x 1, got 1 x 2");
  EXPECT_EQ(error_of([&] { read_sparse_model(json_model(R"(, "D_mtx": 3)")); }),
            base + ": D_mtx: expected a file name (string)");
  write_text(dir_ / "model.json", R"({"A_mtx": "a.mtx", "B": [[1]]})");
  EXPECT_EQ(error_of([&] { read_sparse_model(dir_ / "model.json"); }),
            base + ": missing field \"C\" (or \"C_mtx\")");
  // B with 5 rows for n = 6.
  write_text(dir_ / "model.json",
             R"({"A_mtx": "a.mtx", "B": [[1], [1], [1], [1], [1]], "C": [[1, 1, 1, 1, 1, 1]]})");
  EXPECT_EQ(error_of([&] { read_sparse_model(dir_ / "model.json"); }),
            base + ": B: expected 6 rows (the size of A), got 5");
  // C with NaN written as a (non-JSON) literal: a JSON syntax error with its position.
  write_text(dir_ / "model.json", R"({"A_mtx": "a.mtx", "B": [[1]], "C": [[NaN]]})");
  EXPECT_THAT(error_of([&] { read_sparse_model(dir_ / "model.json"); }), HasSubstr(base + ": "));
  write_text(dir_ / "model.json", R"({"A_mtx": "absent.mtx", "B": [[1]], "C": [[1]]})");
  EXPECT_EQ(error_of([&] { read_sparse_model(dir_ / "model.json"); }),
            base + ": A_mtx: no such file " + (dir_ / "absent.mtx").string());
  EXPECT_EQ(error_of([&] { read_sparse_model(dir_ / "none.json"); }),
            (dir_ / "none.json").string() + ": no such file");
}

TEST_F(SparseModelFiles, MatrixMarketDefectsAreReportedWithTheirLine) {
  const std::filesystem::path path = json_model();
  const std::string a = (dir_ / "a.mtx").string();
  auto with_a = [&](const std::string& text) {
    write_text(dir_ / "a.mtx", text);
    return error_of([&] { read_sparse_model(path); });
  };
  const std::string banner = "%%MatrixMarket matrix coordinate real general\n";
  // Truncated: fewer entries than the size line promises.
  EXPECT_THAT(with_a(banner + "6 6 3\n1 1 -3\n2 2 -4\n"),
              HasSubstr(a + ":4: truncated: expected 3 entries, found 2"));
  // Malformed value.
  EXPECT_THAT(with_a(banner + "6 6 1\n1 1 x\n"),
              HasSubstr(a + ":3: expected a real value, got 'x'"));
  // NaN entry.
  EXPECT_THAT(with_a(banner + "6 6 1\n1 1 nan\n"), HasSubstr(a + ":3: value 'nan' is not finite"));
  // Index outside the declared size.
  EXPECT_THAT(with_a(banner + "6 6 1\n7 1 1\n"), HasSubstr(a + ":3: index (7, 1) outside the"));
  // No banner at all.
  EXPECT_THAT(with_a("6 6 1\n1 1 1\n"), HasSubstr(a + ":1: expected the banner"));
  // Empty file.
  EXPECT_THAT(with_a(""), HasSubstr(a + ":"));
  // A square file of the wrong size: the model names A's size and the mismatching field.
  write_text(dir_ / "a.mtx", banner + "5 5 1\n1 1 -1\n");
  EXPECT_THAT(error_of([&] { read_sparse_model(path); }),
              HasSubstr("E: expected 5 x 5 (the size of A), got 6 x 6"));
  // A rectangular A.
  write_text(dir_ / "a.mtx", banner + "6 5 1\n1 1 -1\n");
  EXPECT_THAT(error_of([&] { read_sparse_model(path); }),
              HasSubstr("A: expected a square matrix, got 6 x 5"));
}

TEST_F(SparseModelFiles, MatFileErrorsNameTheVariable) {
  const std::filesystem::path path = dir_ / "bad.mat";
  auto write_mat = [&](double b_entry, bool sparse_a_complex) {
    mat_t* file = Mat_CreateVer(path.string().c_str(), nullptr, MAT_FT_MAT5);
    ASSERT_NE(file, nullptr);
    double a[4] = {-1.0, 0.0, 0.0, -2.0}, a_im[4] = {0.0, 1.0, 0.0, 0.0};
    double b[2] = {1.0, b_entry}, c[2] = {1.0, 1.0};
    std::size_t square[2] = {2, 2}, column[2] = {2, 1}, row[2] = {1, 2};
    mat_complex_split_t split{a, a_im};
    matvar_t* va =
        sparse_a_complex
            ? Mat_VarCreate("A", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, square, &split, MAT_F_COMPLEX)
            : Mat_VarCreate("A", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, square, a, 0);
    matvar_t* vb = Mat_VarCreate("B", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, column, b, 0);
    matvar_t* vc = Mat_VarCreate("C", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, row, c, 0);
    for (matvar_t* v : {va, vb, vc}) {
      Mat_VarWrite(file, v, MAT_COMPRESSION_NONE);
      Mat_VarFree(v);
    }
    Mat_Close(file);
  };
  write_mat(3.0, false);
  const lti::SparseStateSpace good = read_sparse_model(path);
  EXPECT_EQ(good.B(), (Matrix(2, 1) << 1.0, 3.0).finished());
  write_mat(std::numeric_limits<double>::quiet_NaN(), false);
  EXPECT_EQ(error_of([&] { read_sparse_model(path); }),
            path.string() + ": variable 'B': has entries that are not finite (NaN or Inf)");
  write_mat(1.0, true);
  EXPECT_EQ(error_of([&] { read_sparse_model(path); }),
            path.string() + ": variable 'A': expected a real matrix, got a complex one");
  // Not a MAT file at all, and a truncated one.
  write_text(path, "this is not a mat file");
  EXPECT_THAT(error_of([&] { read_sparse_model(path); }), HasSubstr(path.string() + ": "));
  write_mat(3.0, false);
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size / 2);
  EXPECT_THAT(error_of([&] { read_sparse_model(path); }), HasSubstr(path.string() + ": "));
}

}  // namespace
}  // namespace kestrel::io
