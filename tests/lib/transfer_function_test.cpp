#include "kestrel/lti/transfer_function.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/frequency_response.hpp"

namespace kestrel::lti {
namespace {

Complex evaluate(const StateSpace& sys, Complex s) {
  const Index n = sys.num_states();
  const ComplexMatrix resolvent = (s * ComplexMatrix::Identity(n, n) - sys.A().cast<Complex>());
  return (sys.C().cast<Complex>() * resolvent.partialPivLu().solve(sys.B().cast<Complex>()) +
          sys.D().cast<Complex>())(0, 0);
}

TEST(TransferFunction, RealizesTheRationalFunction) {
  Vector num(3), den(4);
  num << 2.0, -1.0, 3.0;
  den << 2.0, 3.0, 5.0, 7.0;
  const StateSpace sys = transfer_function(num, den);
  EXPECT_EQ(sys.num_states(), 3);
  for (const Complex s : {Complex(0.0, 0.3), Complex(-1.0, 2.0), Complex(4.0, -7.0)}) {
    const Complex expected =
        (2.0 * s * s - s + 3.0) / (2.0 * s * s * s + 3.0 * s * s + 5.0 * s + 7.0);
    EXPECT_LT(std::abs(evaluate(sys, s) - expected), 1e-13 * std::abs(expected));
  }
  // Biproper: D is the ratio of the leading coefficients.
  Vector b(2), a(2);
  b << 3.0, 1.0;
  a << 2.0, 4.0;
  EXPECT_DOUBLE_EQ(transfer_function(b, a).D()(0, 0), 1.5);
}

TEST(TransferFunction, RejectsImproperAndDegenerateInput) {
  Vector num(3), den(2);
  num << 1.0, 0.0, 0.0;
  den << 1.0, 1.0;
  EXPECT_THROW(transfer_function(num, den), InvalidInput);
  Vector zero_lead(2);
  zero_lead << 0.0, 1.0;
  EXPECT_THROW(transfer_function(den, zero_lead), InvalidInput);
}

TEST(PadeDelay, IsAllPassStableAndMatchesTheDelayAtLowFrequency) {
  const double tau = 0.3e-3;
  for (int order = 1; order <= 6; ++order) {
    const StateSpace pade = pade_delay(tau, order);
    EXPECT_EQ(pade.num_states(), order);
    EXPECT_TRUE(is_stable(pade));
    for (double w : {10.0, 300.0, 3000.0, 30000.0}) {
      const Complex g = evaluate(pade, Complex(0.0, w));
      EXPECT_NEAR(std::abs(g), 1.0, 1e-12) << "order " << order << " w " << w;
    }
    // Phase error of order (w tau)^(2N + 1) at w tau = 0.1.
    const double w = 0.1 / tau;
    const double phase_error = std::abs(std::arg(evaluate(pade, Complex(0.0, w))) + w * tau);
    EXPECT_LT(phase_error, std::pow(0.1, 2 * order + 1)) << "order " << order;
  }
  EXPECT_EQ(pade_delay(0.0, 2).num_states(), 0);
  EXPECT_THROW(pade_delay(-1.0, 2), InvalidInput);
  EXPECT_THROW(pade_delay(1e-3, 0), InvalidInput);
}

}  // namespace
}  // namespace kestrel::lti
