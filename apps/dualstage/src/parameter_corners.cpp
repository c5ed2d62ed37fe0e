#include "kestrel/dualstage/parameter_corners.hpp"

#include <functional>
#include <limits>

#include "kestrel/dualstage/design_procedure.hpp"

namespace kestrel::dualstage {
namespace {

// A box dimension: its name, range, and how a factor applies to the truth parameters.
struct Dimension {
  const char* name;
  FactorRange range;
  std::function<void(PlantParameters&, UnmodeledDynamics&, double)> apply;
};

std::vector<Dimension> dimensions(const MonteCarloBounds& b) {
  return {
      {"inertia", b.inertia,
       [](PlantParameters& p, UnmodeledDynamics&, double f) { p.gimbal.inertia *= f; }},
      {"torque_constant", b.torque_constant,
       [](PlantParameters& p, UnmodeledDynamics&, double f) { p.gimbal.torque_constant *= f; }},
      {"back_emf_constant", b.back_emf_constant,
       [](PlantParameters& p, UnmodeledDynamics&, double f) { p.gimbal.back_emf_constant *= f; }},
      {"viscous", b.viscous,
       [](PlantParameters& p, UnmodeledDynamics&, double f) { p.gimbal.viscous *= f; }},
      {"lens_frequency", b.lens_frequency,
       [](PlantParameters& p, UnmodeledDynamics&, double f) { p.lens.natural_frequency *= f; }},
      {"lens_damping", b.lens_damping,
       [](PlantParameters& p, UnmodeledDynamics&, double f) { p.lens.damping *= f; }},
      {"lens_input_gain", b.lens_input_gain,
       [](PlantParameters& p, UnmodeledDynamics&, double f) { p.lens.input_gain *= f; }},
      // As in draw_truth: both frequencies of a pair scale together, the damping on its own,
      // one factor per stage.
      {"gimbal_resonance_frequency", b.resonance_frequency,
       [](PlantParameters&, UnmodeledDynamics& u, double f) {
         u.gimbal.zero_hz *= f;
         u.gimbal.pole_hz *= f;
       }},
      {"gimbal_resonance_damping", b.resonance_damping,
       [](PlantParameters&, UnmodeledDynamics& u, double f) { u.gimbal.damping *= f; }},
      {"lens_resonance_frequency", b.resonance_frequency,
       [](PlantParameters&, UnmodeledDynamics& u, double f) {
         u.lens.zero_hz *= f;
         u.lens.pole_hz *= f;
       }},
      {"lens_resonance_damping", b.resonance_damping,
       [](PlantParameters&, UnmodeledDynamics& u, double f) { u.lens.damping *= f; }},
  };
}

}  // namespace

CornerCheck check_parameter_corners(const Design& design, const UnmodeledDynamics& measured,
                                    const MonteCarloBounds& bounds) {
  bounds.validate();
  std::vector<Dimension> active;
  CornerCheck check;
  for (Dimension& d : dimensions(bounds))
    if (d.range.lower != d.range.upper) {
      check.parameters.push_back(d.name);
      active.push_back(std::move(d));
    }
  const std::size_t n = active.size();
  check.worst.max_real_pole = -std::numeric_limits<double>::infinity();
  for (std::size_t mask = 0; mask < (std::size_t{1} << n); ++mask) {
    PlantParameters plant = design.nominal;
    UnmodeledDynamics unmodeled = measured;
    ParameterCorner corner;
    for (std::size_t k = 0; k < n; ++k) {
      const double f = (mask >> k & 1) ? active[k].range.upper : active[k].range.lower;
      active[k].apply(plant, unmodeled, f);
      corner.factors.push_back(f);
    }
    corner.max_real_pole = loop_max_real_pole(design, plant, unmodeled);
    ++check.corners;
    if (!(corner.max_real_pole < 0.0)) ++check.unstable;
    if (!(corner.max_real_pole <= check.worst.max_real_pole)) check.worst = std::move(corner);
  }
  return check;
}

}  // namespace kestrel::dualstage
