// Performance (sensitivity) weights W2 as state-space models.
//
// N-th order MATLAB-makeweight-style weight with a Butterworth pattern,
//
//   |W(jw)|^2 = (g0^2 + ginf^2 (w/wc)^(2N)) / (1 + (w/wc)^(2N)),
//   W(s) = g0 B_N(s / (rho wc)) / B_N(s / wc),   rho = (g0 / ginf)^(1/N),
//
// B_N the Butterworth polynomial (|B_N(jx)|^2 = 1 + x^(2N)), so W is stable, minimum phase and
// |W| runs monotonically from the DC gain g0 to the high-frequency gain ginf. The corner wc puts
// the crossover |W(jw_c)| = m at wc = w_c ((g0^2 - m^2)/(m^2 - ginf^2))^(-1/(2N)).
// For N = 1 this is the seed's first-order form W2(s) = (s/Ms + wb)/(s + wb A) with g0 = 1/A,
// ginf = 1/Ms, pole wb A and |W2| = 1 at wb sqrt((1 - A^2)/(1 - 1/Ms^2)).
#pragma once

#include "kestrel/lti/state_space.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::weights {

// The seed paper's W2 (Song, Zhou, Sun, Qi 2018): Ms = 1.5, wb = 50.24 rad/s, A = 0.01.
inline constexpr double kSeedW2PeakSensitivity = 1.5;
inline constexpr double kSeedW2Bandwidth = 50.24;
inline constexpr double kSeedW2DcSensitivity = 0.01;

struct PerformanceWeight {
  lti::StateSpace model;           // SISO, continuous, `order` states
  double dc_gain = 0.0;            // |W(0)|
  double hf_gain = 0.0;            // |W(j inf)|
  double crossover_frequency = 0;  // rad/s, |W(j crossover_frequency)| = crossover_magnitude
  double crossover_magnitude = 0;
  double corner_frequency = 0;  // wc: radius of the poles (rad/s)
  int order = 0;
};

// W2(s) = (s/Ms + wb)/(s + wb A), one state. Needs Ms > 1, wb > 0 and 0 < A < 1 (so that |W2|
// crosses 1, between the DC gain 1/A > 1 and the HF gain 1/Ms < 1); all finite.
PerformanceWeight first_order_performance_weight(double peak_sensitivity, double bandwidth,
                                                 double dc_sensitivity);

// makeweight(dc_gain, [crossover_frequency, crossover_magnitude], hf_gain, order): gains > 0
// and finite, crossover_frequency > 0 finite, crossover_magnitude strictly between dc_gain and
// hf_gain (either may be the larger: low-pass or high-pass), order in [1, 20]. Realized as a
// cascade of first/second-order sections with states scaled by wc. Throws InvalidInput
// "<argument>: expected ..., got ...".
PerformanceWeight makeweight(double dc_gain, double crossover_frequency, double crossover_magnitude,
                             double hf_gain, int order = 1);

// |W(jw)| from the closed form above (w >= 0), independent of the state-space model.
double performance_weight_magnitude(const PerformanceWeight& weight, double w);

}  // namespace kestrel::weights
