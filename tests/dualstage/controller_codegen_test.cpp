// The generated dual-stage controller against controller_step, on golden vectors recorded in a
// closed loop with the truth plant (Case 2 and Case 1 set-ups): bit for bit in double, within
// a bound in float; compiled with the target warning flags; no allocation symbols.
#include "kestrel/dualstage/controller_codegen.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <limits>

#include "dualstage_fixture.hpp"
#include "kestrel/dualstage/plant.hpp"
#include "kestrel/dualstage/simulation.hpp"
#include "kestrel/io/atomic_file.hpp"

namespace kestrel::dualstage {
namespace {

namespace fs = std::filesystem;

// 8 values per step: theta, omega, relative_rate, eta, eta_rate, yd, yd_rate, yd_accel.
std::vector<double> record_closed_loop(const ControllerModel& model, CaseId id, int steps) {
  const Scenario scenario = make_scenario(id, testing::dualstage_design().nominal);
  const TruthPlant plant(scenario.truth);
  ControllerData data = make_controller_data(model);
  PlantState x = plant.initial_state(scenario.reference.at(0.0).yd_rate);
  std::vector<double> record;
  const int substeps = 10;
  for (int k = 0; k < steps; ++k) {
    const double t = k * model.Ts;
    const Reference r = scenario.reference.at(t);
    Measurements y;
    y.theta = x[kTheta];
    y.omega = x[kOmega];
    y.relative_rate = x[kOmega] - scenario.base.rate(t);
    y.eta = x[kEta];
    y.eta_rate = x[kEtaRate];
    for (double v :
         {y.theta, y.omega, y.relative_rate, y.eta, y.eta_rate, r.yd, r.yd_rate, r.yd_accel})
      record.push_back(v);
    const ControlOutput u = controller_step(model, data, y, r);
    for (int s = 0; s < substeps; ++s)
      plant.rk4_step(t + s * model.Ts / substeps, model.Ts / substeps, x, {u.umy, u.uf},
                     scenario.base);
  }
  return record;
}

class GeneratedController : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("kestrel_dsgen_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Compiles the module with the target flags and a driver that replays inputs.bin (doubles,
  // converted to the module's real type) and writes status + umy + uf as doubles.
  void build(const codegen::GeneratedModule& module, const std::string& real,
             const std::string& extra = "") {
    io::write_file_atomically(dir_ / module.header_name, module.header);
    io::write_file_atomically(dir_ / module.source_name, module.source);
    const std::string n = module.header_name.substr(0, module.header_name.size() - 4);
    const std::string driver =
        "#include \"" + module.header_name +
        "\"\n#include <cstdio>\nusing namespace gen;\n"
        "int main() {\n  std::FILE* in = std::fopen(\"inputs.bin\", \"rb\");\n"
        "  std::FILE* out = std::fopen(\"outputs.bin\", \"wb\");\n  if (!in || !out) return 3;\n"
        "  " +
        n + "_state s{};\n  " + n + "_init(" + n +
        "_default_params, s);\n"
        "  double v[8];\n  while (std::fread(v, sizeof(double), 8, in) == 8) {\n"
        "    using R = " +
        real +
        ";\n"
        "    const " +
        n +
        "_measurements y{R(v[0]), R(v[1]), R(v[2]), R(v[3]), R(v[4])};\n"
        "    const " +
        n +
        "_reference r{R(v[5]), R(v[6]), R(v[7])};\n"
        "    " +
        n +
        "_outputs o{};\n"
        "    const double row[3] = {double(int(" +
        n + "_step(" + n +
        "_default_params, s, y, r, o))), double(o.umy), double(o.uf)};\n"
        "    std::fwrite(row, sizeof(double), 3, out);\n  }\n"
        "  std::fclose(in);\n  std::fclose(out);\n  return 0;\n}\n";
    io::write_file_atomically(dir_ / "driver.cpp", driver);
    const std::string cxx = KESTREL_CXX_COMPILER;
    const std::string command =
        "cd " + dir_.string() + " && " + cxx +
        " -std=c++17 -O2 -ffp-contract=off -Wall -Wextra -Wpedantic -Werror -Wconversion "
        "-Wdouble-promotion -Wshadow " +
        extra + " -c " + module.source_name + " -o module.o 2> build.log && " + cxx +
        " -std=c++17 -O2 " + extra +
        " driver.cpp module.o -o driver 2>> build.log && nm -uC module.o > symbols.txt";
    ASSERT_EQ(std::system(command.c_str()), 0) << io::read_file(dir_ / "build.log");
    const std::string symbols = io::read_file(dir_ / "symbols.txt");
    // (sanitizer instrumentation brings its own __asan_stack_malloc)
    for (const char* forbidden : {"malloc", "operator new", "printf", "__cxa_throw"})
      if (extra.empty())
        EXPECT_EQ(symbols.find(forbidden), std::string::npos) << forbidden << "\n" << symbols;
  }

  std::vector<double> replay(const std::vector<double>& inputs) {
    io::write_file_atomically(
        dir_ / "inputs.bin",
        std::string(reinterpret_cast<const char*>(inputs.data()), inputs.size() * sizeof(double)));
    EXPECT_EQ(std::system(("cd " + dir_.string() + " && ./driver").c_str()), 0);
    const std::string raw = io::read_file(dir_ / "outputs.bin");
    std::vector<double> rows(raw.size() / sizeof(double));
    std::memcpy(rows.data(), raw.data(), raw.size());
    return rows;
  }

  fs::path dir_;
};

codegen::ModuleOptions options(const std::string& name, codegen::Precision precision) {
  codegen::ModuleOptions o;
  o.name = name;
  o.name_space = "gen";
  o.precision = precision;
  return o;
}

TEST_F(GeneratedController, DoubleIsBitExactWithControllerStepForEveryCompensation) {
  for (Compensation compensation :
       {Compensation::adaptive, Compensation::nominal_linear, Compensation::none}) {
    ControllerOptions controller_options;
    controller_options.compensation = compensation;
    const ControllerModel model = make_controller(testing::dualstage_design(), controller_options);
    build(generate_controller_module(model, options("ds", codegen::Precision::float64)), "double");
    for (CaseId id : {CaseId::case2, CaseId::case1}) {
      std::vector<double> inputs = record_closed_loop(model, id, 3000);
      const std::vector<double> rows = replay(inputs);
      ASSERT_EQ(rows.size(), inputs.size() / 8 * 3);
      ControllerData data = make_controller_data(model);
      for (std::size_t k = 0; k < inputs.size() / 8; ++k) {
        const double* v = &inputs[8 * k];
        const ControlOutput u =
            controller_step(model, data, {v[0], v[1], v[2], v[3], v[4]}, {v[5], v[6], v[7]});
        ASSERT_EQ(rows[3 * k], 0.0) << "status at step " << k;
        ASSERT_EQ(std::memcmp(&rows[3 * k + 1], &u.umy, sizeof(double)), 0)
            << to_string(compensation) << " step " << k << ": " << rows[3 * k + 1] << " vs "
            << u.umy;
        ASSERT_EQ(std::memcmp(&rows[3 * k + 2], &u.uf, sizeof(double)), 0)
            << to_string(compensation) << " step " << k << ": " << rows[3 * k + 2] << " vs "
            << u.uf;
      }
    }
  }
}

TEST_F(GeneratedController, NonFiniteInputHoldsTheLastOutput) {
  const ControllerModel model = make_controller(testing::dualstage_design());
  build(generate_controller_module(model, options("guarded", codegen::Precision::float64)),
        "double");
  std::vector<double> inputs = record_closed_loop(model, CaseId::case2, 200);
  inputs[8 * 100 + 2] = std::numeric_limits<double>::quiet_NaN();  // relative_rate
  inputs[8 * 150 + 5] = std::numeric_limits<double>::infinity();   // yd
  const std::vector<double> rows = replay(inputs);
  EXPECT_EQ(rows[3 * 100], 1.0);
  EXPECT_EQ(rows[3 * 100 + 1], rows[3 * 99 + 1]);
  EXPECT_EQ(rows[3 * 100 + 2], rows[3 * 99 + 2]);
  EXPECT_EQ(rows[3 * 150], 1.0);
  EXPECT_EQ(rows[3 * 150 + 1], rows[3 * 149 + 1]);
  EXPECT_EQ(rows[3 * 101], 0.0);
}

TEST_F(GeneratedController, FloatStaysCloseToTheDoubleController) {
  // Open-loop replay of the double closed loop's inputs: float rounding of K (entries up to
  // 1e6) and of the weight states; the bound is 1 percent of the amplifier limits.
  const ControllerModel model = make_controller(testing::dualstage_design());
  const codegen::GeneratedModule module =
      generate_controller_module(model, options("ds_float", codegen::Precision::float32));
  EXPECT_NE(module.header.find("static_assert(sizeof(float) == 4"), std::string::npos);
  build(module, "float");
  const std::vector<double> inputs = record_closed_loop(model, CaseId::case2, 3000);
  const std::vector<double> rows = replay(inputs);
  ControllerData data = make_controller_data(model);
  double worst_umy = 0.0, worst_uf = 0.0;
  for (std::size_t k = 0; k < inputs.size() / 8; ++k) {
    const double* v = &inputs[8 * k];
    const ControlOutput u =
        controller_step(model, data, {v[0], v[1], v[2], v[3], v[4]}, {v[5], v[6], v[7]});
    worst_umy = std::max(worst_umy, std::abs(rows[3 * k + 1] - u.umy));
    worst_uf = std::max(worst_uf, std::abs(rows[3 * k + 2] - u.uf));
  }
  EXPECT_LT(worst_umy, 0.01 * model.umy_limit) << worst_umy;
  EXPECT_LT(worst_uf, 0.01 * model.uf_limit) << worst_uf;
  std::cout << "float vs double: max |d umy| = " << worst_umy << " V, max |d uf| = " << worst_uf
            << " V\n";
}

TEST_F(GeneratedController, CleanUnderAddressAndUndefinedBehaviourSanitizers) {
  const ControllerModel model = make_controller(testing::dualstage_design());
  build(generate_controller_module(model, options("ds_asan", codegen::Precision::float64)),
        "double", "-fsanitize=address,undefined -fno-sanitize-recover=all");
  const std::vector<double> inputs = record_closed_loop(model, CaseId::case2, 500);
  const std::vector<double> rows = replay(inputs);  // a sanitizer report fails the driver
  ASSERT_EQ(rows.size(), inputs.size() / 8 * 3);
  ControllerData data = make_controller_data(model);
  for (std::size_t k = 0; k < inputs.size() / 8; ++k) {
    const double* v = &inputs[8 * k];
    const ControlOutput u =
        controller_step(model, data, {v[0], v[1], v[2], v[3], v[4]}, {v[5], v[6], v[7]});
    ASSERT_EQ(rows[3 * k + 1], u.umy) << k;
    ASSERT_EQ(rows[3 * k + 2], u.uf) << k;
  }
}

TEST(ControllerCodegen, DeterministicAndNamed) {
  const ControllerModel model = make_controller(testing::dualstage_design());
  const auto a = generate_controller_module(model, options("ds", codegen::Precision::float64));
  const auto b = generate_controller_module(model, options("ds", codegen::Precision::float64));
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.header, b.header);
  EXPECT_THROW(generate_controller_module(model, options("no-dash", codegen::Precision::float64)),
               InvalidInput);
}

}  // namespace
}  // namespace kestrel::dualstage
