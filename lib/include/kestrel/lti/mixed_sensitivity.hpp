// The mixed-sensitivity generalized plant of MATLAB's augw, for H-inf synthesis of
//   min || [W1 S; W2 K S; W3 T] ||_inf,  S = (I + G K)^-1,  T = G K S,
// with the loop u = K e, e = w - G u (MATLAB's convention: w is the reference, e the error).
#pragma once

#include <optional>

#include "kestrel/lti/state_space.hpp"

namespace kestrel::lti {

struct AugmentedPlant {
  // Inputs [w (p); u (m)], outputs [z1 (p1); z2 (p2); z3 (p3); e (p)] with
  //         [ W1  -W1 G ]
  //   P  =  [ 0    W2   ]      (the z2 rows only with W2, the z3 rows only with W3)
  //         [ 0    W3 G ]
  //         [ I   -G    ]
  // realized on the state [xG; xW1; xW2; xW3] with one copy of G driven by u:
  // n_G + n_W1 + n_W2 + n_W3 states. Channel names w, u, z1, z2, z3, e (name(k) for width > 1,
  // signal_channel_names).
  StateSpace plant = StateSpace::gain(Matrix(0, 0));
  Index ncon = 0;   // m: the last inputs are u
  Index nmeas = 0;  // p: the last outputs are e
};

// G: p outputs, m inputs; W1: p inputs (any outputs); W2: m inputs; W3: p inputs. All with
// G's sample time. Throws InvalidInput (one line naming the weight) for a size mismatch, a
// sample-time mixture, or an unstable weight (a pole with Re >= 0, or |z| >= 1; hinfsyn needs
// stable weights, and a pole on the axis makes the plant undetectable).
AugmentedPlant augw(const StateSpace& G, const StateSpace& W1,
                    const std::optional<StateSpace>& W2 = std::nullopt,
                    const std::optional<StateSpace>& W3 = std::nullopt);

}  // namespace kestrel::lti
