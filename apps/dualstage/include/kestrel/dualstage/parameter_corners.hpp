// The linear loop at the corners of a Monte-Carlo parameter box: the a-priori view of which
// draws the nonlinear runs will lose. The controller keeps its nominal compensation; the stage
// models take each corner's parameters and the measured unmodeled dynamics (resonance pairs,
// coil pole, Pade delay), so an unstable corner is a truth plant the design cannot hold even
// without saturation. Coulomb friction has no linear effect and is not a dimension.
#pragma once

#include <string>
#include <vector>

#include "kestrel/dualstage/design.hpp"
#include "kestrel/dualstage/monte_carlo.hpp"
#include "kestrel/dualstage/unmodeled_dynamics.hpp"

namespace kestrel::dualstage {

struct ParameterCorner {
  std::vector<double> factors;  // one per CornerCheck::parameters, each lower or upper
  double max_real_pole = 0.0;   // of the continuous loop; >= 0 is unstable
};

struct CornerCheck {
  std::vector<std::string> parameters;  // the box dimensions with lower < upper
  int corners = 0;
  int unstable = 0;
  ParameterCorner worst;  // the largest max_real_pole
};

// Every corner of bounds' box (a dimension with lower == upper contributes its one value).
// Throws InvalidInput for invalid bounds.
CornerCheck check_parameter_corners(const Design& design, const UnmodeledDynamics& measured,
                                    const MonteCarloBounds& bounds);

}  // namespace kestrel::dualstage
