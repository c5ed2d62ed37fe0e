// TEMPORARY (branch hinfsyn): to_string(HinfSynthesisStatus) until the lead's
// hinf_state_feedback.cpp lands on main; delete this file when merging main.
#include "kestrel/lti/hinf_synthesis.hpp"

namespace kestrel::lti {

const char* to_string(HinfSynthesisStatus status) {
  switch (status) {
    case HinfSynthesisStatus::ok:
      return "ok";
    case HinfSynthesisStatus::invalid_input:
      return "invalid_input";
    case HinfSynthesisStatus::assumption_failed:
      return "assumption_failed";
    case HinfSynthesisStatus::infeasible:
      return "infeasible";
    case HinfSynthesisStatus::not_converged:
      return "not_converged";
    case HinfSynthesisStatus::verification_failed:
      return "verification_failed";
  }
  return "unknown";
}

}  // namespace kestrel::lti
