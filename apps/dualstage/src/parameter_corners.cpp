#include "kestrel/dualstage/parameter_corners.hpp"

#include <limits>

#include "kestrel/dualstage/design_procedure.hpp"

namespace kestrel::dualstage {
namespace {

// A box dimension: its name, its range in the bounds and its factor in a draw. The factors act
// through apply_factors, so a corner is exactly the truth plant a draw with those factors gets.
struct Dimension {
  const char* name;
  FactorRange MonteCarloBounds::*range;
  double MonteCarloFactors::*factor;
};

// Coulomb friction has no linear effect: not a dimension.
constexpr Dimension kDimensions[] = {
    {"inertia", &MonteCarloBounds::inertia, &MonteCarloFactors::inertia},
    {"torque_constant", &MonteCarloBounds::torque_constant, &MonteCarloFactors::torque_constant},
    {"back_emf_constant", &MonteCarloBounds::back_emf_constant,
     &MonteCarloFactors::back_emf_constant},
    {"viscous", &MonteCarloBounds::viscous, &MonteCarloFactors::viscous},
    {"lens_frequency", &MonteCarloBounds::lens_frequency, &MonteCarloFactors::lens_frequency},
    {"lens_damping", &MonteCarloBounds::lens_damping, &MonteCarloFactors::lens_damping},
    {"lens_input_gain", &MonteCarloBounds::lens_input_gain, &MonteCarloFactors::lens_input_gain},
    {"gimbal_resonance_frequency", &MonteCarloBounds::resonance_frequency,
     &MonteCarloFactors::gimbal_resonance_frequency},
    {"gimbal_resonance_damping", &MonteCarloBounds::resonance_damping,
     &MonteCarloFactors::gimbal_resonance_damping},
    {"lens_resonance_frequency", &MonteCarloBounds::resonance_frequency,
     &MonteCarloFactors::lens_resonance_frequency},
    {"lens_resonance_damping", &MonteCarloBounds::resonance_damping,
     &MonteCarloFactors::lens_resonance_damping},
};

}  // namespace

CornerCheck check_parameter_corners(const Design& design, const UnmodeledDynamics& measured,
                                    const MonteCarloBounds& bounds) {
  bounds.validate();
  std::vector<const Dimension*> active;
  CornerCheck check;
  for (const Dimension& d : kDimensions)
    if ((bounds.*d.range).lower != (bounds.*d.range).upper) {
      check.parameters.push_back(d.name);
      active.push_back(&d);
    }
  TruthPlantSettings base;
  base.plant = design.nominal;
  base.unmodeled = measured;
  const std::size_t n = active.size();
  check.worst.max_real_pole = -std::numeric_limits<double>::infinity();
  for (std::size_t mask = 0; mask < (std::size_t{1} << n); ++mask) {
    MonteCarloFactors factors;
    ParameterCorner corner;
    for (std::size_t k = 0; k < n; ++k) {
      const FactorRange& range = bounds.*(active[k]->range);
      const double f = (mask >> k & 1) ? range.upper : range.lower;
      factors.*(active[k]->factor) = f;
      corner.factors.push_back(f);
    }
    const TruthPlantSettings truth = apply_factors(base, factors);
    corner.max_real_pole = loop_max_real_pole(design, truth.plant, *truth.unmodeled);
    ++check.corners;
    if (!(corner.max_real_pole < 0.0)) ++check.unstable;
    if (!(corner.max_real_pole <= check.worst.max_real_pole)) check.worst = std::move(corner);
  }
  return check;
}

}  // namespace kestrel::dualstage
