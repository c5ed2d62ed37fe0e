// Test-only reference evaluation of a transfer matrix by a dense LU solve:
//   G(lambda) = D + C (lambda I - A)^-1 B;
// and the seeded random stable system the lib tests share.
#pragma once

#include <Eigen/LU>

#include "kestrel/lti/state_space.hpp"
#include "test_support.hpp"

namespace kestrel::testing {

inline ComplexMatrix evaluate_transfer(const lti::StateSpace& sys, Complex lambda) {
  const Index n = sys.num_states();
  ComplexMatrix M = -sys.A().cast<Complex>();
  M.diagonal().array() += lambda;
  ComplexMatrix G = sys.D().cast<Complex>();
  if (n > 0) G += sys.C().cast<Complex>() * M.partialPivLu().solve(sys.B().cast<Complex>());
  return G;
}

// A x n stable (random_stable_matrix), B, C, D Gaussian, from seeds seed .. seed + 3.
inline lti::StateSpace random_stable(Index n, Index p, Index m, std::uint64_t seed) {
  return lti::StateSpace(random_stable_matrix(n, seed), random_matrix(n, m, seed + 1),
                         random_matrix(p, n, seed + 2), random_matrix(p, m, seed + 3));
}

}  // namespace kestrel::testing
