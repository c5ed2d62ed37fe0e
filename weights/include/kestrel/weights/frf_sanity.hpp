// Plausibility hints for measured FRFs against the nominal model they will be fitted around:
// warnings, not errors (the data may be right), for the mistakes that wreck a weight fit
// silently.
//
//   frequency axis off by 2 pi: the measurement disagrees with the nominal by more than 100 %
//     (||H_k - G(jw_k)||_F > min(||H_k||_F, ||G(jw_k)||_F)) at most (> 50 %) of its frequencies,
//     but agrees
//     much better when its frequencies are divided (or multiplied) by 2 pi: at most half as many
//     points disagree, and the median relative error falls by at least 4x. Typical cause:
//     rad/s values under a Hz column (or the reverse).
//   unstable nominal: poles with Re p > 1e-9 max(1, |p|) (integrators are not flagged); the
//     additive radius |H - G| is then measured against a model with no frequency response
//     worth comparing near those poles, and a sign or unit error in the model is likely.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "kestrel/lti/frequency_response_data.hpp"
#include "kestrel/lti/state_space.hpp"

namespace kestrel::weights {

// One line each ("<source>: ..."), empty when nothing looks wrong. The axis check needs H and
// the nominal of the same shape and continuous time; otherwise only the pole check runs.
std::vector<std::string> frf_sanity_hints(const lti::FrequencyResponse& measured,
                                          const lti::StateSpace& nominal,
                                          std::string_view source);

}  // namespace kestrel::weights
