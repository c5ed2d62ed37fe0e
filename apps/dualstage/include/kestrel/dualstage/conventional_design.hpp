// The paper's comparator: a conventional H-inf controller designed separately on the plant
// without model compensation (docs/dualstage.md, "The conventional comparator").
//
// The same state-feedback H-inf synthesis as the AH design (lti::hinf_state_feedback, gamma =
// (1 + delta) gamma_opt), the same weight shapes W_G, W_M and W2, but on the uncompensated error
// dynamics (error_dynamics(nominal, none): the gimbal's back-EMF/viscous term and the lens spring
// and damping stay in the plant), run with Compensation::none (umy = vy / theta_yu, uf = vf /
// (Ag theta_fu), no inversion, no feed-forward, no adaptation). rho_G is the AH design's (coarse
// loop about the same); rho_M is bisected on log rho_M towards the overall -3 dB bandwidth
// target. In this family the bandwidth is not continuous in rho_M: a |yT/yd| dip at the
// coarse/fine hand-off crosses -3 dB, and the bandwidth jumps from `upper_branch_hz` to
// `lower_branch_hz` at rho_M*. Where the target falls in such a jump the design kept is at
// rho_M* / 1.05, on the upper branch (the lens engaged): a bandwidth above the target, which
// favours the comparator, never the AH design.
#pragma once

#include <string>
#include <vector>

#include "kestrel/dualstage/design_procedure.hpp"

namespace kestrel::dualstage {

struct ConventionalDesign {
  Design design;  // run it with Compensation::none
  double rho_gimbal = 0.0, rho_lens = 0.0;
  ClosedLoopAnalysis closed_loop;  // of the uncompensated loop (reference_loop(.., none))
  double target_bandwidth_hz = 0.0;
  // The two ends of the final bisection bracket: bandwidths above and below the target
  // (equal within 0.5 percent when the target was reached).
  double upper_branch_hz = 0.0, lower_branch_hz = 0.0;
  bool target_reached = false;  // |overall - target| <= 2 percent
  std::vector<std::string> log;
};

// The conventional controller for the AH design report (its W_G, W_M, rho_G) and configuration
// (W2, synthesis settings, targets: weights.overall_bandwidth_hz). Throws std::runtime_error
// when no rho_M in [0.3, 1e3] brackets the target.
ConventionalDesign design_conventional(const DesignConfig& config, const DesignReport& report);

}  // namespace kestrel::dualstage
