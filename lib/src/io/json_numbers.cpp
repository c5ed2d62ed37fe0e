#include "kestrel/io/json_numbers.hpp"

#include <cmath>
#include <limits>
#include <string>

namespace kestrel::io {

nlohmann::json number_to_json(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  return value;
}

double number_from_json(const nlohmann::json& value, std::string_view field) {
  if (value.is_number()) return value.get<double>();
  if (value.is_string()) {
    const std::string& text = value.get_ref<const std::string&>();
    if (text == "inf") return std::numeric_limits<double>::infinity();
    if (text == "-inf") return -std::numeric_limits<double>::infinity();
    if (text == "nan") return std::numeric_limits<double>::quiet_NaN();
  }
  throw InvalidInput(std::string(field) + ": expected a number, \"inf\", \"-inf\" or \"nan\"");
}

nlohmann::json complex_to_json(const Complex& z) {
  return {{"re", number_to_json(z.real())}, {"im", number_to_json(z.imag())}};
}

}  // namespace kestrel::io
