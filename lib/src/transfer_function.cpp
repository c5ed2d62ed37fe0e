#include "kestrel/lti/transfer_function.hpp"

#include <cmath>
#include <string>

namespace kestrel::lti {

StateSpace transfer_function(const Vector& numerator, const Vector& denominator,
                             double sample_time) {
  require_finite(Matrix(numerator), "numerator");
  require_finite(Matrix(denominator), "denominator");
  if (denominator.size() == 0 || denominator(0) == 0.0)
    throw InvalidInput("denominator: the leading coefficient must be nonzero");
  const Index n = denominator.size() - 1;
  if (numerator.size() > denominator.size())
    throw InvalidInput("numerator: degree " + std::to_string(numerator.size() - 1) +
                       " exceeds the denominator's " + std::to_string(n) + " (improper)");
  // Monic denominator; numerator padded to n + 1 coefficients.
  const Vector a = denominator / denominator(0);
  Vector b = Vector::Zero(n + 1);
  b.tail(numerator.size()) = numerator / denominator(0);
  const double d = b(0);
  // Observable canonical form: x' = A x + B u, y = x_1 + d u, A with -a in the first column.
  Matrix A = Matrix::Zero(n, n), B(n, 1), C = Matrix::Zero(1, n);
  for (Index i = 0; i < n; ++i) {
    A(i, 0) = -a(i + 1);
    if (i + 1 < n) A(i, i + 1) = 1.0;
    B(i, 0) = b(i + 1) - a(i + 1) * d;
  }
  if (n > 0) C(0, 0) = 1.0;
  return StateSpace(A, B, C, Matrix::Constant(1, 1, d), sample_time);
}

StateSpace pade_delay(double delay, int order) {
  if (!(delay >= 0.0) || !std::isfinite(delay))
    throw InvalidInput("delay: expected a finite value >= 0, got " + std::to_string(delay));
  if (order < 1 || order > 10)
    throw InvalidInput("order: expected 1..10, got " + std::to_string(order));
  if (delay == 0.0) return StateSpace::gain(Matrix::Ones(1, 1));
  // c_k by the recurrence c_{k+1} = c_k (N - k) / ((2N - k)(k + 1)), c_0 = 1.
  const int N = order;
  Vector numerator(N + 1), denominator(N + 1);  // descending powers of s
  double c = 1.0;
  for (int k = 0; k <= N; ++k) {
    const double term = c * std::pow(delay, k);
    denominator(N - k) = term;
    numerator(N - k) = (k % 2 == 0 ? 1.0 : -1.0) * term;
    c *= static_cast<double>(N - k) / (static_cast<double>(2 * N - k) * (k + 1));
  }
  return transfer_function(numerator, denominator);
}

}  // namespace kestrel::lti
