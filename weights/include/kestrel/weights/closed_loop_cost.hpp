// The cost of a W1 fit in a closed loop (docs/algorithms.md section 6, "Report"): how much the rational
// over-bound W1 adds, in the robust-stability test of a given controller, to what the measured
// radius itself demands.
//
//   M = the transfer the perturbation sees: additive K S = K (I + G K)^-1, input multiplicative
//       T_i = K G (I + K G)^-1, output multiplicative T = G K (I + G K)^-1 (negative feedback
//       u = -K y; with positive feedback, u = K y as `kestrel hinfsyn` writes K, K -> -K);
//   raw  = max_k r_k sigma_max(M(jw_k))      the small-gain level of the measured set itself;
//   fit  = ||W1 M||_inf                       the level the weighted design certifies;
//   cost = 20 log10(fit / raw) dB             >= 0 up to W1 >= r on the grid (and beyond it).
#pragma once

#include <string>

#include "kestrel/lti/state_space.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "kestrel/weights/uncertainty.hpp"

namespace kestrel::weights {

struct ClosedLoopCost {
  std::string transfer;             // "K S", "K G (I + K G)^-1" or "G K (I + G K)^-1"
  bool closed_loop_stable = false;  // every mode of the nominal loop in the open LHP
  double raw_peak = 0.0;            // max_k r_k sigma_max(M(jw_k))
  double raw_peak_frequency = 0.0;  // rad/s
  double fit_grid_peak = 0.0;       // max_k |W1(jw_k)| sigma_max(M(jw_k)) (>= raw_peak)
  double fit_hinf = 0.0;            // ||W1 M||_inf; +inf when the loop is unstable
  double fit_peak_frequency = 0.0;  // rad/s (+inf: the supremum is the high-frequency limit)
  double cost_db = 0.0;             // 20 log10(fit_hinf / raw_peak)
  std::string message;
};

// nominal G (p x m), controller K (m x p), W1 SISO, all continuous; w, radius: the fit's grid.
// positive_feedback: the loop is u = K y. Throws InvalidInput for mismatched dimensions, a
// discrete system, a non-SISO W1, a bad grid, or an ill-posed loop (I + D_G D_K singular).
ClosedLoopCost closed_loop_cost(const lti::StateSpace& nominal, const lti::StateSpace& controller,
                                const lti::StateSpace& W1, const Vector& w, const Vector& radius,
                                UncertaintyForm form, bool positive_feedback = false);

}  // namespace kestrel::weights
