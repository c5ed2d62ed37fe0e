#include "kestrel/io/synthesis_json.hpp"

#include <cmath>
#include <utility>

#include "kestrel/io/json_numbers.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::io {
namespace {

using nlohmann::json;

// Not computed (NaN, kNotComputed) is null; infinities as io::number_to_json writes them.
json number_or_null(double value) { return std::isnan(value) ? json(nullptr) : number_to_json(value); }

// The numeric fields of a GammaTest, in file order.
constexpr std::pair<const char*, double lti::GammaTest::*> kNumericFields[] = {
    {"x_min_eigenvalue", &lti::GammaTest::x_min_eigenvalue},
    {"y_min_eigenvalue", &lti::GammaTest::y_min_eigenvalue},
    {"spectral_radius", &lti::GammaTest::spectral_radius},
    {"x_residual", &lti::GammaTest::x_residual},
    {"y_residual", &lti::GammaTest::y_residual},
    {"closed_loop_margin", &lti::GammaTest::closed_loop_margin},
};

}  // namespace

json gamma_test_to_json(const lti::GammaTest& test) {
  json out = {{"gamma", test.gamma},
              {"feasible", test.feasible},
              {"failed_test", test.failed_test},
              {"detail", test.detail}};
  for (const auto& [key, member] : kNumericFields) out[key] = number_or_null(test.*member);
  return out;
}

lti::GammaTest gamma_test_from_json(const json& value, const std::string& field) {
  if (!value.is_object()) throw InvalidInput(field + ": expected an object");
  lti::GammaTest test;
  if (!value.contains("gamma") || !value.at("gamma").is_number())
    throw InvalidInput(field + ".gamma: expected a number");
  test.gamma = value.at("gamma").get<double>();
  if (!value.contains("feasible") || !value.at("feasible").is_boolean())
    throw InvalidInput(field + ".feasible: expected true or false");
  test.feasible = value.at("feasible").get<bool>();
  for (const char* key : {"failed_test", "detail"}) {
    if (!value.contains(key)) continue;
    if (!value.at(key).is_string()) throw InvalidInput(field + "." + key + ": expected a string");
  }
  test.failed_test = value.value("failed_test", "");
  test.detail = value.value("detail", "");
  for (const auto& [key, member] : kNumericFields) {
    if (!value.contains(key) || value.at(key).is_null()) continue;
    test.*member = number_from_json(value.at(key), field + "." + key);
  }
  return test;
}

json gamma_log_to_json(const std::vector<lti::GammaTest>& log) {
  json out = json::array();
  for (const lti::GammaTest& test : log) out.push_back(gamma_test_to_json(test));
  return out;
}

std::vector<lti::GammaTest> gamma_log_from_json(const json& value, const std::string& field) {
  if (!value.is_array()) throw InvalidInput(field + ": expected an array");
  std::vector<lti::GammaTest> log;
  for (std::size_t k = 0; k < value.size(); ++k)
    log.push_back(gamma_test_from_json(value[k], field + "[" + std::to_string(k) + "]"));
  return log;
}

json assumptions_to_json(const std::vector<lti::AssumptionCheck>& checks) {
  json out = json::array();
  for (const lti::AssumptionCheck& check : checks)
    out.push_back({{"name", check.name}, {"holds", check.holds}, {"detail", check.detail}});
  return out;
}

}  // namespace kestrel::io
