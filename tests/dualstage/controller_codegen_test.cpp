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
#include "kestrel/dualstage/controller_verification.hpp"
#include "kestrel/dualstage/plant.hpp"
#include "kestrel/dualstage/simulation.hpp"
#include "kestrel/io/atomic_file.hpp"

namespace kestrel::dualstage {
namespace {

namespace fs = std::filesystem;

// Golden vectors of the library's closed loop (record_closed_loop) in a scenario of the fixture.
std::vector<double> record(const ControllerModel& model, CaseId id, int steps) {
  return record_closed_loop(model, make_scenario(id, testing::dualstage_design().nominal), steps);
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

  // Compiles the module with the target flags and a replay driver (compile_and_replay), and
  // checks that it references no allocation, stdio or exception symbols.
  std::vector<double> replay(const codegen::GeneratedModule& module, const std::string& real,
                             const std::vector<double>& inputs) {
    const ReplayResult result =
        compile_and_replay(module, real, "gen", inputs, dir_, KESTREL_CXX_COMPILER);
    for (const char* forbidden : {"malloc", "operator new", "printf", "__cxa_throw"})
      EXPECT_EQ(result.symbols.find(forbidden), std::string::npos) << forbidden << "\n"
                                                                   << result.symbols;
    return result.rows;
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
    const auto module =
        generate_controller_module(model, options("ds", codegen::Precision::float64));
    for (CaseId id : {CaseId::case2, CaseId::case1}) {
      const VerificationResult result =
          verify_generated_controller(model, module, "gen", record(model, id, 3000),
                                      dir_ / to_string(id), KESTREL_CXX_COMPILER);
      EXPECT_EQ(result.steps, 3000);
      EXPECT_TRUE(result.passed())
          << to_string(compensation) << ", " << to_string(id) << ": " << result.message;
      EXPECT_EQ(result.max_abs_difference, 0.0);
    }
  }
}

// The verifier itself can fail: a module generated from another controller (the other
// compensation) differs from controller_step from the first step on.
TEST_F(GeneratedController, VerificationCatchesAModuleOfAnotherController) {
  const ControllerModel adaptive = make_controller(testing::dualstage_design());
  ControllerOptions raw;
  raw.compensation = Compensation::none;
  const auto module = generate_controller_module(make_controller(testing::dualstage_design(), raw),
                                                 options("ds", codegen::Precision::float64));
  const VerificationResult result = verify_generated_controller(
      adaptive, module, "gen", record(adaptive, CaseId::case2, 200), dir_, KESTREL_CXX_COMPILER);
  EXPECT_FALSE(result.passed());
  EXPECT_EQ(result.first_mismatch, 0);
  EXPECT_GT(result.mismatches, 100);
  EXPECT_GT(result.max_abs_difference, 0.0);
}

TEST_F(GeneratedController, NonFiniteInputHoldsTheLastOutput) {
  const ControllerModel model = make_controller(testing::dualstage_design());
  std::vector<double> inputs = record(model, CaseId::case2, 200);
  inputs[8 * 100 + 2] = std::numeric_limits<double>::quiet_NaN();  // relative_rate
  inputs[8 * 150 + 5] = std::numeric_limits<double>::infinity();   // yd
  const std::vector<double> rows =
      replay(generate_controller_module(model, options("guarded", codegen::Precision::float64)),
             "double", inputs);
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
  const std::vector<double> inputs = record(model, CaseId::case2, 3000);
  const std::vector<double> rows = replay(module, "float", inputs);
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
  const std::vector<double> inputs = record(model, CaseId::case2, 500);
  // A sanitizer report aborts the driver, which compile_and_replay turns into an exception.
  const ReplayResult result = compile_and_replay(
      generate_controller_module(model, options("ds_asan", codegen::Precision::float64)), "double",
      "gen", inputs, dir_, KESTREL_CXX_COMPILER,
      "-fsanitize=address,undefined -fno-sanitize-recover=all");
  ASSERT_EQ(result.rows.size(), inputs.size() / 8 * 3);
  ControllerData data = make_controller_data(model);
  for (std::size_t k = 0; k < inputs.size() / 8; ++k) {
    const double* v = &inputs[8 * k];
    const ControlOutput u =
        controller_step(model, data, {v[0], v[1], v[2], v[3], v[4]}, {v[5], v[6], v[7]});
    ASSERT_EQ(result.rows[3 * k + 1], u.umy) << k;
    ASSERT_EQ(result.rows[3 * k + 2], u.uf) << k;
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
