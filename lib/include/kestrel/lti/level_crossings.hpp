// Where a level is a singular value on the boundary: the level test of the H-inf norm
// (hinf_norm.hpp) on its own, for callers that need the crossings themselves (the gain crossovers
// of a loop are the frequencies where 1 is a singular value of L: margins.hpp).
#pragma once

#include <optional>
#include <vector>

#include "kestrel/lti/state_space.hpp"

namespace kestrel::lti {

// Candidate frequencies (rad/s, >= 0, ascending; discrete: theta / Ts with theta in [0, pi]) where
// gamma > 0 is a singular value of sys(jw) (sys(e^{j theta})): the boundary eigenvalues of the
// level-gamma pencil of hinf_norm.hpp on the balanced model, detected as generously as in the
// norm's iteration (|Re lambda| <= 1e-6 (|lambda| + ||A||_F), ||lambda| - 1| <= 1e-6). A caller
// refines and verifies each: a false candidate is possible, a missed simple crossing is not.
// nullopt when the LAPACK eigenvalue solver failed. Throws InvalidInput for gamma <= 0 or not
// finite.
std::optional<std::vector<double>> level_crossing_frequencies(const StateSpace& sys, double gamma);

}  // namespace kestrel::lti
