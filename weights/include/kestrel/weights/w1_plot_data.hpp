// The curves of a W1 Bode magnitude plot: the measured radius r(w_k), the step envelope
// c_k = max(r_k, r_{k+1}) held over [w_k, w_{k+1}] (what the certificate proves |W1| above), and
// |W1(jw)| between the grid points, so that the plot shows the bound where it was proven, not
// only at the grid. Frequencies in Hz, magnitudes in dB.
#pragma once

#include <vector>

#include "kestrel/lti/state_space.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::weights {

struct W1PlotCurve {
  std::vector<double> freq_hz, magnitude_db;
};

struct W1PlotData {
  W1PlotCurve radius;    // (w_k, r_k), K points
  W1PlotCurve envelope;  // (w_k, c_k), (w_{k+1}, c_k) per interval: 2 (K - 1) points
  W1PlotCurve weight;    // |W1| at points_per_interval log-spaced points per interval, ends shared
  double tightest_hz = 0.0, tightest_db = 0.0;  // |W1| at the certificate's tightest frequency
};

// W: continuous SISO weight; w, radius: the fit's grid (rad/s, K >= 2, strictly increasing,
// radius > 0); tightest_frequency: rad/s (W1FitResult::tightest_frequency), inside [w_1, w_K];
// points_per_interval >= 1. Throws InvalidInput otherwise.
W1PlotData w1_plot_data(const lti::StateSpace& W, const Vector& w, const Vector& radius,
                        double tightest_frequency, int points_per_interval = 8);

}  // namespace kestrel::weights
