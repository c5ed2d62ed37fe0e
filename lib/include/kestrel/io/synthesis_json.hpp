// JSON of the H-inf synthesis results: the per-gamma log and the assumption checks
// (docs/formats.md). Quantities a test did not compute (NaN) are written as null.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "kestrel/lti/hinf_synthesis.hpp"

namespace kestrel::io {

nlohmann::json gamma_test_to_json(const lti::GammaTest& test);
// Throws InvalidInput naming field + "[k]." + the key that is missing or not a number.
lti::GammaTest gamma_test_from_json(const nlohmann::json& value, const std::string& field);

nlohmann::json gamma_log_to_json(const std::vector<lti::GammaTest>& log);
std::vector<lti::GammaTest> gamma_log_from_json(const nlohmann::json& value,
                                                const std::string& field);

nlohmann::json assumptions_to_json(const std::vector<lti::AssumptionCheck>& checks);

}  // namespace kestrel::io
