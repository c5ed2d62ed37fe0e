// The known plant of the identification tests: three lightly damped modes at 10, 100 and
// 1000 rad/s (two decades), zeta 0.02, 0.01, 0.05:
// G(s) = sum_i k_i wn_i^2 / (s^2 + 2 zeta_i wn_i s + wn_i^2), k = 1, -0.5, 0.3 (zeros between
// the modes). Order 6, strictly proper.
#pragma once

#include "kestrel/lti/state_space.hpp"

namespace kestrel::testing {

inline lti::StateSpace three_modes() {
  const double wn[] = {10.0, 100.0, 1000.0}, zeta[] = {0.02, 0.01, 0.05}, k[] = {1.0, -0.5, 0.3};
  Matrix A = Matrix::Zero(6, 6), B = Matrix::Zero(6, 1), C = Matrix::Zero(1, 6);
  for (int i = 0; i < 3; ++i) {
    A(2 * i, 2 * i + 1) = 1.0;
    A(2 * i + 1, 2 * i) = -wn[i] * wn[i];
    A(2 * i + 1, 2 * i + 1) = -2.0 * zeta[i] * wn[i];
    B(2 * i + 1, 0) = k[i] * wn[i] * wn[i];
    C(0, 2 * i) = 1.0;
  }
  return lti::StateSpace(A, B, C, Matrix::Zero(1, 1));
}

}  // namespace kestrel::testing
