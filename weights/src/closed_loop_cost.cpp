#include "kestrel/weights/closed_loop_cost.hpp"

#include <cmath>
#include <limits>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/hinf_norm.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "power_spectrum.hpp"

namespace kestrel::weights {

ClosedLoopCost closed_loop_cost(const lti::StateSpace& nominal, const lti::StateSpace& controller,
                                const lti::StateSpace& W1, const Vector& w, const Vector& radius,
                                UncertaintyForm form, bool positive_feedback) {
  detail::validate_grid(w, radius);
  const std::pair<const char*, const lti::StateSpace*> systems[] = {
      {"nominal", &nominal}, {"controller", &controller}, {"W1", &W1}};
  for (const auto& [name, system] : systems) {
    if (system->is_discrete())
      throw InvalidInput(std::string(name) + ": expected a continuous-time system");
  }
  if (W1.num_inputs() != 1 || W1.num_outputs() != 1)
    throw InvalidInput("W1: expected a SISO weight");
  const Index p = nominal.num_outputs(), m = nominal.num_inputs();
  if (controller.num_inputs() != p || controller.num_outputs() != m)
    throw InvalidInput("controller: expected " + std::to_string(m) + " x " + std::to_string(p) +
                       " (inputs = the nominal's outputs), got " +
                       std::to_string(controller.num_outputs()) + " x " +
                       std::to_string(controller.num_inputs()));
  // Negative feedback through -K when the loop is u = K y.
  const lti::StateSpace K = positive_feedback ? -controller : controller;
  ClosedLoopCost cost;
  lti::StateSpace M = lti::StateSpace::gain(Matrix::Zero(1, 1));
  switch (form) {
    case UncertaintyForm::kAdditive:
      cost.transfer = "K S";
      M = lti::feedback(K, nominal);  // K (I + G K)^-1
      break;
    case UncertaintyForm::kInputMultiplicative:
      cost.transfer = "K G (I + K G)^-1";
      M = lti::feedback(K * nominal, lti::StateSpace::gain(Matrix::Identity(m, m)));
      break;
    case UncertaintyForm::kOutputMultiplicative:
      cost.transfer = "G K (I + G K)^-1";
      M = lti::feedback(nominal * K, lti::StateSpace::gain(Matrix::Identity(p, p)));
      break;
  }
  // M's state is the whole loop's [x_G; x_K]: its stability is the loop's internal stability.
  cost.closed_loop_stable = lti::is_stable(M);

  const lti::FrequencyResponse loop = lti::frequency_response(M, w);
  const lti::FrequencyResponse weight = lti::frequency_response(W1, w);
  const Matrix sigma = lti::singular_values(loop);
  for (Index k = 0; k < w.size(); ++k) {
    const double s = sigma(0, k);
    if (radius(k) * s > cost.raw_peak) {
      cost.raw_peak = radius(k) * s;
      cost.raw_peak_frequency = w(k);
    }
    cost.fit_grid_peak = std::max(cost.fit_grid_peak, std::abs(weight.at(k)(0, 0)) * s);
  }
  if (!cost.closed_loop_stable) {
    cost.fit_hinf = std::numeric_limits<double>::infinity();
    cost.fit_peak_frequency = std::numeric_limits<double>::quiet_NaN();
    cost.cost_db = std::numeric_limits<double>::infinity();
    cost.message = "the nominal closed loop is unstable (max Re lambda = " +
                   std::to_string(lti::stability_margin(M)) + ")";
    return cost;
  }
  // W1 is scalar, so W1 M = M (W1 I): one copy of W1 per input of M.
  lti::StateSpace weights = W1;
  for (Index i = 1; i < M.num_inputs(); ++i) weights = lti::append(weights, W1);
  const lti::HinfNormResult norm = lti::hinf_norm(M * weights);
  cost.fit_hinf = norm.norm;
  cost.fit_peak_frequency = norm.peak_frequency;
  cost.cost_db = 20.0 * std::log10(cost.fit_hinf / cost.raw_peak);
  cost.message =
      norm.status == lti::HinfNormStatus::ok
          ? "ok"
          : "||W1 M||_inf: " + std::string(lti::to_string(norm.status)) + ": " + norm.message;
  return cost;
}

}  // namespace kestrel::weights
