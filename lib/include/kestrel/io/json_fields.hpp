// Field names of JSON objects read by Kestrel: a key that is not known but differs from a
// known one only by case or by one letter ("TS", "NCON", "Tss") is a typo that would otherwise be
// ignored silently (a discrete model read as continuous), so it is refused with the known name.
#pragma once

#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string_view>

namespace kestrel::io {

// Throws InvalidInput "<prefix><key>: unknown field; did you mean \"<known>\"?" for the first key
// of `object` that is not in `known` but is a near miss of one of them: equal ignoring case, or,
// for known names of two or more characters, one insertion, deletion, substitution or swap of
// adjacent characters away (ignoring case). Other unknown keys are left to the caller.
void reject_near_miss_fields(const nlohmann::json& object,
                             std::initializer_list<std::string_view> known,
                             std::string_view prefix = "");

}  // namespace kestrel::io
