#include "kestrel/lti/sparse_frequency_response.hpp"

#include <algorithm>

#include "kestrel/base/parallel.hpp"

namespace kestrel::lti {

FrequencyResponse frequency_response(const SparseStateSpace& sys, const Vector& w,
                                     const SparseFrequencyResponseOptions& options) {
  require_frequency_grid(w, "frequencies");
  if (!(options.near_pole_rcond >= 0.0 && options.near_pole_rcond <= 1.0))
    throw_invalid("near_pole_rcond", "expected a value in [0, 1]");
  const Index nw = w.size(), m = sys.num_inputs(), p = sys.num_outputs();
  const solvers::SparsePencil pencil(sys.A(), sys.E());
  // jwE - A = -(A + s E) with s = -jw.
  const bool adjoint = p < m;
  const ComplexMatrix rhs =
      adjoint ? ComplexMatrix(sys.C().transpose().cast<Complex>()) : sys.B().cast<Complex>();
  std::vector<ComplexMatrix> response(static_cast<std::size_t>(nw));
  Vector rcond(nw);
  parallel_for(nw, static_cast<int>(std::min(options.threads, 4096u)), [&](std::int64_t k) {
    const Complex s(0.0, -w(k));
    const solvers::PencilFactorization f = pencil.factor(s);
    if (!f.ok())
      throw_invalid("frequencies", "jwE - A at w = " + format_double(w(k)) + " rad/s is " +
                                       f.message() + " (a pole on the imaginary axis)");
    ComplexMatrix X = rhs;
    if (adjoint) {
      f.solve_adjoint(X);  // (A + sE)^-H C'
      response[static_cast<std::size_t>(k)] = -(X.adjoint() * sys.B()) + sys.D();
    } else {
      f.solve(X);
      response[static_cast<std::size_t>(k)] = -(sys.C() * X) + sys.D();
    }
    rcond(k) = options.estimate_condition ? f.rcond() : f.pivot_ratio();
  });
  std::vector<bool> near_pole(static_cast<std::size_t>(nw));
  for (Index k = 0; k < nw; ++k) {
    rcond(k) = std::clamp(rcond(k), 0.0, 1.0);
    near_pole[static_cast<std::size_t>(k)] = rcond(k) < options.near_pole_rcond;
  }
  FrequencyResponseChannels channels;
  channels.input_names = sys.input_names();
  channels.output_names = sys.output_names();
  FrequencyResponse result(w, std::move(response), {}, std::move(channels));
  result.set_model_diagnostics(std::move(rcond), std::move(near_pole));
  return result;
}

}  // namespace kestrel::lti
