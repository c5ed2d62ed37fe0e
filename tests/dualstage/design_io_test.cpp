#include "kestrel/dualstage/design_io.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::dualstage {
namespace {

const Design& small_design() {
  static const Design design = [] {
    DesignConfig config = default_config(KESTREL_SOURCE_DIR);
    config.weights.source = WeightSource::biquad;
    config.weights.auto_rho = false;
    config.relative_tolerance = 1e-4;
    return design_dualstage(config).design;
  }();
  return design;
}

std::filesystem::path scratch(const std::string& name) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("kestrel_design_io_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir / name;
}

TEST(DesignIo, RoundTripIsExact) {
  const Design& design = small_design();
  const auto path = scratch("design.json");
  write_design(path, design, nlohmann::json{{"note", "test"}});
  const Design back = read_design(path);
  EXPECT_EQ(back.K, design.K);  // shortest round-trip numbers: bit-exact
  EXPECT_EQ(back.P, design.P);
  EXPECT_EQ(back.W1.A(), design.W1.A());
  EXPECT_EQ(back.W2.C(), design.W2.C());
  EXPECT_EQ(back.augmented.A(), design.augmented.A());
  EXPECT_EQ(back.gamma, design.gamma);
  EXPECT_EQ(back.gamma_opt, design.gamma_opt);
  EXPECT_EQ(back.control_period, design.control_period);
  ASSERT_EQ(back.gamma_log.size(), design.gamma_log.size());
  for (std::size_t k = 0; k < back.gamma_log.size(); ++k) {
    EXPECT_EQ(back.gamma_log[k].gamma, design.gamma_log[k].gamma);
    EXPECT_EQ(back.gamma_log[k].feasible, design.gamma_log[k].feasible);
    EXPECT_EQ(back.gamma_log[k].failed_test, design.gamma_log[k].failed_test);
  }
  EXPECT_EQ(back.adaptation.gains, design.adaptation.gains);
  EXPECT_EQ(back.nominal.gimbal.inertia, design.nominal.gimbal.inertia);
  EXPECT_EQ(design_to_json(back), design_to_json(design));
}

void expect_rejected(const std::function<void(nlohmann::json&)>& corrupt,
                     const std::string& expected) {
  nlohmann::json document = design_to_json(small_design());
  corrupt(document);
  try {
    design_from_json(document);
    FAIL() << "accepted a design with " << expected;
  } catch (const InvalidInput& error) {
    EXPECT_NE(std::string(error.what()).find(expected), std::string::npos) << error.what();
  }
}

TEST(DesignIo, CorruptDesignsAreRejectedByField) {
  expect_rejected([](nlohmann::json& d) { d.erase("format"); }, "format");
  expect_rejected([](nlohmann::json& d) { d["version"] = 99; }, "version");
  expect_rejected([](nlohmann::json& d) { d["K"].erase(d["K"].begin()); }, "K");
  expect_rejected([](nlohmann::json& d) { d["K"][0][0] = "x"; }, "K");
  expect_rejected([](nlohmann::json& d) { d["P"][0][1] = d["P"][0][1].get<double>() * 2 + 1; },
                  "P: not symmetric");
  expect_rejected([](nlohmann::json& d) { d["gamma"] = 0.5 * d["gamma_opt"].get<double>(); },
                  "gamma");
  expect_rejected([](nlohmann::json& d) { d["control_period"] = -1e-4; }, "control_period");
  expect_rejected([](nlohmann::json& d) { d["plant"]["gimbal"]["inertia"] = 0; },
                  "plant.gimbal.inertia");
  expect_rejected([](nlohmann::json& d) { d["adaptation"]["lower"]["theta_y2"] = 1e9; },
                  "adaptation.theta_y2");
  expect_rejected([](nlohmann::json& d) { d["W1"]["D"][0][0] = 7.0; },
                  "augmented: not equation (21)");
  expect_rejected([](nlohmann::json& d) { d["W2"]["Ts"] = 1e-3; }, "W2");
  expect_rejected([](nlohmann::json& d) { d["gamma_log"][0].erase("feasible"); },
                  "gamma_log[0].feasible");
}

TEST(DesignIo, TruncatedFileNamesThePath) {
  const auto good = scratch("good.json"), bad = scratch("truncated.json");
  write_design(good, small_design());
  std::ifstream in(good);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(bad) << text.substr(0, text.size() / 2);
  try {
    read_design(bad);
    FAIL() << "accepted a truncated file";
  } catch (const InvalidInput& error) {
    EXPECT_EQ(std::string(error.what()).rfind(bad.string(), 0), 0u) << error.what();
  }
  EXPECT_THROW(read_design(scratch("missing.json")), InvalidInput);
}

}  // namespace
}  // namespace kestrel::dualstage
