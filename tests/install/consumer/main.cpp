// The double integrator x'' = u with Q = I, R = 1: the CARE's stabilizing solution is
// X = [sqrt(3) 1; 1 sqrt(3)] and the gain K = [1 sqrt(3)] (closed-loop poles
// (-sqrt(3) +- i) / 2). Prints K and the closed-loop poles, and exits 1 when the library's
// answer differs from the closed form, so a broken install cannot pass by printing anything.
#include <cmath>
#include <complex>
#include <iostream>

#include "kestrel/base/format.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/state_space.hpp"
#include "kestrel/solvers/riccati.hpp"
#include "kestrel/weights/performance_weight.hpp"

int main() {
  using kestrel::Matrix;
  kestrel::solvers::RiccatiProblem problem;
  problem.A = Matrix{{0.0, 1.0}, {0.0, 0.0}};
  problem.B = Matrix{{0.0}, {1.0}};
  problem.Q = Matrix::Identity(2, 2);
  problem.R = Matrix::Identity(1, 1);
  const auto result = kestrel::solvers::solve_care(problem);
  if (!result.ok()) {
    std::cerr << "solve_care: " << result.message << "\n";
    return 1;
  }
  std::cout << "K = [" << kestrel::format_double(result.K(0, 0)) << ", "
            << kestrel::format_double(result.K(0, 1)) << "] (" << result.method << ")\n";
  const kestrel::lti::StateSpace closed_loop(problem.A - problem.B * result.K, problem.B,
                                             Matrix::Identity(2, 2), Matrix::Zero(2, 1));
  const auto poles = kestrel::lti::poles(closed_loop);
  std::cout << "closed-loop poles:";
  for (const auto& p : poles) std::cout << " " << kestrel::solvers::format_complex(p);
  std::cout << "\n";
  // Floor 3 linked too: |W2| of a first-order performance weight at DC is 1/A = 100.
  const auto w2 = kestrel::weights::first_order_performance_weight(1.5, 50.0, 0.01);
  std::cout << "|W2(0)| = " << kestrel::weights::performance_weight_magnitude(w2, 0.0) << "\n";

  const double sqrt3 = std::sqrt(3.0);
  const bool gain_ok = std::abs(result.K(0, 0) - 1.0) < 1e-12 &&
                       std::abs(result.K(0, 1) - sqrt3) < 1e-12;
  const bool poles_ok = poles.size() == 2 && std::abs(poles(0).real() + sqrt3 / 2) < 1e-12 &&
                        std::abs(std::abs(poles(0).imag()) - 0.5) < 1e-12;
  if (!gain_ok || !poles_ok) {
    std::cerr << "expected K = [1, sqrt(3)] and poles (-sqrt(3) +- i)/2\n";
    return 1;
  }
  std::cout << "K = [1, sqrt(3)] and the closed-loop poles agree with the closed form to 1e-12\n";
  return 0;
}
