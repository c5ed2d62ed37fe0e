// The linear corner check of a Monte-Carlo box: the degenerate box is the measured-model check,
// the lens corners reproduce the fine-stage finding, and the worst corner's truth plant is lost
// by the nonlinear simulation too (an independent check of the linear verdict).
#include "kestrel/dualstage/parameter_corners.hpp"

#include <gtest/gtest.h>

#include "dualstage_fixture.hpp"
#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/controller.hpp"
#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/dualstage/simulation.hpp"

namespace kestrel::dualstage {
namespace {

using testing::dualstage_design;
using testing::expect_invalid;

MonteCarloBounds point_box() {
  MonteCarloBounds b;
  for (FactorRange* r : {&b.inertia, &b.torque_constant, &b.back_emf_constant, &b.viscous,
                         &b.coulomb, &b.lens_frequency, &b.lens_damping, &b.lens_input_gain,
                         &b.resonance_frequency, &b.resonance_damping})
    *r = FactorRange{1.0, 1.0};
  return b;
}

const UnmodeledDynamics& measured() {
  static const UnmodeledDynamics u = default_config(KESTREL_SOURCE_DIR).measured;
  return u;
}

TEST(ParameterCorners, ThePointBoxIsTheMeasuredModelCheck) {
  const CornerCheck check = check_parameter_corners(dualstage_design(), measured(), point_box());
  EXPECT_TRUE(check.parameters.empty());
  EXPECT_EQ(check.corners, 1);
  EXPECT_EQ(check.unstable, 0);
  EXPECT_EQ(check.worst.max_real_pole,
            loop_max_real_pole(dualstage_design(), dualstage_design().nominal, measured()));
  EXPECT_NEAR(check.worst.max_real_pole, -27.4, 0.5);  // model section 7
}

TEST(ParameterCorners, TheLensBoxFindsTheSoftSpringCorner) {
  // A true lens spring below the cancelled nominal one and a higher input gain make the
  // compensated lens a negative spring: the worst corner is wf low, Af high, damping low.
  MonteCarloBounds b = point_box();
  b.lens_frequency = {0.95, 1.05};
  b.lens_damping = {0.8, 1.2};
  b.lens_input_gain = {0.9, 1.1};
  const CornerCheck check = check_parameter_corners(dualstage_design(), measured(), b);
  ASSERT_EQ(check.parameters,
            (std::vector<std::string>{"lens_frequency", "lens_damping", "lens_input_gain"}));
  EXPECT_EQ(check.corners, 8);
  EXPECT_GE(check.unstable, 1);
  EXPECT_LT(check.unstable, 8);
  EXPECT_EQ(check.worst.factors, (std::vector<double>{0.95, 0.8, 1.1}));
  EXPECT_GT(check.worst.max_real_pole, 0.0);

  // The nonlinear truth at that corner loses the lens as well (1 s of the experiment case).
  Scenario scenario = make_scenario(CaseId::experiment, dualstage_design().nominal, 1.0);
  LensParameters& lens = scenario.truth.plant.lens;
  lens.natural_frequency *= 0.95;
  lens.damping *= 0.8;
  lens.input_gain *= 1.1;
  const SimulationMetrics lost = simulate(make_controller(dualstage_design()), scenario).metrics;
  EXPECT_TRUE(lost.diverged || lost.stroke_exceeded || lost.max_error_deg > 0.1)
      << lost.max_error_deg;
}

TEST(ParameterCorners, InvalidBoundsAreNamed) {
  MonteCarloBounds b = point_box();
  b.lens_input_gain = {1.1, 0.9};
  expect_invalid([&] { check_parameter_corners(dualstage_design(), measured(), b); },
                 "bounds.lens_input_gain");
}

}  // namespace
}  // namespace kestrel::dualstage
