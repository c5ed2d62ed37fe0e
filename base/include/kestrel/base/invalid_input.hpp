// The boundary rule (docs/architecture.md): API misuse -- a malformed argument, wrong size,
// NaN/Inf, out of range -- throws InvalidInput naming the argument; numerical outcomes come
// back as a status in the result, never as an exception.
#pragma once

#include <stdexcept>
#include <string_view>

#include "kestrel/base/types.hpp"

namespace kestrel {

class InvalidInput : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Throws InvalidInput("<name>: <what>").
[[noreturn]] void throw_invalid(std::string_view name, std::string_view what);

// "<name>: expected R x C, got r x c" unless M has the given shape.
void require_shape(const Matrix& M, Index rows, Index cols, std::string_view name);
void require_square(const Matrix& M, std::string_view name);
// Rejects NaN and Inf, naming the first offending entry.
void require_finite(const Matrix& M, std::string_view name);
void require_finite(const ComplexMatrix& M, std::string_view name);
// Symmetric to a relative tolerance; the message says by how much it is not.
void require_symmetric(const Matrix& M, std::string_view name, double relative_tolerance = 1e-12);

}  // namespace kestrel
