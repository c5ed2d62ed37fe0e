// The generated controller module: constants that round-trip, deterministic output, and the
// module compiled with the target flags and stepped against reference_step bit for bit.
#include "kestrel/codegen/state_space_module.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/lti/discretization.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "test_support.hpp"

namespace kestrel::codegen {
namespace {

namespace fs = std::filesystem;

lti::StateSpace random_discrete(Index n, Index m, Index p, std::uint64_t seed) {
  const Matrix A = 0.9 * testing::random_stable_matrix(n, seed) / (1.0 + n);
  return lti::StateSpace(Matrix::Identity(n, n) + 1e-2 * A, testing::random_matrix(n, m, seed + 1),
                         testing::random_matrix(p, n, seed + 2),
                         testing::random_matrix(p, m, seed + 3), 1e-4);
}

TEST(StateSpaceModule, ConstantsRoundTrip) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-300, 300);
  std::vector<double> values = {
      0.0, -0.0, 1.0, 0.1, 1.0 / 3.0, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 3.0};
  for (int k = 0; k < 2000; ++k) values.push_back(std::ldexp(mantissa(rng), exponent(rng)));
  for (double v : values) {
    const std::string d = format_constant(v, Precision::float64);
    EXPECT_EQ(std::strtod(d.c_str(), nullptr), v) << d;
    EXPECT_EQ(std::signbit(std::strtod(d.c_str(), nullptr)), std::signbit(v)) << d;
    const float f = static_cast<float>(v);
    if (!std::isfinite(f)) continue;
    const std::string s = format_constant(v, Precision::float32);
    ASSERT_EQ(s.back(), 'f');
    EXPECT_EQ(std::strtof(s.substr(0, s.size() - 1).c_str(), nullptr), f) << s;
  }
  EXPECT_EQ(format_constant(3.0, Precision::float32), "3.0f");  // "3f" is not a float literal
}

TEST(StateSpaceModule, GenerationIsDeterministicAndHashesTheData) {
  const lti::StateSpace sys = random_discrete(4, 2, 3, 11);
  ModuleOptions options;
  options.name = "ctl";
  const GeneratedModule a = generate_state_space_module(sys, options);
  const GeneratedModule b = generate_state_space_module(sys, options);
  EXPECT_EQ(a.header, b.header);
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.multiply_adds, 4 * 6 + 3 * 6);
  Matrix D = sys.D();
  D(0, 0) = std::nextafter(D(0, 0), 1e300);  // one ulp
  const GeneratedModule c = generate_state_space_module(
      lti::StateSpace(sys.A(), sys.B(), sys.C(), D, sys.sample_time()), options);
  EXPECT_NE(c.data_hash, a.data_hash);
  EXPECT_EQ(a.header.find("Generated on"), std::string::npos);  // no timestamps
  EXPECT_NE(a.header.find("kestrel 0.1.0"), std::string::npos);
}

TEST(StateSpaceModule, BadInputIsNamed) {
  const lti::StateSpace sys = random_discrete(2, 1, 1, 3);
  ModuleOptions options;
  auto expect_error = [&](const lti::StateSpace& model, const ModuleOptions& o,
                          const std::string& fragment) {
    try {
      generate_state_space_module(model, o);
      FAIL() << "accepted: " << fragment;
    } catch (const InvalidInput& error) {
      EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos) << error.what();
    }
  };
  expect_error(lti::StateSpace(sys.A(), sys.B(), sys.C(), sys.D()), options, "discrete");
  ModuleOptions bad = options;
  bad.name = "2fast";
  expect_error(sys, bad, "name");
  bad = options;
  bad.name_space = "a::";
  expect_error(sys, bad, "namespace");
  bad = options;
  bad.output_min = Vector::Constant(2, -1.0);
  bad.output_max = Vector::Constant(2, 1.0);
  expect_error(sys, bad, "output limits");
  bad.output_min = Vector::Constant(1, 1.0);
  bad.output_max = Vector::Constant(1, -1.0);
  expect_error(sys, bad, "min <= max");
}

// The keyword check against the compiler itself: a word is refused as a namespace exactly when
// the system C++ compiler (-std=c++20) refuses `namespace WORD {}`. The words: every C++20
// keyword and alternative token, the identifiers with special meaning, and ordinary names.
TEST(StateSpaceModule, KeywordsAreRefusedExactlyWhenTheCompilerRefusesThem) {
  const std::vector<std::string> words = {
      "alignas", "alignof", "and", "and_eq", "asm", "auto", "bitand", "bitor", "bool", "break",
      "case", "catch", "char", "char8_t", "char16_t", "char32_t", "class", "compl", "concept",
      "const", "consteval", "constexpr", "constinit", "const_cast", "continue", "co_await",
      "co_return", "co_yield", "decltype", "default", "delete", "do", "double", "dynamic_cast",
      "else", "enum", "explicit", "export", "extern", "false", "float", "for", "friend", "goto",
      "if", "inline", "int", "long", "mutable", "namespace", "new", "noexcept", "not", "not_eq",
      "nullptr", "operator", "or", "or_eq", "private", "protected", "public", "register",
      "reinterpret_cast", "requires", "return", "short", "signed", "sizeof", "static",
      "static_assert", "static_cast", "struct", "switch", "template", "this", "thread_local",
      "throw", "true", "try", "typedef", "typeid", "typename", "union", "unsigned", "using",
      "virtual", "void", "volatile", "wchar_t", "while", "xor", "xor_eq",
      // not keywords: identifiers with special meaning, and ordinary names
      "final", "override", "import", "module", "main", "ctl", "controller", "int8_t", "Int",
      "classic", "do_", "for1"};
  // One file per word and one compiler run for all (each file is compiled on its own).
  const fs::path dir =
      fs::temp_directory_path() / ("kestrel_keywords_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string command = std::string(KESTREL_CXX_COMPILER) + " -std=c++20 -fsyntax-only";
  for (const auto& w : words) {
    std::ofstream(dir / ("w_" + w + ".cpp")) << "namespace " << w << " {}\n";
    command += " " + (dir / ("w_" + w + ".cpp")).string();
  }
  command += " 2> " + (dir / "errors.txt").string();
  const int status = std::system(command.c_str());
  const std::string errors = io::read_file(dir / "errors.txt");
  fs::remove_all(dir);
  ASSERT_NE(status, 0);  // the keywords failed
  std::set<std::string> refused_by_compiler;
  for (const auto& w : words)
    if (errors.find("w_" + w + ".cpp:") != std::string::npos) refused_by_compiler.insert(w);
  EXPECT_EQ(refused_by_compiler.size(), 92u);  // the C++20 keywords and alternative tokens
  for (const auto& w : words) {
    ModuleOptions options;
    options.name_space = w;
    bool refused = false;
    try {
      validate_names(options);
    } catch (const InvalidInput&) {
      refused = true;
    }
    EXPECT_EQ(refused, refused_by_compiler.count(w) == 1) << w;
  }
}

// Compiles the module and a driver that steps it over inputs.bin and writes outputs.bin.
class CompiledModule : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("kestrel_codegen_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  static std::string driver(const std::string& name, const std::string& real,
                            const std::string& name_space) {
    return "#include \"" + name + ".hpp\"\n#include <cstdio>\n#include <vector>\n" +
           (name_space.empty() ? std::string() : "using namespace " + name_space + ";\n") +
           "int main() {\n"
           "  using R = " +
           real +
           ";\n"
           "  std::FILE* in = std::fopen(\"inputs.bin\", \"rb\");\n"
           "  std::FILE* out = std::fopen(\"outputs.bin\", \"wb\");\n"
           "  if (!in || !out) return 3;\n"
           "  " +
           name +
           "_state a{}, b{};  // two instances: they must not interfere\n"
           "  " +
           name + "_init(" + name +
           "_default_params, a);\n"
           "  " +
           name + "_init(" + name +
           "_default_params, b);\n"
           "  R u[" +
           name + "_num_inputs > 0 ? " + name +
           "_num_inputs : 1];\n"
           "  R y[" +
           name + "_num_outputs > 0 ? " + name +
           "_num_outputs : 1];\n"
           "  R yb[" +
           name + "_num_outputs > 0 ? " + name +
           "_num_outputs : 1];\n"
           "  while (std::fread(u, sizeof(R), " +
           name + "_num_inputs, in) == " + name +
           "_num_inputs) {\n"
           "    const int status = static_cast<int>(" +
           name + "_step(" + name +
           "_default_params, a, u, y));\n"
           "    " +
           name + "_step(" + name +
           "_default_params, b, u, yb);\n"
           "    for (int i = 0; i < " +
           name +
           "_num_outputs; ++i) if (y[i] != yb[i] && y[i] == y[i]) return 4;\n"
           "    std::fwrite(&status, sizeof status, 1, out);\n"
           "    std::fwrite(y, sizeof(R), " +
           name +
           "_num_outputs, out);\n"
           "  }\n"
           "  std::fclose(in);\n  std::fclose(out);\n  return 0;\n}\n";
  }

  // Returns the exit status of the compiler (0 = compiled).
  int compile(const GeneratedModule& module, const std::string& real, const std::string& name_space,
              const std::string& extra) {
    io::write_file_atomically(dir_ / module.header_name, module.header);
    io::write_file_atomically(dir_ / module.source_name, module.source);
    const std::string name = module.header_name.substr(0, module.header_name.size() - 4);
    io::write_file_atomically(dir_ / "driver.cpp", driver(name, real, name_space));
    const std::string flags =
        "-std=c++17 -O2 -ffp-contract=off -Wall -Wextra -Wpedantic -Werror -Wconversion "
        "-Wdouble-promotion -Wshadow " +
        extra;
    const std::string command =
        "cd " + dir_.string() + " && " + KESTREL_CXX_COMPILER + " " + flags + " -c " +
        module.source_name + " -o module.o 2> build.log && " + KESTREL_CXX_COMPILER +
        " -std=c++17 -O2 " + extra + " driver.cpp module.o -o driver 2>> build.log";
    const int status = std::system(command.c_str());
    if (status != 0) ADD_FAILURE() << io::read_file(dir_ / "build.log");
    return status;
  }

  int run() { return std::system(("cd " + dir_.string() + " && ./driver").c_str()); }

  std::string undefined_symbols() {
    const std::string command = "cd " + dir_.string() + " && nm -uC module.o > symbols.txt";
    if (std::system(command.c_str()) != 0) return "nm failed";
    return io::read_file(dir_ / "symbols.txt");
  }

  template <typename T>
  void check_against_reference(const lti::StateSpace& sys, const ModuleOptions& options,
                               const std::string& extra_flags) {
    const GeneratedModule module = generate_state_space_module(sys, options);
    const std::string real = options.precision == Precision::float32 ? "float" : "double";
    ASSERT_EQ(compile(module, real, options.name_space, extra_flags), 0);
    // (Sanitizer instrumentation adds its own __asan_stack_malloc: checked uninstrumented only.)
    const std::string symbols = extra_flags.empty() ? undefined_symbols() : std::string();
    for (const char* forbidden : {"malloc", "operator new", "printf", "__cxa_throw", "calloc"})
      EXPECT_EQ(symbols.find(forbidden), std::string::npos) << forbidden << " in\n" << symbols;

    // Inputs: a random sequence with one NaN and one Inf step in it.
    const Index m = sys.num_inputs(), p = sys.num_outputs(), steps = 500;
    std::mt19937_64 rng(42);
    std::normal_distribution<double> normal;
    std::vector<T> inputs;
    for (Index k = 0; k < steps; ++k)
      for (Index j = 0; j < m; ++j) {
        T value = static_cast<T>(3.0 * normal(rng));
        if (k == 100 && j == 0) value = std::numeric_limits<T>::quiet_NaN();
        if (k == 200 && j == m - 1) value = std::numeric_limits<T>::infinity();
        inputs.push_back(value);
      }
    io::write_file_atomically(
        dir_ / "inputs.bin",
        std::string(reinterpret_cast<const char*>(inputs.data()), inputs.size() * sizeof(T)));
    ASSERT_EQ(run(), 0);
    const std::string raw = io::read_file(dir_ / "outputs.bin");
    const std::size_t row = sizeof(int) + static_cast<std::size_t>(p) * sizeof(T);
    ASSERT_EQ(raw.size(), static_cast<std::size_t>(steps) * row);

    ReferenceModule<T> reference = make_reference_module<T>(sys, options);
    std::vector<T> y(static_cast<std::size_t>(p));
    int faults = 0;
    for (Index k = 0; k < steps; ++k) {
      const int status =
          reference_step(reference, &inputs[static_cast<std::size_t>(k * m)], y.data());
      int generated_status = 0;
      std::memcpy(&generated_status, raw.data() + k * row, sizeof(int));
      ASSERT_EQ(generated_status, status) << "step " << k;
      faults += status != 0;
      ASSERT_EQ(std::memcmp(raw.data() + k * row + sizeof(int), y.data(), y.size() * sizeof(T)), 0)
          << "step " << k << ": outputs differ";
    }
    EXPECT_EQ(faults, 2);  // the NaN and the Inf step, each held
  }

  fs::path dir_;
};

TEST_F(CompiledModule, DoubleIsBitExactWithTheReference) {
  ModuleOptions options;
  options.name = "ctl_double";
  options.output_min =
      (Vector(3) << -2.0, -std::numeric_limits<double>::infinity(), -0.5).finished();
  options.output_max = (Vector(3) << 2.0, 1.0, std::numeric_limits<double>::infinity()).finished();
  check_against_reference<double>(random_discrete(6, 2, 3, 5), options, "");
}

TEST_F(CompiledModule, FloatIsBitExactWithTheFloatReference) {
  ModuleOptions options;
  options.name = "ctl_float";
  options.name_space = "target::control";
  options.precision = Precision::float32;
  check_against_reference<float>(random_discrete(4, 3, 2, 9), options, "");
}

TEST_F(CompiledModule, StaticGainAndSanitizers) {
  // n = 0 (a pure gain: zero-size arrays must not appear), under ASan + UBSan.
  ModuleOptions options;
  options.name = "gain_only";
  const lti::StateSpace gain(Matrix::Zero(0, 0), Matrix::Zero(0, 2), Matrix::Zero(2, 0),
                             testing::random_matrix(2, 2, 4), 1e-3);
  check_against_reference<double>(gain, options,
                                  "-fsanitize=address,undefined -fno-sanitize-recover=all");
}

}  // namespace
}  // namespace kestrel::codegen
