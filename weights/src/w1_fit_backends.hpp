// Private to kestrel_weights: the stages of the W1 fit behind fit_uncertainty_weight.
// w1_fit.cpp normalizes the problem, runs the stages per order and searches the order; one file
// per stage: w1_fit_parameterization.cpp (pole-zero parameters, log-magnitude and its
// Jacobian, bounds, gain normalization), w1_fit_starts.cpp (neutral and warm starts of the
// polish), w1_fit_ipopt.cpp (the convex start on the power spectrum), w1_fit_spectral_factor.cpp
// (power spectrum -> LHP sections), w1_fit_nlopt.cpp (the minimax polish), w1_fit_realize.cpp
// (theta -> power spectrum and state space). The certificate is weight_certificate.cpp.
#pragma once

#include <numbers>
#include <string>
#include <vector>

#include "kestrel/lti/state_space.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "power_spectrum.hpp"

namespace kestrel::weights::w1 {

constexpr double kDbPerNeper2 = 10.0 / std::numbers::ln10;  // dB per unit of ln |W|^2
constexpr double kDbPerNeper = 20.0 / std::numbers::ln10;   // dB per unit of ln |W|
// Gain margin added over the grid envelope so that the certificate's rounding bound (~1e-14
// relative) never decides: 1e-5 dB = 1.2e-6 relative.
constexpr double kSafetyDb = 1e-5;
constexpr double kMaxDamping = 1e3;       // zeta upper bound (pairs of well-separated real roots)
constexpr double kFrequencySpread = 1e3;  // roots within [w_min / 1e3, w_max * 1e3]

// Normalized problem: w_hat = w / w0 (w0 the geometric centre of the band), r_hat = r / r_ref
// (geometric mean), and the grid envelope e_k = max(r_{k-1}, r_k, r_{k+1}).
struct Problem {
  Vector w;      // w_hat
  Vector log_r;  // ln r_hat
  Vector log_e;  // ln e_hat
  double log_w0 = 0.0;
  double log_r_ref = 0.0;
  double min_damping = 1e-3;
};

// theta = [ln g, zero quads (ln wn, ln zeta)..., zero real (ln p), pole quads..., pole real].
// W_hat(s) = g prod (s^2 + 2 zeta wn s + wn^2)(s + p) / prod (...), all in normalized units.
struct Layout {
  int zero_quads = 0, zero_reals = 0, pole_quads = 0, pole_reals = 0;
  int size() const { return 1 + 2 * zero_quads + zero_reals + 2 * pole_quads + pole_reals; }
  int zeros() const { return 2 * zero_quads + zero_reals; }
  int poles() const { return 2 * pole_quads + pole_reals; }
};

inline Layout make_layout(int poles, int zeros) { return {zeros / 2, zeros % 2, poles / 2, poles % 2}; }


// F_k = ln |W_hat(j w_k)| and, when J != nullptr, dF_k/dtheta into row k of J (row stride).
void log_magnitude(const Layout& layout, const double* theta, const Vector& w, double* F, double* J,
                   int stride);
// Box bounds on theta (ln g free).
void parameter_bounds(const Layout& layout, const Problem& problem, std::vector<double>& lower,
                      std::vector<double>& upper);
void clamp_to_bounds(const Layout& layout, const Problem& problem, std::vector<double>& theta);
// Sets ln g so that the grid constraints ln|W(jw_k)| >= ln e_k hold with kSafetyDb to spare;
// returns the max log excess over r (nepers).
double normalize_gain(const Layout& layout, const Problem& problem, std::vector<double>& theta);
// Neutral start: sections spread log-uniformly over the band (zeta = 0.7), zeros a factor 1.5
// above the poles, so W is nearly flat and every section has a gradient.
std::vector<double> neutral_start(const Problem& problem, const Layout& layout);
// theta of order n + 1 with the same W as theta of order n (a cancelling pole-zero pair).
std::vector<double> extend_by_one(const std::vector<double>& theta, const Layout& from,
                                  const Layout& to);
// theta of order n + 2 from theta of order n (layout from): one zero pair and one pole pair at
// w_hat(at), zeta_z < zeta_p, i.e. a notch of about half log_excess_at_peak there (the greedy
// step: order n's largest excess over r is where it needs one more section).
std::vector<double> notch_start(const Problem& problem, const std::vector<double>& theta,
                                const Layout& from, double log_excess_at_peak, Index at);
// From the data: the most prominent peaks of the envelope (as bump sections: a zero pair over
// a pole pair at the same frequency, zeta_z / zeta_p = the peak's prominence, zeta from its
// width) and notches of the radius (as notch sections), as many as there are zero/pole pair
// slots; the remaining sections as in neutral_start.
std::vector<double> resonance_start(const Problem& problem, const Layout& layout);

// Roots of sum_i c_i xi^i mapped to the LHP spectral factor, appended to out as theta sections.
void spectral_factor(const Vector& coefficients, int quads, int reals, const Problem& problem,
                     std::vector<double>& out);

struct StartResult {
  std::vector<double> theta;
  std::string status;
};
// Convex start (Ipopt) on the power spectrum, spectral-factored to theta (empty on failure).
StartResult ipopt_start(const Problem& full_problem, const Layout& layout, int max_iterations,
                        int max_points, bool scaled);

// NLopt SLSQP polish of theta in place; returns NLopt's result name.
std::string polish(const Problem& problem, const Layout& layout, int max_evaluations,
                   std::vector<double>& theta);

// Physical weight from normalized theta: roots times w0, gain r_ref g w0^(n - m).
detail::PowerSpectrum physical_spectrum(const Problem& problem, const Layout& layout,
                                        const std::vector<double>& theta);
lti::StateSpace realize(const Problem& problem, const Layout& layout,
                        const std::vector<double>& theta, ComplexVector& poles,
                        ComplexVector& zeros);

}  // namespace kestrel::weights::w1
