// Outcome of a matrix-equation solve (Lyapunov, Sylvester, Riccati). Numerical
// failure is reported through this status plus a message, never by an exception.
#pragma once

#include <string>
#include <string_view>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::solvers {

enum class Status {
  ok,                       // solved; the certificate numbers in the result apply
  invalid_input,            // reserved for callers that turn InvalidInput into a status
  singular,                 // the equation has no unique solution (e.g. lambda_i + lambda_j = 0)
  ill_conditioned,          // solved, but the condition estimate says few digits are reliable
  not_converged,            // an iteration (QR algorithm, Newton, ...) did not converge
  no_stabilizing_solution,  // Riccati: no stabilizing solution exists
  eigenvalues_on_axis,      // eigenvalues on the imaginary axis / unit circle block the method
  unstable,                 // the method needs a stable A (Hammarling, Gramians, H2) and A is not
};

// "ok", "singular", ... (the enumerator's name).
std::string_view to_string(Status status);

// "0.5+0i", "-1-2.5i": an eigenvalue or pole as status messages print it (6 digits).
std::string format_complex(Complex z);

}  // namespace kestrel::solvers
