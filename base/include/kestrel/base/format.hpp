// How a number is written where it must read back exactly (JSON, model files, messages that
// quote an input).
#pragma once

#include <string>

namespace kestrel {

// The shortest form that reads back to the same double ("0.1", "1e-300", "inf").
std::string format_double(double value);

}  // namespace kestrel
