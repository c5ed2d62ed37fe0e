// INTERIM: a self-contained construction of the dual-stage design with the fixed weights of
// ../shared/docs/dualstage-model.md sections 4-5 (W_G, W_M biquads with rho_G = 8, rho_M = 22;
// W2 of (23); augmented plant (21); gamma = 2 gamma_min by bisection on the H-inf ARE), so that
// the runtime, the simulation and the tests run before design_dualstage (the lead's design step)
// is merged. To be replaced by design_dualstage on the bundled configuration.
#pragma once

#include "kestrel/dualstage/design.hpp"

namespace kestrel::dualstage {

// W(s) = k (w2^2/w1^2) (s^2 + 2 z1 w1 s + w1^2) / (s^2 + 2 z2 w2 s + w2^2), w = 2 pi f; SISO.
lti::StateSpace biquad_weight(double k, double f1_hz, double zeta1, double f2_hz, double zeta2);

// Throws std::runtime_error when no gamma is feasible (it is for the defaults).
Design reference_design(const PlantParameters& nominal = {}, double control_period = 1e-4);

}  // namespace kestrel::dualstage
