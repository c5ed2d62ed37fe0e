// Unit mix-up hints: a frequency axis off by 2 pi against the nominal, an unstable nominal; and
// silence where the data are right (an integrator is not an unstable pole).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <numbers>

#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/weights/frf_sanity.hpp"

namespace kestrel::weights {
namespace {

using ::testing::HasSubstr;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

// G(s) = 100 / (s^2 + 2 s + 100): a resonance at 10 rad/s.
lti::StateSpace resonance() {
  return lti::StateSpace(Matrix{{0.0, 1.0}, {-100.0, -2.0}}, Matrix{{0.0}, {1.0}},
                         Matrix{{100.0, 0.0}}, Matrix::Zero(1, 1));
}

// The model's response at w_true, filed under the frequencies w_true * axis_error.
lti::FrequencyResponse measured(const lti::StateSpace& truth, double axis_error) {
  const Vector w_true = lti::log_frequency_grid(3.0, 300.0, 60);
  const lti::FrequencyResponse response = lti::frequency_response(truth, w_true);
  return lti::FrequencyResponse(axis_error * w_true, response.response(), {});
}

TEST(FrfSanity, RightUnitsGiveNoHint) {
  EXPECT_TRUE(frf_sanity_hints(measured(resonance(), 1.0), resonance(), "a.csv").empty());
  // 30 % off everywhere is a model error, not a unit error.
  const lti::StateSpace scaled(resonance().A(), resonance().B(), 1.3 * resonance().C(),
                               resonance().D());
  EXPECT_TRUE(frf_sanity_hints(measured(scaled, 1.0), resonance(), "a.csv").empty());
  // A double integrator (poles at 0) is marginal, not unstable.
  const lti::StateSpace integrator(Matrix::Zero(2, 2) + Matrix{{0.0, 1.0}, {0.0, 0.0}},
                                   Matrix{{0.0}, {1.0}}, Matrix{{1.0, 0.0}}, Matrix::Zero(1, 1));
  EXPECT_TRUE(frf_sanity_hints(measured(integrator, 1.0), integrator, "a.csv").empty());
}

TEST(FrfSanity, RadiansPerSecondUnderAHertzColumnIsNamed) {
  // rad/s values read as Hz: every frequency 2 pi too high.
  const auto hints = frf_sanity_hints(measured(resonance(), kTwoPi), resonance(), "a.csv");
  ASSERT_EQ(hints.size(), 1u);
  EXPECT_THAT(hints[0], HasSubstr("a.csv: the measurement differs from the nominal model by "
                                  "more than 100 % at "));
  EXPECT_THAT(hints[0], HasSubstr("with its frequencies divided by 2 pi: the frequencies may be "
                                  "in rad/s, not Hz"));
  // And the reverse: Hz values under a rad/s column.
  const auto reverse =
      frf_sanity_hints(measured(resonance(), 1.0 / kTwoPi), resonance(), "b.csv");
  ASSERT_EQ(reverse.size(), 1u);
  EXPECT_THAT(reverse[0], HasSubstr("multiplied by 2 pi: the frequencies may be in Hz, not rad/s"));
  // No axis check without a comparable nominal (shape differs).
  const lti::StateSpace two_outputs(resonance().A(), resonance().B(),
                                    Matrix{{100.0, 0.0}, {0.0, 1.0}}, Matrix::Zero(2, 1));
  EXPECT_TRUE(frf_sanity_hints(measured(resonance(), kTwoPi), two_outputs, "c.csv").empty());
}

TEST(FrfSanity, UnstableNominalIsNamed) {
  // G(s) = 1 / (s - 1) (pole 1) beside a stable one; data consistent with it.
  const lti::StateSpace unstable(Matrix{{1.0, 0.0}, {0.0, -5.0}}, Matrix{{1.0}, {1.0}},
                                 Matrix{{1.0, 1.0}}, Matrix::Zero(1, 1));
  const auto hints = frf_sanity_hints(measured(unstable, 1.0), unstable, "d.csv");
  ASSERT_EQ(hints.size(), 1u);
  EXPECT_EQ(hints[0],
            "d.csv: the nominal model has 1 pole(s) in the open right half-plane (largest real "
            "part 1): check its sign and units before fitting a weight around it");
}

}  // namespace
}  // namespace kestrel::weights
