// SISO transfer functions as state-space models, and the Pade approximation of a delay.
#pragma once

#include "kestrel/lti/state_space.hpp"

namespace kestrel::lti {

// G(s) = (b0 s^n + ... + bn) / (a0 s^n + ... + an), coefficients in descending powers; the
// numerator may be shorter (strictly proper). Realized in observable canonical form with
// n = deg(denominator) states. Throws InvalidInput for a0 = 0, an improper G, or non-finite
// coefficients. sample_time > 0 reads the coefficients as powers of z.
StateSpace transfer_function(const Vector& numerator, const Vector& denominator,
                             double sample_time = 0.0);

// The [order/order] Pade approximation of exp(-delay s): numerator sum_k c_k (-delay s)^k,
// denominator sum_k c_k (delay s)^k, c_k = (2N - k)! N! / ((2N)! k! (N - k)!). Stable, all-pass
// (|G(jw)| = 1). delay >= 0 (0 gives the unit gain), order in [1, 10].
StateSpace pade_delay(double delay, int order);

}  // namespace kestrel::lti
