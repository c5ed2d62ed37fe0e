// UFF dataset 58 and MATLAB .mat FRF readers: fixtures, bad files, round trips.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <matio.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <numbers>

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "test_support.hpp"

namespace kestrel::weights {
namespace {

using ::testing::HasSubstr;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

std::string uff_message(std::string_view text) {
  try {
    parse_uff58_frf(text, "t.unv");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "no exception";
}

// A minimal valid dataset 58 (complex double, uneven, 2 points), records as lines.
std::vector<std::string> minimal_dataset() {
  return {"    -1",
          "    58",
          "name",
          "NONE",
          "NONE",
          "NONE",
          "NONE",
          "    4         1    1         0 NONE               1   3 NONE               1   3",
          "         6         2         0  0.00000E+00  0.00000E+00  0.00000E+00",
          "        18    0    0    0 Frequency            Hz",
          "         0    0    0    0 NONE                 NONE",
          "         0    0    0    0 NONE                 NONE",
          "         0    0    0    0 NONE                 NONE",
          "  1.00000E+00  1.000000000000E+00  0.000000000000E+00",
          "  2.00000E+00  2.000000000000E+00 -1.000000000000E+00",
          "    -1"};
}
std::string join(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

TEST(Uff58, ReadsSeveralDatasetsByColumn) {
  const auto path = testing::test_data_path("frf/three_functions.uff");
  const auto functions = parse_uff58(io::read_file(path));
  ASSERT_EQ(functions.size(), 3u);  // dataset 151 skipped
  EXPECT_EQ(functions[0].function_type, 4);
  EXPECT_EQ(functions[0].response_node, 12);
  EXPECT_EQ(functions[0].ordinate_units, "m/s^2");
  EXPECT_EQ(functions[1].function_type, 6);
  // Fields that run together: a 10-digit function id right after the type, a 20-character
  // ordinate with a 3-digit Fortran 'D' exponent.
  EXPECT_EQ(functions[2].function_id, 1234567890);
  EXPECT_EQ(functions[2].response_direction, -1);
  EXPECT_EQ(functions[0].ordinate(2), Complex(-1.234567890123e-100, -2.0));

  const auto frfs = read_uff58_frf(path);
  ASSERT_EQ(frfs.size(), 2u);
  const auto& a = frfs[0];
  EXPECT_EQ(a.name, "Point FRF 12:+Z/1:+Z");
  EXPECT_EQ(a.response_node, 12);
  EXPECT_EQ(a.reference_direction, 3);
  ASSERT_EQ(a.data.num_frequencies(), 3);
  EXPECT_EQ(a.data.frequencies()(1), 2.5 * kTwoPi);
  EXPECT_EQ(a.data.at(0)(0, 0), Complex(0.5, -0.25));
  EXPECT_EQ(a.data.at(1)(0, 0), Complex(-1.5, 0.125));
  ASSERT_TRUE(a.data.has_coherence());  // matched from the type-6 function on the same nodes
  EXPECT_EQ(a.data.coherence()[0](0, 0), 0.99);
  EXPECT_EQ(a.data.coherence()[2](0, 0), 0.125);
  // Even spacing: x_k = 0.5 + 0.25 k Hz; single precision E13.5 values.
  const auto& b = frfs[1];
  ASSERT_EQ(b.data.num_frequencies(), 4);
  EXPECT_FALSE(b.data.has_coherence());
  EXPECT_EQ(b.data.frequencies()(3), 1.25 * kTwoPi);
  EXPECT_EQ(b.data.at(1)(0, 0), Complex(3.0, -4.0));
  EXPECT_EQ(b.data.at(3)(0, 0), Complex(-0.125, 0.0625));
}

TEST(Uff58, BadFilesNameTheLine) {
  auto lines = minimal_dataset();
  EXPECT_NO_THROW(parse_uff58_frf(join(lines)));
  // Truncated: last data line and delimiter missing.
  auto truncated = lines;
  truncated.resize(14);
  EXPECT_EQ(uff_message(join(truncated)),
            "t.unv:14: truncated dataset 58 (line 2): no closing '-1' after record 12 (3 of 6 "
            "values)");
  // Fewer points than declared.
  auto short_data = lines;
  short_data.erase(short_data.begin() + 14);
  EXPECT_EQ(uff_message(join(short_data)),
            "t.unv:15: truncated record 12: expected 6 values (2 points), got 3");
  // Records missing.
  auto no_records = std::vector<std::string>(lines.begin(), lines.begin() + 9);
  no_records.push_back("    -1");
  EXPECT_EQ(uff_message(join(no_records)),
            "t.unv:10: truncated dataset 58 (line 2): record 8 missing");
  // Duplicate / decreasing frequency.
  auto duplicate = lines;
  duplicate[14] = "  1.00000E+00  2.000000000000E+00 -1.000000000000E+00";
  EXPECT_EQ(uff_message(join(duplicate)),
            "t.unv:2: dataset 58: frequencies must be strictly increasing, got 1 after 1 at "
            "point 2");
  auto negative = lines;
  negative[13] = " -1.00000E+00  1.000000000000E+00  0.000000000000E+00";
  EXPECT_EQ(uff_message(join(negative)), "t.unv:2: dataset 58: negative frequency -1 at point 1");
  auto nan = lines;
  nan[14] = "  2.00000E+00                 NaN -1.000000000000E+00";
  EXPECT_EQ(uff_message(join(nan)),
            "t.unv:15: record 12 columns 14-33: expected a finite number, got 'NaN'");
  auto units = lines;
  units[9] = "        18    0    0    0 Frequency            kHz";
  EXPECT_EQ(uff_message(join(units)),
            "t.unv:10: record 8 (dataset 58 of line 2): unknown abscissa unit 'kHz' (expected Hz "
            "or rad/s)");
  auto real = lines;
  real[8] = "         4         2         0  0.00000E+00  0.00000E+00  0.00000E+00";
  EXPECT_EQ(uff_message(join(real)),
            "t.unv:15: record 12: more values than the 2 points record 7 declares");
  auto type = lines;
  type[8] = "         7         2         0  0.00000E+00  0.00000E+00  0.00000E+00";
  EXPECT_EQ(uff_message(join(type)),
            "t.unv:9: record 7 ordinate data type: expected 2, 4 (real) or 5, 6 (complex), got 7");
  auto bad_int = lines;
  bad_int[7] = "    x         1    1         0 NONE               1   3 NONE               1   3";
  EXPECT_EQ(uff_message(join(bad_int)),
            "t.unv:8: record 6 function type (columns 1-5): expected an integer, got 'x'");
  auto coherence_only = lines;
  coherence_only[7][4] = '6';
  EXPECT_EQ(uff_message(join(coherence_only)),
            "t.unv: no FRF (dataset 58 with function type 4) in the file (1 dataset-58 functions "
            "read)");
  EXPECT_EQ(uff_message("  151\n"), "t.unv:1: expected a dataset delimiter '    -1', got '151'");
  EXPECT_EQ(uff_message("    -1\n  151\nabc\n"),
            "t.unv:3: truncated file: dataset 151 (line 2) has no closing '-1'");
}

TEST(Uff58, WriteThenReadKeepsTheFormatsPrecision) {
  const Matrix r = testing::random_matrix(25, 3, 11);
  Vector w(25);
  std::vector<ComplexMatrix> h;
  std::vector<Matrix> g;
  for (Index k = 0; k < 25; ++k) {
    w(k) = kTwoPi * std::pow(10.0, -1.0 + 0.2 * static_cast<double>(k));
    h.push_back(ComplexMatrix::Constant(1, 1, Complex(r(k, 1), r(k, 2)) * std::pow(10.0, -k)));
    g.push_back(Matrix::Constant(1, 1, 0.5 + 0.5 * std::tanh(r(k, 0))));
  }
  UffFrf frf{lti::FrequencyResponse(w, h, g), 5, 2, 1, -3, "round trip"};
  const auto back = parse_uff58_frf(format_uff58({frf, frf}));
  ASSERT_EQ(back.size(), 2u);
  for (const auto& b : back) {
    EXPECT_EQ(b.response_node, 5);
    EXPECT_EQ(b.reference_direction, -3);
    ASSERT_TRUE(b.data.has_coherence());
    for (Index k = 0; k < 25; ++k) {
      // Abscissa E13.5: 6 significant digits (half a unit in the 6th: 5e-6 relative), times 2 pi.
      EXPECT_NEAR(b.data.frequencies()(k), w(k), 5e-6 * w(k));
      // Ordinate E20.12: 13 significant digits per part.
      const Complex e = b.data.at(k)(0, 0) - h[k](0, 0);
      EXPECT_LE(std::abs(e.real()), 5e-13 * std::abs(h[k](0, 0).real()));
      EXPECT_LE(std::abs(e.imag()), 5e-13 * std::abs(h[k](0, 0).imag()));
      EXPECT_NEAR(b.data.coherence()[k](0, 0), g[k](0, 0), 5e-13);
    }
  }
}

// ---------------------------------------------------------------- 58b

// IEEE 754 bytes of values in the given order, built here bit by bit (not by the library).
std::string ieee_bytes(const std::vector<double>& values, bool single, bool big_endian) {
  std::string out;
  for (double v : values) {
    std::uint64_t bits = 0;
    int size = 8;
    if (single) {
      const float f = static_cast<float>(v);
      std::uint32_t b32 = 0;
      std::memcpy(&b32, &f, 4);
      bits = b32;
      size = 4;
    } else {
      std::memcpy(&bits, &v, 8);
    }
    for (int i = 0; i < size; ++i) {
      const int shift = 8 * (big_endian ? size - 1 - i : i);
      out += static_cast<char>((bits >> shift) & 0xFF);
    }
  }
  return out;
}

// A 58b dataset: the header line, records 1..11 of minimal_dataset with record 7 replaced, the
// bytes, then the closing delimiter (right after the bytes, as pyuff writes it, or on a new line).
std::string binary_dataset(const std::string& record7, const std::string& bytes, int ordering,
                           bool newline_before_delimiter, std::size_t declared_bytes = 0) {
  std::vector<std::string> lines = minimal_dataset();
  char header[120];
  std::snprintf(header, sizeof header, "%6d%c%6d%6d%12d%12zu%6d%6d%12d%12d", 58, 'b', ordering, 2,
                11, declared_bytes ? declared_bytes : bytes.size(), 0, 0, 0, 0);
  lines[1] = header;
  lines[8] = record7;
  std::string out;
  for (std::size_t k = 0; k < 13; ++k) out += lines[k] + "\n";
  return out + bytes + (newline_before_delimiter ? "\n" : "") + "    -1\n";
}

TEST(Uff58b, ReadsBinaryDatasetsOfBothPrecisionsAndByteOrders) {
  // Complex single, even spacing (x = 10 + 0.5 k), big endian; bytes that include '\n' (0x0A)
  // and '-1'-looking text must not confuse the reader.
  const std::vector<double> single = {1.5, -2.0, 10.0, 0.25, -0.125, 1.0e-3};
  const std::string even =
      binary_dataset("         5         3         1  1.00000E+01  5.00000E-01  0.00000E+00",
                     ieee_bytes(single, true, true), 2, false);
  // Complex double, uneven, little endian: x, re, im per point; 2.0000000000000004 needs double.
  const std::vector<double> uneven = {1.0, 3.0, -4.0, 2.0000000000000004, 1e-300, 7.0};
  const std::string odd =
      binary_dataset("         6         2         0  0.00000E+00  0.00000E+00  0.00000E+00",
                     ieee_bytes(uneven, false, false), 1, true);
  // ASCII dataset after the binary ones: the line numbers of its errors still count every line.
  const auto functions = parse_uff58(even + odd + join(minimal_dataset()), "t.unv");
  ASSERT_EQ(functions.size(), 3u);
  ASSERT_EQ(functions[0].abscissa.size(), 3);
  EXPECT_EQ(functions[0].ordinate_type, 5);
  EXPECT_TRUE(functions[0].even_spacing);
  for (Index k = 0; k < 3; ++k) {
    EXPECT_EQ(functions[0].abscissa(k), 10.0 + 0.5 * static_cast<double>(k));
    EXPECT_EQ(functions[0].ordinate(k).real(), static_cast<float>(single[2 * k]));
    EXPECT_EQ(functions[0].ordinate(k).imag(), static_cast<float>(single[2 * k + 1]))
        << std::hexfloat << functions[0].ordinate(k).imag();
  }
  ASSERT_EQ(functions[1].abscissa.size(), 2);
  EXPECT_EQ(functions[1].abscissa(1), 2.0000000000000004);
  EXPECT_EQ(functions[1].ordinate(0), Complex(3.0, -4.0));
  EXPECT_EQ(functions[1].ordinate(1), Complex(1e-300, 7.0));
  EXPECT_EQ(functions[2].ordinate(1), Complex(2.0, -1.0));
  // The ASCII dataset starts after the 15 lines of text the two binary ones hold plus the
  // newlines inside their bytes.
  const std::string all = even + odd;
  EXPECT_EQ(functions[2].first_line,
            static_cast<std::size_t>(std::count(all.begin(), all.end(), '\n')) + 2);
}

TEST(Uff58b, WriteThenReadIsBitExactInBothByteOrders) {
  const Matrix r = testing::random_matrix(40, 3, 12);
  Vector w(40);
  std::vector<ComplexMatrix> h;
  std::vector<Matrix> g;
  for (Index k = 0; k < 40; ++k) {
    w(k) = kTwoPi * 0.1 * std::pow(1.17, static_cast<double>(k));
    h.push_back(ComplexMatrix::Constant(1, 1, Complex(r(k, 1), r(k, 2)) / (1.0 + k * k)));
    g.push_back(Matrix::Constant(1, 1, 0.5 + 0.5 * std::tanh(r(k, 0))));
  }
  const UffFrf frf{lti::FrequencyResponse(w, h, g), 7, 1, 2, -1, "binary"};
  for (bool big : {false, true}) {
    const std::string text = format_uff58b({frf, frf}, big);
    EXPECT_NE(
        text.find(big ? "    58b     2     2          11" : "    58b     1     2          11"),
        std::string::npos);
    const auto back = parse_uff58_frf(text);
    ASSERT_EQ(back.size(), 2u);
    for (const auto& b : back) {
      EXPECT_EQ(b.response_node, 7);
      ASSERT_TRUE(b.data.has_coherence());
      for (Index k = 0; k < 40; ++k) {
        // Hz in double, times 2 pi back: the frequency to one rounding of each conversion.
        EXPECT_NEAR(b.data.frequencies()(k), w(k), 4e-16 * w(k));
        EXPECT_EQ(b.data.at(k)(0, 0), h[k](0, 0));
        EXPECT_EQ(b.data.coherence()[k](0, 0), g[k](0, 0));
      }
    }
  }
}

TEST(Uff58b, BadBinaryDatasetsNameTheProblem) {
  const std::string r7 = "         6         2         0  0.00000E+00  0.00000E+00  0.00000E+00";
  const std::string bytes = ieee_bytes({1, 2, 3, 4, 5, 6}, false, false);
  auto header = [](const std::string& text, const std::string& line) {
    std::string out = text;
    const std::size_t a = out.find('\n') + 1;
    out.replace(a, out.find('\n', a) - a, line);
    return out;
  };
  const std::string good = binary_dataset(r7, bytes, 1, true);
  EXPECT_EQ(uff_message(good), "no exception");
  EXPECT_EQ(uff_message(header(good, "    58b     3     2          11          48")),
            "t.unv:2: 58b header byte ordering (columns 8-13): expected 1 (little endian) or 2 "
            "(big endian), got 3");
  EXPECT_EQ(uff_message(header(good, "    58b     1     3          11          48")),
            "t.unv:2: 58b header floating-point format (columns 14-19): expected 2 (IEEE 754), "
            "got 3 (1 = DEC VMS, 3 = IBM are not supported)");
  EXPECT_EQ(uff_message(header(good, "    58b     1     2          12          48")),
            "t.unv:2: 58b header ASCII lines (columns 20-31): expected 11 (records 1-11), got 12");
  EXPECT_EQ(uff_message(header(good, "    58b     1     2          11")),
            "t.unv:2: 58b header bytes (columns 32-43): missing");
  EXPECT_EQ(uff_message(binary_dataset(r7, bytes, 1, true, 40)),
            "t.unv:2: 58b header bytes: expected 48 (2 points of 3 x 8 bytes), got 40");
  // The declared bytes run past the end of the file.
  EXPECT_THAT(uff_message(good.substr(0, good.size() - 20)),
              HasSubstr("truncated 58b record 12: expected 48 bytes, the file has 36"));
  // No delimiter after the bytes: the message names the dataset's own line (2), which the
  // reader must keep after re-splitting the text that follows the bytes (fuzz_uff58 found a
  // dangling reference there).
  std::string no_end = good;
  no_end.replace(no_end.rfind("    -1"), 6, "     1");
  EXPECT_THAT(uff_message(no_end), HasSubstr("58b (line 2): expected the closing '    -1' right "
                                             "after the 48 bytes of record 12"));
  // A NaN value.
  EXPECT_THAT(uff_message(binary_dataset(
                  r7, ieee_bytes({1, 2, std::nan(""), 4, 5, 6}, false, false), 1, true)),
              HasSubstr("58b record 12 value 3: expected a finite number"));
}

// ---------------------------------------------------------------- .mat

class MatFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    directory_ =
        std::filesystem::temp_directory_path() /
        ("kestrel_frf_mat_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(directory_);
  }
  void TearDown() override { std::filesystem::remove_all(directory_); }

  // Writes variables with matio directly (independent of write_frf_mat).
  struct Variable {
    std::string name;
    std::vector<std::size_t> dims;
    std::vector<double> re, im;  // im empty: real
  };
  std::filesystem::path write(const std::string& file, const std::vector<Variable>& variables) {
    const auto path = directory_ / file;
    mat_t* mat = Mat_CreateVer(path.string().c_str(), nullptr, MAT_FT_MAT5);
    EXPECT_NE(mat, nullptr);
    for (auto v : variables) {
      mat_complex_split_t split{v.re.data(), v.im.data()};
      matvar_t* var =
          Mat_VarCreate(v.name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, static_cast<int>(v.dims.size()),
                        v.dims.data(), v.im.empty() ? static_cast<void*>(v.re.data()) : &split,
                        v.im.empty() ? 0 : MAT_F_COMPLEX);
      EXPECT_EQ(Mat_VarWrite(mat, var, MAT_COMPRESSION_NONE), 0);
      Mat_VarFree(var);
    }
    Mat_Close(mat);
    return path;
  }
  // A field or variable value for a structure: numeric (re/im), text, or a 1 x 1 cell of text.
  struct Value {
    std::vector<std::size_t> dims;
    std::vector<double> re, im;
    std::string text;   // class char when not empty
    bool cell = false;  // text wrapped in a 1 x 1 cell (as MATLAB stores InputName)
  };
  static matvar_t* create(const char* name, const Value& v) {
    if (!v.text.empty()) {
      std::vector<std::uint16_t> units(v.text.begin(), v.text.end());  // UTF-16, as MATLAB
      std::size_t dims[2] = {1, units.size()};
      matvar_t* text = Mat_VarCreate(v.cell ? nullptr : name, MAT_C_CHAR, MAT_T_UINT16, 2, dims,
                                     units.data(), 0);
      if (!v.cell) return text;
      std::size_t one[2] = {1, 1};
      matvar_t* cell = Mat_VarCreate(name, MAT_C_CELL, MAT_T_CELL, 2, one, nullptr, 0);
      Mat_VarSetCell(cell, 0, text);
      return cell;
    }
    std::vector<double> re = v.re, im = v.im;
    mat_complex_split_t split{re.data(), im.data()};
    std::vector<std::size_t> dims = v.dims;
    return Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, static_cast<int>(dims.size()),
                         dims.data(), im.empty() ? static_cast<void*>(re.data()) : &split,
                         im.empty() ? 0 : MAT_F_COMPLEX);
  }
  // Writes 1 x 1 structures (name -> fields) and plain variables with matio.
  std::filesystem::path write_mat(
      const std::string& file,
      const std::vector<std::pair<std::string, std::vector<std::pair<std::string, Value>>>>&
          structures,
      const std::vector<std::pair<std::string, Value>>& variables = {}) {
    const auto path = directory_ / file;
    mat_t* mat = Mat_CreateVer(path.string().c_str(), nullptr, MAT_FT_MAT5);
    EXPECT_NE(mat, nullptr);
    for (const auto& [name, fields] : structures) {
      std::vector<const char*> names;
      for (const auto& f : fields) names.push_back(f.first.c_str());
      std::size_t one[2] = {1, 1};
      matvar_t* s = Mat_VarCreateStruct(name.c_str(), 2, one, names.data(),
                                        static_cast<unsigned>(names.size()));
      for (const auto& [field, value] : fields)
        Mat_VarSetStructFieldByName(s, field.c_str(), 0, create(nullptr, value));
      EXPECT_EQ(Mat_VarWrite(mat, s, MAT_COMPRESSION_NONE), 0);
      Mat_VarFree(s);
    }
    for (const auto& [name, value] : variables) {
      matvar_t* v = create(name.c_str(), value);
      EXPECT_EQ(Mat_VarWrite(mat, v, MAT_COMPRESSION_NONE), 0);
      Mat_VarFree(v);
    }
    Mat_Close(mat);
    return path;
  }
  std::string message(const std::filesystem::path& path) {
    try {
      read_frf_mat(path);
    } catch (const InvalidInput& e) {
      return std::string(e.what()).substr(path.string().size());
    }
    return "no exception";
  }
  std::filesystem::path directory_;
};

TEST_F(MatFiles, VectorResponseOverHertz) {
  const auto path = write("f.mat", {{"f", {1, 3}, {0.5, 1.0, 2.0}, {}},
                                    {"H", {3, 1}, {1.0, 2.0, 3.0}, {-1.0, 0.0, 0.5}}});
  const auto data = read_frf_mat(path);
  ASSERT_EQ(data.num_frequencies(), 3);
  EXPECT_EQ(data.frequencies()(0), 0.5 * kTwoPi);
  EXPECT_EQ(data.at(0)(0, 0), Complex(1.0, -1.0));
  EXPECT_EQ(data.at(2)(0, 0), Complex(3.0, 0.5));
}

TEST_F(MatFiles, ThreeDimensionalResponseIsColumnMajor) {
  // H(i, j, k) = (i + 1) + 10 (j + 1) + 100 k + 1j k, ny = 2, nu = 3, nw = 2.
  std::vector<double> re, im;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 2; ++i) {
        re.push_back((i + 1) + 10 * (j + 1) + 100 * k);
        im.push_back(k);
      }
  std::vector<double> coherence(re.size(), 0.75);
  const auto path = write("h3.mat", {{"w", {2, 1}, {1.0, 10.0}, {}},
                                     {"H", {2, 3, 2}, re, im},
                                     {"coherence", {2, 3, 2}, coherence, {}}});
  const auto data = read_frf_mat(path);
  EXPECT_EQ(data.num_outputs(), 2);
  EXPECT_EQ(data.num_inputs(), 3);
  EXPECT_EQ(data.frequencies()(1), 10.0);
  EXPECT_EQ(data.at(1)(1, 2), Complex(2 + 30 + 100, 1));
  EXPECT_EQ(data.at(0)(0, 1), Complex(1 + 20, 0));
  EXPECT_EQ(data.coherence()[1](1, 0), 0.75);
}

TEST_F(MatFiles, BadVariablesAreNamed) {
  EXPECT_THAT(message(write("a.mat", {{"H", {2, 1}, {1, 2}, {}}})),
              HasSubstr(": no frequency variable: expected 'w' (rad/s), 'f' (Hz) or 'freq'"));
  EXPECT_EQ(message(write("b.mat", {{"w", {2, 1}, {1, 2}, {}}})),
            ": no response variable: expected 'H' or 'resp' beside 'w'; variables found: w (2 x 1)");
  EXPECT_EQ(message(write("c.mat", {{"w", {2, 1}, {2, 1}, {}}, {"H", {2, 1}, {1, 2}, {}}})),
            ": variable 'w': frequencies must be strictly increasing, got 1 after 2 at entry 2");
  EXPECT_EQ(message(write("d.mat", {{"w", {2, 1}, {1, NAN}, {}}, {"H", {2, 1}, {1, 2}, {}}})),
            ": variable 'w': entry 2 is not finite (NaN or Inf)");
  EXPECT_EQ(message(write("e.mat", {{"w", {2, 1}, {-1, 1}, {}}, {"H", {2, 1}, {1, 2}, {}}})),
            ": variable 'w': negative frequency -1 at entry 1");
  EXPECT_EQ(message(write("g.mat", {{"w", {2, 1}, {1, 2}, {}}, {"H", {3, 1}, {1, 2, 3}, {}}})),
            ": variable 'H': expected 2 entries (one per frequency), got 3 x 1");
  EXPECT_EQ(message(write("h.mat", {{"w", {2, 1}, {1, 2}, {}},
                                    {"H", {2, 2, 3}, std::vector<double>(12, 1.0), {}}})),
            ": variable 'H': expected ny x nu x 2, got 2 x 2 x 3");
  EXPECT_EQ(
      message(write("i.mat", {{"w", {2, 1}, {1, 2}, {}}, {"H", {2, 1}, {1, 2}, {0, INFINITY}}})),
      ": variable 'H': entry 2 is not finite (NaN or Inf)");
  EXPECT_EQ(message(write("j.mat", {{"w", {2, 1}, {1, 2}, {}},
                                    {"H", {2, 1}, {1, 2}, {}},
                                    {"coherence", {2, 1}, {0.5, 1.5}, {}}})),
            ": variable 'coherence': entry 2 = 1.5 is outside [0, 1]");
  EXPECT_EQ(message(write("k.mat", {{"w", {2, 2}, {1, 2, 3, 4}, {}}})),
            ": variable 'w': expected a vector, got 2 x 2");
  const auto text = directory_ / "not.mat";
  io::write_file_atomically(text, "freq_hz,re,im\n1,1,0\n");
  EXPECT_EQ(message(text), ": cannot open as a MATLAB .mat file (v4, v5 or v7.3)");
}

// MATLAB's frd as s = struct(sys): Frequency N x 1, ResponseData ny x nu x N complex,
// FrequencyUnit text, and the fields a reader must step over (Ts, a cell of names).
TEST_F(MatFiles, FrdStructureIsReadWithItsFrequencyUnit) {
  // ResponseData(i, j, k) = (i + 1) + 10 (j + 1) + 100 k + 1j k, ny = 2, nu = 1, N = 3.
  std::vector<double> re, im;
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 2; ++i) {
      re.push_back((i + 1) + 10 + 100 * k);
      im.push_back(k);
    }
  const Value frequency{{3, 1}, {0.5, 1.0, 4.0}, {}, "", false};
  const Value response{{2, 1, 3}, re, im, "", false};
  auto frd = [&](const std::string& unit, const std::string& time_unit) {
    std::vector<std::pair<std::string, Value>> fields = {
        {"Frequency", frequency},
        {"ResponseData", response},
        {"Ts", {{1, 1}, {0.0}, {}, "", false}},
        {"InputName", {{}, {}, {}, "u", true}}};
    if (!unit.empty()) fields.push_back({"FrequencyUnit", {{}, {}, {}, unit, false}});
    if (!time_unit.empty()) fields.push_back({"TimeUnit", {{}, {}, {}, time_unit, false}});
    return fields;
  };
  struct Case {
    std::string unit, time_unit;
    double scale;  // rad/s per unit
  };
  for (const Case& c : {Case{"Hz", "", kTwoPi}, Case{"rad/s", "", 1.0}, Case{"", "", 1.0},
                        Case{"rad/TimeUnit", "seconds", 1.0},
                        Case{"rad/TimeUnit", "milliseconds", 1e3},
                        Case{"cycles/TimeUnit", "minutes", kTwoPi / 60.0},
                        Case{"kHz", "", kTwoPi * 1e3}, Case{"rpm", "", kTwoPi / 60.0}}) {
    SCOPED_TRACE(c.unit + " " + c.time_unit);
    const auto path = write_mat("frd.mat", {{"sys", frd(c.unit, c.time_unit)}});
    const auto data = read_frf_mat(path);
    ASSERT_EQ(data.num_frequencies(), 3);
    EXPECT_EQ(data.num_outputs(), 2);
    EXPECT_EQ(data.num_inputs(), 1);
    for (Index k = 0; k < 3; ++k)
      EXPECT_DOUBLE_EQ(data.frequencies()(k), c.scale * frequency.re[static_cast<std::size_t>(k)]);
    EXPECT_EQ(data.at(2)(1, 0), Complex(2 + 10 + 200, 2));
    EXPECT_EQ(data.at(0)(0, 0), Complex(1 + 10, 0));
  }
  // Hz gives exactly what the plain f/H variables give.
  const auto plain = read_frf_mat(write("plain.mat", {{"f", {3, 1}, frequency.re, {}},
                                                      {"H", {2, 1, 3}, re, im}}));
  const auto hz = read_frf_mat(write_mat("hz.mat", {{"sys", frd("Hz", "")}}));
  EXPECT_EQ(hz.frequencies(), plain.frequencies());
  for (Index k = 0; k < 3; ++k) EXPECT_EQ(hz.at(k), plain.at(k));
}

TEST_F(MatFiles, FreqAndRespAsFrdataReturnsThem) {
  const std::vector<double> f = {1.0, 2.0}, re = {1.0, 0.5}, im = {-1.0, 0.25};
  const auto hz = read_frf_mat(write_mat("a.mat", {},
                                         {{"freq", {{2, 1}, f, {}, "", false}},
                                          {"resp", {{1, 1, 2}, re, im, "", false}},
                                          {"FrequencyUnit", {{}, {}, {}, "Hz", false}}}));
  EXPECT_EQ(hz.frequencies()(1), 2.0 * kTwoPi);
  EXPECT_EQ(hz.at(1)(0, 0), Complex(0.5, 0.25));
  // Without FrequencyUnit: MATLAB's default, rad/TimeUnit with TimeUnit seconds.
  const auto rad = read_frf_mat(write_mat("b.mat", {},
                                          {{"freq", {{2, 1}, f, {}, "", false}},
                                           {"resp", {{2, 1}, re, im, "", false}}}));
  EXPECT_EQ(rad.frequencies()(1), 2.0);
}

TEST_F(MatFiles, FrdErrorsListWhatTheFileHolds) {
  const Value two{{2, 1}, {1, 2}, {}, "", false};
  EXPECT_EQ(message(write_mat("a.mat", {{"s", {{"a", two}, {"b", two}}}}, {{"x", two}})),
            ": no frequency variable: expected 'w' (rad/s), 'f' (Hz) or 'freq' (rad/s, or the "
            "unit in 'FrequencyUnit'), or a MATLAB frd saved as a structure with fields "
            "Frequency and ResponseData (struct(sys)); variables found: s (1 x 1 struct: a, b), "
            "x (2 x 1)");
  EXPECT_EQ(message(write_mat("b.mat", {{"sys",
                                         {{"Frequency", two},
                                          {"ResponseData", two},
                                          {"FrequencyUnit", {{}, {}, {}, "furlongs", false}}}}})),
            ": variable 'sys', field 'FrequencyUnit': FrequencyUnit 'furlongs': expected rad/s, "
            "Hz, kHz, MHz, GHz, rpm, rad/TimeUnit or cycles/TimeUnit");
  EXPECT_EQ(message(write_mat("c.mat", {{"sys", {{"Frequency", two},
                                                 {"ResponseData", {{3, 1}, {1, 2, 3}, {}, "", false}}}}})),
            ": variable 'sys', field 'ResponseData': expected 2 entries (one per frequency), got "
            "3 x 1");
  EXPECT_EQ(message(write_mat("d.mat", {}, {{"freq", two}, {"G", two}})),
            ": no response variable: expected 'H' or 'resp' beside 'freq'; variables found: G "
            "(2 x 1), freq (2 x 1)");
  EXPECT_EQ(message(write_mat("e.mat", {{"one", {{"Frequency", two}, {"ResponseData", two}}},
                                        {"two", {{"Frequency", two}, {"ResponseData", two}}}})),
            ": several frd structures (one, two): save one per file");
}

// The walk checks a structure's fields as it checks variables: a field whose dimensions
// declare more values than its data hold is refused before matio allocates them.
TEST_F(MatFiles, CorruptStructureFieldIsRefused) {
  const Value frequency{{3, 1}, {1, 2, 3}, {}, "", false};
  const Value response{{1, 1, 3}, {1, 2, 3}, {0, 0, 0}, "", false};
  const auto path =
      write_mat("bad.mat", {{"sys", {{"Frequency", frequency}, {"ResponseData", response}}}});
  std::string bytes = io::read_file(path);
  // ResponseData's dimensions subelement: miINT32 (5), 12 bytes, 1, 1, 3 (little endian).
  const std::int32_t pattern[5] = {5, 12, 1, 1, 3};
  const std::string needle(reinterpret_cast<const char*>(pattern), sizeof pattern);
  const auto at = bytes.find(needle);
  ASSERT_NE(at, std::string::npos);
  const std::int32_t huge = 300000000;
  std::memcpy(bytes.data() + at + 16, &huge, 4);
  io::write_file_atomically(path, bytes);
  EXPECT_THAT(message(path), HasSubstr("field 'ResponseData'"));
  EXPECT_THAT(message(path), HasSubstr("declare 300000000 values, its real part holds 3"));
}

TEST_F(MatFiles, WriteThenReadIsBitExact) {
  for (const MatVersion version : {MatVersion::kV5, MatVersion::kV73}) {
    const Matrix r = testing::random_matrix(2 * 3 * 2 + 1, 10, 5);
    Vector w(10);
    std::vector<ComplexMatrix> h;
    std::vector<Matrix> g;
    for (Index k = 0; k < 10; ++k) {
      w(k) = 0.5 * static_cast<double>(k + 1) + 0.1 * std::abs(r(12, k));
      ComplexMatrix hk(2, 3);
      for (Index e = 0; e < 6; ++e) hk(e) = Complex(r(e, k), r(6 + e, k));
      h.push_back(hk);
      g.push_back(Matrix::Constant(2, 3, 0.5));
    }
    const lti::FrequencyResponse data(w, h, g);
    const auto path = directory_ / "round.mat";
    if (!write_frf_mat(path, data, version)) {
      ASSERT_EQ(version, MatVersion::kV73);
      GTEST_SKIP() << "matio without HDF5: no v7.3";
    }
    const auto back = read_frf_mat(path);
    EXPECT_EQ(back.frequencies(), w);
    for (Index k = 0; k < 10; ++k) {
      EXPECT_EQ(back.at(k), h[k]);
      EXPECT_EQ(back.coherence()[k], g[k]);
    }
  }
}

}  // namespace
}  // namespace kestrel::weights
