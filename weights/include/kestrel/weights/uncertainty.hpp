// Uncertainty radii of a set of measured FRFs about a nominal model (step 1 of MATLAB `ucover`):
//
//   additive:               r(w) = max_i sigma_max(G_i(jw) - G_nom(jw))
//   input multiplicative:   r(w) = max_i sigma_max(G_nom^-1 (G_i - G_nom))   (G_i = G_nom (I + D))
//   output multiplicative:  r(w) = max_i sigma_max((G_i - G_nom) G_nom^-1)   (G_i = (I + D) G_nom)
//
// For SISO data these are |G_i - G_nom| and |G_i / G_nom - 1|. Optionally each term is inflated by
// the FRF random error (Bendat & Piersol, Random Data, ch. 9, random error of frequency-response
// estimates): the normalized random error of |H| estimated from n_avg averages with
// magnitude-squared coherence gamma^2 is
//
//   eps = sqrt(1 - gamma^2) / (|gamma| sqrt(2 n_avg)),
//
// and the term becomes sigma_max(D_i) + k ||E_i||_F with E_i = eps_i .* |G_i| entrywise
// (multiplicative forms: times ||G_nom^-1||_2). ||E||_F bounds sigma_max of any perturbation whose
// entries are bounded by E, so the inflated radius still covers every such FRF.
#pragma once

#include <string>
#include <vector>

#include "kestrel/lti/frequency_response_data.hpp"
#include "kestrel/lti/state_space.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::weights {

enum class UncertaintyForm { kAdditive, kInputMultiplicative, kOutputMultiplicative };

struct UncertaintyOptions {
  UncertaintyForm form = UncertaintyForm::kAdditive;
  // Inflate by the random error; needs coherence in every measurement and averages >= 1.
  bool inflate_by_random_error = false;
  int averages = 0;  // n_avg, the number of averages of each FRF estimate
  // k: the random error is added k times (1: one standard deviation, 2: about 95 %); > 0.
  double error_multiplier = 1.0;
};

enum class UncertaintyStatus {
  kOk,
  kNominalSingular,       // multiplicative form, G_nom(jw) singular (radius +inf there)
  kUnboundedRandomError,  // coherence 0 at some point (radius +inf there)
};

struct UncertaintyRadius {
  Vector frequencies;              // nw, rad/s
  Vector radius;                   // nw, r(w_k) (+inf where status says so)
  std::vector<Index> attained_by;  // nw, index of the measurement attaining the max
  Vector random_error;             // nw, the inflation term of that measurement (0 if none)
  UncertaintyStatus status = UncertaintyStatus::kOk;
  std::string message;  // names the first bad frequency unless kOk
};

// eps = sqrt(1 - gamma2) / (sqrt(gamma2) sqrt(2 averages)); gamma2 in [0, 1] (magnitude-squared
// coherence), averages >= 1; +inf for gamma2 = 0.
double frf_random_error(double coherence, int averages);

// Radius of measurements (all ny x nu, one grid: see combine_measurements) about a nominal
// response on the same grid. Multiplicative forms need square data.
UncertaintyRadius uncertainty_radius(const std::vector<lti::FrequencyResponse>& measurements,
                                     const lti::FrequencyResponse& nominal,
                                     const UncertaintyOptions& options = {});
// The same about a nominal model, evaluated at the measurements' frequencies.
UncertaintyRadius uncertainty_radius(const std::vector<lti::FrequencyResponse>& measurements,
                                     const lti::StateSpace& nominal,
                                     const UncertaintyOptions& options = {});

enum class CloudCentre {
  kMean,     // entrywise mean of the measurements
  kMinimax,  // entrywise centre of the smallest enclosing circle in the complex plane
             // (Welzl 1991): for SISO data it minimizes the additive radius at each w
};

// Centre of the measurement cloud per frequency, to be used as the nominal (no coherence).
lti::FrequencyResponse measurement_centre(const std::vector<lti::FrequencyResponse>& measurements,
                                          CloudCentre centre = CloudCentre::kMinimax);

}  // namespace kestrel::weights
