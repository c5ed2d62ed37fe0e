// Dynamics the nominal models of docs/dualstage-model.md section 4 leave out: what
// the "measured" plant has. Shared by the linear robustness checks of the design (Pade delay)
// and the nonlinear truth plant of the simulation (exact delay line).
#pragma once

namespace kestrel::dualstage {

// A collocated antiresonance/resonance pair (s^2/wz^2 + 2 z s/wz + 1)/(s^2/wp^2 + 2 z s/wp + 1).
struct ResonancePair {
  double zero_hz = 0.0;
  double pole_hz = 0.0;
  double damping = 0.0;
};

// Dynamics the nominal models leave out: what the "measured" plant has (section 4).
struct UnmodeledDynamics {
  ResonancePair gimbal{130.0, 180.0, 0.10};
  ResonancePair lens{700.0, 900.0, 0.05};
  double coil_pole_hz = 2000.0;  // lens driver / coil pole (0 = none)
  double delay = 0.3e-3;         // lens path latency [s] (Pade approximation in linear checks)
  int pade_order = 2;
};

}  // namespace kestrel::dualstage
