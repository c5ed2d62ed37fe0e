// .mat models through io::read_model (chosen by the extension): written here with matio, read
// back bit for bit; missing and malformed variables are one message listing what the file holds.
#include "kestrel/io/model_mat.hpp"

#include <gtest/gtest.h>
#include <matio.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "kestrel/io/model_json.hpp"
#include "test_support.hpp"

namespace kestrel::io {
namespace {

namespace fs = std::filesystem;
using testing::random_matrix;

class ModelMat : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("kestrel_model_mat_" + std::string(test->name()) + "_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes the variables (column-major doubles) as a .mat file of the given version.
  fs::path write(const std::string& name, const std::map<std::string, Matrix>& variables,
                 mat_ft version = MAT_FT_MAT5, matio_compression compression = MAT_COMPRESSION_NONE) {
    const fs::path path = dir_ / name;
    mat_t* mat = Mat_CreateVer(path.string().c_str(), nullptr, version);
    EXPECT_NE(mat, nullptr);
    for (const auto& [variable, M] : variables) {
      std::size_t dims[2] = {static_cast<std::size_t>(M.rows()), static_cast<std::size_t>(M.cols())};
      Matrix copy = M;
      matvar_t* var = Mat_VarCreate(variable.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims,
                                    copy.data(), 0);
      EXPECT_EQ(Mat_VarWrite(mat, var, compression), 0);
      Mat_VarFree(var);
    }
    Mat_Close(mat);
    return path;
  }

  std::string error_of(const fs::path& path) {
    try {
      read_model(path);
    } catch (const InvalidInput& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

TEST_F(ModelMat, RoundTripsEveryBitInV4V5AndCompressedV5) {
  const Matrix A = random_matrix(3, 3, 1), B = random_matrix(3, 2, 2), C = random_matrix(4, 3, 3),
               D = random_matrix(4, 2, 4);
  struct Version {
    const char* file;
    mat_ft version;
    matio_compression compression;
  };
  for (const Version v : {Version{"g4.mat", MAT_FT_MAT4, MAT_COMPRESSION_NONE},
                          Version{"g5.mat", MAT_FT_MAT5, MAT_COMPRESSION_NONE},
                          Version{"g5z.MAT", MAT_FT_MAT5, MAT_COMPRESSION_ZLIB}}) {
    const fs::path path = write(v.file, {{"A", A}, {"B", B}, {"C", C}, {"D", D},
                                         {"Ts", Matrix::Constant(1, 1, 0.001)}},
                                v.version, v.compression);
    const ModelFile file = read_model(path);
    EXPECT_EQ(file.format, "mat");
    EXPECT_EQ(file.model.A(), A) << v.file;
    EXPECT_EQ(file.model.B(), B);
    EXPECT_EQ(file.model.C(), C);
    EXPECT_EQ(file.model.D(), D);
    EXPECT_EQ(file.model.sample_time(), 0.001);
    EXPECT_FALSE(file.partition.has_value());
  }
}

TEST_F(ModelMat, StaticGainWithEmptyMatricesAndNoTsIsContinuous) {
  const Matrix D = random_matrix(2, 3, 5);
  const ModelFile file = read_model(
      write("k.mat", {{"A", Matrix(0, 0)}, {"B", Matrix(0, 0)}, {"C", Matrix(0, 0)}, {"D", D}}));
  EXPECT_EQ(file.model.num_states(), 0);
  EXPECT_EQ(file.model.num_inputs(), 3);
  EXPECT_EQ(file.model.num_outputs(), 2);
  EXPECT_EQ(file.model.D(), D);
  EXPECT_EQ(file.model.sample_time(), 0.0);
}

TEST_F(ModelMat, MissingOrMalformedVariablesAreOneMessage) {
  const Matrix A = random_matrix(2, 2, 6), B = random_matrix(2, 1, 7), C = random_matrix(1, 2, 8);
  const fs::path no_d = write("no_d.mat", {{"A", A}, {"B", B}, {"C", C}, {"x", Matrix::Ones(1, 1)}});
  EXPECT_EQ(error_of(no_d), no_d.string() +
                                ": no variable 'D' (a model needs A, B, C, D and optionally Ts; "
                                "variables found: A, B, C, x)");
  const fs::path bad_b =
      write("bad_b.mat", {{"A", A}, {"B", random_matrix(3, 1, 9)}, {"C", C}, {"D", Matrix::Zero(1, 1)}});
  EXPECT_NE(error_of(bad_b).find("variable 'B': expected 2 x 1"), std::string::npos)
      << error_of(bad_b);
  const fs::path bad_a = write("bad_a.mat", {{"A", random_matrix(2, 3, 10)}, {"B", B}, {"C", C},
                                             {"D", Matrix::Zero(1, 1)}});
  EXPECT_NE(error_of(bad_a).find("variable 'A': expected a square matrix, got 2 x 3"),
            std::string::npos);
  const fs::path bad_ts = write("bad_ts.mat", {{"A", A}, {"B", B}, {"C", C},
                                               {"D", Matrix::Zero(1, 1)},
                                               {"Ts", Matrix::Constant(1, 1, -1.0)}});
  EXPECT_NE(error_of(bad_ts).find("variable 'Ts': expected 0 (continuous) or a sample time > 0, got -1"),
            std::string::npos);
  const fs::path not_mat = dir_ / "text.mat";
  std::ofstream(not_mat) << "{\"A\": [[1]]}";
  EXPECT_NE(error_of(not_mat).find("cannot open as a MATLAB .mat file"), std::string::npos)
      << error_of(not_mat);
}

}  // namespace
}  // namespace kestrel::io
