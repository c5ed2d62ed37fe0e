// Numbers in the synthesis and assumption messages: 7 significant digits ("1.234568e-05",
// "-0.5 + 2j"), one spelling for every message of lib/src that names a value.
#pragma once

#include <cmath>
#include <sstream>
#include <string>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::lti::detail {

inline std::string fmt(double value) {
  std::ostringstream out;
  out.precision(7);
  out << value;
  return out.str();
}

inline std::string fmt(Complex value) {
  std::ostringstream out;
  out.precision(7);
  out << value.real() << (value.imag() < 0 ? " - " : " + ") << std::abs(value.imag()) << "j";
  return out.str();
}

}  // namespace kestrel::lti::detail
