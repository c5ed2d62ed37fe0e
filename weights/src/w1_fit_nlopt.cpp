// W1 fit, minimax polish (NLopt SLSQP) on the epigraph form of the max log excess.
#include <nlopt.h>

#include <cmath>
#include <string>
#include <vector>

#include "w1_fit_backends.hpp"

namespace kestrel::weights::w1 {
namespace {

// ---------------------------------------------------------------------------------------------
// NLopt SLSQP polish on z = [theta, t]: min t s.t. ln e_k - F_k <= 0, F_k - ln r_k - t <= 0.
struct PolishData {
  const Problem* problem;
  Layout layout;
  int params;
  std::vector<double> F, J;
};

// Objective t (the last variable).
double polish_objective(unsigned dim, const double* z, double* grad, void*) {
  if (grad != nullptr) {
    for (unsigned i = 0; i < dim; ++i) grad[i] = 0.0;
    grad[dim - 1] = 1.0;
  }
  return z[dim - 1];
}

void polish_constraints(unsigned m, double* result, unsigned dim, const double* z, double* grad,
                        void* raw) {
  auto& d = *static_cast<PolishData*>(raw);
  const Index count = d.problem->w.size();
  log_magnitude(d.layout, z, d.problem->w, d.F.data(), grad != nullptr ? d.J.data() : nullptr,
                d.params);
  const double t = z[dim - 1];
  for (Index k = 0; k < count; ++k) {
    result[k] = d.problem->log_e(k) - d.F[k];
    result[count + k] = d.F[k] - d.problem->log_r(k) - t;
  }
  if (grad != nullptr) {
    for (Index k = 0; k < count; ++k) {
      double* lo = grad + k * dim;
      double* hi = grad + (count + k) * dim;
      for (int i = 0; i < d.params; ++i) {
        lo[i] = -d.J[k * d.params + i];
        hi[i] = d.J[k * d.params + i];
      }
      lo[dim - 1] = 0.0;
      hi[dim - 1] = -1.0;
    }
  }
  (void)m;
}

std::string nlopt_status_name(nlopt_result result) {
  const char* name = nlopt_result_to_string(result);
  return name != nullptr ? std::string(name) : "nlopt_result " + std::to_string(result);
}
}  // namespace

std::string polish(const Problem& problem, const Layout& layout, int max_evaluations,
                   std::vector<double>& theta) {
  const int params = layout.size();
  const unsigned dim = static_cast<unsigned>(params + 1);
  const Index count = problem.w.size();
  PolishData data{&problem, layout, params, std::vector<double>(static_cast<std::size_t>(count)),
                  std::vector<double>(static_cast<std::size_t>(count * params))};
  std::vector<double> lower, upper;
  parameter_bounds(layout, problem, lower, upper);
  lower.push_back(-HUGE_VAL);
  upper.push_back(HUGE_VAL);
  std::vector<double> z = theta;
  z.push_back(normalize_gain(layout, problem, z));  // feasible start, t = max excess

  nlopt_opt opt = nlopt_create(NLOPT_LD_SLSQP, dim);
  if (opt == nullptr) return "nlopt_create failed";
  nlopt_set_lower_bounds(opt, lower.data());
  nlopt_set_upper_bounds(opt, upper.data());
  nlopt_set_min_objective(opt, polish_objective, nullptr);
  const std::vector<double> tolerances(static_cast<std::size_t>(2 * count), 1e-10);
  nlopt_add_inequality_mconstraint(opt, static_cast<unsigned>(2 * count), polish_constraints, &data,
                                   tolerances.data());
  // No ftol: SLSQP's minimax steps can leave t unchanged for a few iterations while the active
  // set changes, and an ftol stop there left the start untouched.
  nlopt_set_xtol_rel(opt, 1e-8);
  nlopt_set_maxeval(opt, max_evaluations);
  double value = 0.0;
  const nlopt_result result = nlopt_optimize(opt, z.data(), &value);
  nlopt_destroy(opt);
  // Whatever the return code, z is the last iterate: keep it if finite (the caller re-normalizes
  // the gain and compares it with the start).
  bool finite = true;
  for (double v : z) finite = finite && std::isfinite(v);
  if (finite) theta.assign(z.begin(), z.begin() + params);
  return nlopt_status_name(result);
}

}  // namespace kestrel::weights::w1
