// Frequency response of a sparse descriptor model,
//
//   H(jw) = C (jw E - A)^-1 B + D,
//
// with one symbolic analysis of the pattern of A and E (KLU: BTF + AMD) reused at every
// frequency and one complex numeric LU per frequency; frequencies are spread over threads,
// each with its own factorization. Per point O(nnz(L + U) min(m, p)): the solve runs with
// B (m columns) or, when p < m, adjoint with C' (p columns).
#pragma once

#include "kestrel/lti/frequency_response_data.hpp"
#include "kestrel/lti/sparse_state_space.hpp"

namespace kestrel::lti {

struct SparseFrequencyResponseOptions {
  unsigned threads = 0;  // 0: std::thread::hardware_concurrency()
  // Per frequency a 1-norm estimate of rcond(jwE - A) (KLU condest, a few extra solves);
  // near_pole when it is below near_pole_rcond. Off: rcond() holds KLU's pivot ratio
  // min |U_ii| / max |U_ii| instead, a much cruder indicator.
  bool estimate_condition = true;
  double near_pole_rcond = 1e-12;
};

// Evaluates H at every w (rad/s; finite, >= 0, strictly increasing). Throws InvalidInput when
// jwE - A is exactly singular at a frequency (a pole on the imaginary axis).
FrequencyResponse frequency_response(const SparseStateSpace& sys, const Vector& w,
                                     const SparseFrequencyResponseOptions& options = {});

}  // namespace kestrel::lti
