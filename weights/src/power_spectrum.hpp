// Private to weights/: the factored power spectrum |W(jw)|^2 and its exact certificate.
#pragma once

#include <vector>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "kestrel/weights/w1_fit.hpp"

namespace kestrel::weights::detail {

// One factor of |W(jw)|^2 as a polynomial in x = w^2, written so that it is evaluated without
// cancellation:
//   linear    (root -sigma):           q(x) = x + center,               center = sigma^2
//   quadratic (roots sigma +- j nu):   q(x) = (x - center)^2 + beta x,  center = sigma^2 + nu^2
//                                                                       beta = 4 sigma^2
// (|jw - z|^2 |jw - conj z|^2 = (x - |z|^2)^2 + 4 sigma^2 x.)
struct PowerFactor {
  bool quadratic = false;
  double center = 0.0;
  double beta = 0.0;
  double value(double x) const {
    if (!quadratic) return x + center;
    const double e = x - center;
    return e * e + beta * x;
  }
};

// |W(jw)|^2 = exp(log_gain2) prod num_i(x) / prod den_j(x).
struct PowerSpectrum {
  double log_gain2 = 0.0;
  std::vector<PowerFactor> num, den;
  double log_magnitude2(double x) const;
};

// Throws InvalidInput unless w (K >= 2, finite, > 0, strictly increasing) and radius (K, finite,
// > 0) are a valid grid.
void validate_grid(const Vector& w, const Vector& radius);

// max_k 20 log10(max(r_{k-1}, r_k, r_{k+1}) / r_k): no weight certified against the step envelope
// of radius has a smaller max excess over radius at the grid points.
double excess_lower_bound_db(const Vector& radius);

// Certificate and statistics of spectrum against the step envelope of radius (see w1_fit.hpp).
WeightCertificate certify_power_spectrum(const PowerSpectrum& spectrum, const Vector& w,
                                         const Vector& radius);

}  // namespace kestrel::weights::detail
