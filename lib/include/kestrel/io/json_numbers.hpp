// The one JSON convention for numbers JSON cannot hold, used by every writer and reader of
// Kestrel's JSON: +-infinity as the strings "inf" and "-inf", NaN as "nan" (a value that is
// undefined). A field that was not computed is null, which is not a number at all.
#pragma once

#include <nlohmann/json.hpp>
#include <string_view>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::io {

nlohmann::json number_to_json(double value);

// A JSON number, or "inf" / "-inf" / "nan" as number_to_json writes them. Throws InvalidInput
// "<field>: expected a number, \"inf\", \"-inf\" or \"nan\"" otherwise.
double number_from_json(const nlohmann::json& value, std::string_view field);

// {"re": .., "im": ..}, each part as number_to_json writes it.
nlohmann::json complex_to_json(const Complex& z);

}  // namespace kestrel::io
