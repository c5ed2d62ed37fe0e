// lti::augw against the closed form P = [W1, -W1 G; 0, W2; 0, W3 G; I, -G] evaluated pointwise,
// its state count (one copy of G) and minimality, the closed loop F_l(P, K) against
// [W1 S; W2 K S; W3 T] (MATLAB's convention u = K e), and the refusals.
#include "kestrel/lti/mixed_sensitivity.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "test_support.hpp"
#include "transfer_eval.hpp"

namespace kestrel::lti {
namespace {

using testing::evaluate_transfer;
using testing::random_matrix;
using testing::random_stable_matrix;
using testing::relative_difference;

using testing::random_stable;

Complex frequency(int k) { return {0.0, std::pow(10.0, -2.0 + 4.0 * k / 19.0)}; }

// [W1(s), -W1(s) G(s); 0, W2(s); 0, W3(s) G(s); I, -G(s)] from the factors' own responses.
ComplexMatrix closed_form(const StateSpace& G, const StateSpace& W1, const StateSpace* W2,
                          const StateSpace* W3, Complex s) {
  const ComplexMatrix g = evaluate_transfer(G, s), w1 = evaluate_transfer(W1, s);
  const Index p = G.num_outputs(), m = G.num_inputs();
  const Index p1 = W1.num_outputs(), p2 = W2 ? W2->num_outputs() : 0,
              p3 = W3 ? W3->num_outputs() : 0;
  ComplexMatrix P = ComplexMatrix::Zero(p1 + p2 + p3 + p, p + m);
  P.block(0, 0, p1, p) = w1;
  P.block(0, p, p1, m) = -w1 * g;
  if (W2) P.block(p1, p, p2, m) = evaluate_transfer(*W2, s);
  if (W3) P.block(p1 + p2, p, p3, m) = evaluate_transfer(*W3, s) * g;
  P.block(p1 + p2 + p3, 0, p, p).setIdentity();
  P.block(p1 + p2 + p3, p, p, m) = -g;
  return P;
}

TEST(Augw, SisoPlantMatchesTheClosedFormWithOneCopyOfG) {
  const StateSpace G = random_stable(3, 1, 1, 10);
  const StateSpace W1 = random_stable(2, 1, 1, 20), W2 = random_stable(1, 1, 1, 30),
                   W3 = random_stable(2, 1, 1, 40);
  const AugmentedPlant P = augw(G, W1, W2, W3);
  EXPECT_EQ(P.plant.num_states(), 3 + 2 + 1 + 2);
  EXPECT_EQ(minimal_realization(P.plant).num_states(), 8);  // nothing to remove
  EXPECT_EQ(P.ncon, 1);
  EXPECT_EQ(P.nmeas, 1);
  EXPECT_EQ(P.plant.input_names(), (std::vector<std::string>{"w", "u"}));
  EXPECT_EQ(P.plant.output_names(), (std::vector<std::string>{"z1", "z2", "z3", "e"}));
  for (int k = 0; k < 20; ++k) {
    const Complex s = frequency(k);
    EXPECT_LT(relative_difference(evaluate_transfer(P.plant, s), closed_form(G, W1, &W2, &W3, s)),
              1e-12)
        << "w = " << s.imag();
  }
}

TEST(Augw, MimoPlantWithAndWithoutTheOptionalWeights) {
  // G: 2 outputs, 3 inputs; W1 2 -> 2, W2 3 -> 3 (static), W3 2 -> 1.
  const StateSpace G = random_stable(4, 2, 3, 50);
  const StateSpace W1 = random_stable(2, 2, 2, 60);
  const StateSpace W2 = StateSpace::gain(random_matrix(3, 3, 70));
  const StateSpace W3 = random_stable(1, 1, 2, 80);
  struct Case {
    const StateSpace* w2;
    const StateSpace* w3;
  };
  for (const Case c : {Case{&W2, &W3}, Case{nullptr, &W3}, Case{&W2, nullptr}, Case{nullptr, nullptr}}) {
    const AugmentedPlant P =
        augw(G, W1, c.w2 ? std::optional<StateSpace>(*c.w2) : std::nullopt,
             c.w3 ? std::optional<StateSpace>(*c.w3) : std::nullopt);
    const Index expected_states = 4 + 2 + (c.w3 ? 1 : 0);
    EXPECT_EQ(P.plant.num_states(), expected_states);
    EXPECT_EQ(P.plant.num_inputs(), 2 + 3);
    EXPECT_EQ(P.plant.num_outputs(), 2 + (c.w2 ? 3 : 0) + (c.w3 ? 1 : 0) + 2);
    EXPECT_EQ(P.ncon, 3);
    EXPECT_EQ(P.nmeas, 2);
    for (int k = 0; k < 20; ++k) {
      const Complex s = frequency(k);
      EXPECT_LT(relative_difference(evaluate_transfer(P.plant, s), closed_form(G, W1, c.w2, c.w3, s)),
                1e-12);
    }
  }
}

TEST(Augw, ClosingTheLoopGivesTheWeightedSensitivities) {
  // u = K e: F_l(P, K) = [W1 S; W2 K S; W3 T], S = (I + G K)^-1, T = G K S.
  const StateSpace G = random_stable(2, 1, 1, 90), K = random_stable(1, 1, 1, 95);
  const StateSpace W1 = random_stable(1, 1, 1, 100), W2 = random_stable(1, 1, 1, 110),
                   W3 = random_stable(1, 1, 1, 120);
  const AugmentedPlant P = augw(G, W1, W2, W3);
  const StateSpace loop = lft_lower(P.plant, K, P.nmeas, P.ncon);
  for (int k = 0; k < 20; ++k) {
    const Complex s = frequency(k);
    const Complex g = evaluate_transfer(G, s)(0, 0), kk = evaluate_transfer(K, s)(0, 0);
    const Complex S = 1.0 / (1.0 + g * kk), T = g * kk * S;
    ComplexMatrix expected(3, 1);
    expected << evaluate_transfer(W1, s)(0, 0) * S, evaluate_transfer(W2, s)(0, 0) * kk * S,
        evaluate_transfer(W3, s)(0, 0) * T;
    EXPECT_LT(relative_difference(evaluate_transfer(loop, s), expected), 1e-11);
  }
}

std::string error_of(const StateSpace& G, const StateSpace& W1,
                     const std::optional<StateSpace>& W2 = std::nullopt,
                     const std::optional<StateSpace>& W3 = std::nullopt) {
  try {
    augw(G, W1, W2, W3);
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(Augw, RefusesUnstableWeightsSizeMismatchesAndSampleTimeMixtures) {
  const StateSpace G = random_stable(2, 2, 1, 130);
  const StateSpace W1 = random_stable(1, 2, 2, 140);
  const StateSpace integrator(Matrix::Zero(1, 1), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                              Matrix::Zero(1, 1));
  EXPECT_NE(error_of(G, StateSpace(Matrix::Constant(1, 1, 0.5), Matrix::Ones(1, 2),
                                   Matrix::Ones(1, 1), Matrix::Zero(1, 2)))
                .find("W1: unstable weight: pole(s) 0.5+0i with Re >= 0"),
            std::string::npos);
  EXPECT_NE(error_of(G, W1, integrator).find("W2: unstable weight"), std::string::npos);
  EXPECT_NE(error_of(G, StateSpace::gain(Matrix::Ones(1, 1))).find(
                "W1: expected 2 inputs (the outputs of G: W1 weighs e), got 1"),
            std::string::npos);
  EXPECT_NE(error_of(G, W1, StateSpace::gain(Matrix::Ones(2, 2))).find("W2: expected 1 inputs"),
            std::string::npos);
  EXPECT_NE(error_of(G, W1, std::nullopt, StateSpace::gain(Matrix::Ones(1, 1))).find(
                "W3: expected 2 inputs"),
            std::string::npos);
  const StateSpace discrete(Matrix::Constant(1, 1, 0.5), Matrix::Ones(1, 2), Matrix::Ones(2, 1),
                            Matrix::Zero(2, 2), 0.01);
  EXPECT_NE(error_of(G, discrete).find("W1 and G"), std::string::npos) << error_of(G, discrete);
}

}  // namespace
}  // namespace kestrel::lti
