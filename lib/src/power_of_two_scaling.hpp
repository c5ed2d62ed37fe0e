// Exact power-of-2 rescaling of matrices (private to lib/src): the scale-safe norm and
// frequency-response code moves data to entries of order 1 and the result back by exponents.
#pragma once

#include <cmath>

#include "kestrel/lti/state_space.hpp"

namespace kestrel::lti {

// Exponent e with 2^e <= max|M_ij| < 2^(e+1); 0 for a zero (or empty) matrix.
inline int max_exponent(const Matrix& M) {
  const double largest = M.size() == 0 ? 0.0 : M.cwiseAbs().maxCoeff();
  return largest == 0.0 ? 0 : std::ilogb(largest);
}

// Exponent e with 2^e <= min|M_ij| over the nonzero entries; 0 when there are none.
inline int min_nonzero_exponent(const Matrix& M) {
  double smallest = 0.0;
  for (Index k = 0; k < M.size(); ++k) {
    const double x = std::abs(M.data()[k]);
    if (x != 0.0 && (smallest == 0.0 || x < smallest)) smallest = x;
  }
  return smallest == 0.0 ? 0 : std::ilogb(smallest);
}

// M * 2^exponent (exact while the entries stay normal).
inline Matrix scaled_by_power_of_two(const Matrix& M, int exponent) {
  return M.unaryExpr([exponent](double x) { return std::ldexp(x, exponent); });
}

}  // namespace kestrel::lti
