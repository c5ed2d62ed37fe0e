#include "kestrel/base/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

namespace kestrel {
namespace {

// The reference outputs of SplitMix64 for seed 1234567 (Vigna's splitmix64.c test values).
TEST(SplitMix64, MatchesTheReferenceSequence) {
  SplitMix64 stream(1234567);
  EXPECT_EQ(stream(), 6457827717110365317ull);
  EXPECT_EQ(stream(), 3203168211198807973ull);
  EXPECT_EQ(stream(), 9817491932198370423ull);
  EXPECT_EQ(stream(), 4593380528125082431ull);
  EXPECT_EQ(stream(), 16408922859458223821ull);
}

TEST(SplitMix64, SubstreamSeedIsTheMixOfTheSeedsStreamPosition) {
  // Stream `index` starts where a stream from `seed` would be after index + 1 steps.
  SplitMix64 stream(42);
  for (std::uint64_t index = 0; index < 5; ++index) EXPECT_EQ(substream_seed(42, index), stream());
}

TEST(Uniform, StaysInTheHalfOpenIntervalWithTheRightMoments) {
  SplitMix64 stream(7);
  constexpr int n = 200000;
  double sum = 0, sum_sq = 0;
  for (int i = 0; i < n; ++i) {
    const double u = uniform(stream, -1.0, 3.0);
    ASSERT_GE(u, -1.0);
    ASSERT_LT(u, 3.0);
    sum += u;
    sum_sq += u * u;
  }
  const double mean = sum / n, variance = sum_sq / n - mean * mean;
  // Mean 1, variance 16/12; 5 standard errors.
  EXPECT_NEAR(mean, 1.0, 5 * std::sqrt(16.0 / 12 / n));
  EXPECT_NEAR(variance, 16.0 / 12, 0.02);
}

TEST(StandardNormal, HasUnitMomentsAndTheGaussianTail) {
  SplitMix64 stream(2026);
  constexpr int n = 200000;
  double sum = 0, sum_sq = 0, sum_4 = 0;
  int beyond_two = 0;
  for (int i = 0; i < n; ++i) {
    const double z = standard_normal(stream);
    ASSERT_TRUE(std::isfinite(z));
    sum += z;
    sum_sq += z * z;
    sum_4 += z * z * z * z;
    beyond_two += std::abs(z) > 2.0;
  }
  EXPECT_NEAR(sum / n, 0.0, 5 / std::sqrt(double(n)));
  EXPECT_NEAR(sum_sq / n, 1.0, 5 * std::sqrt(2.0 / n));
  EXPECT_NEAR(sum_4 / n, 3.0, 0.1);                       // kurtosis of a Gaussian
  EXPECT_NEAR(double(beyond_two) / n, 0.0455, 0.003);     // P(|z| > 2) = 0.0455
}

TEST(StandardNormal, IsTheSameTransformForAnyEngine) {
  // The benchmark problems draw from std::mt19937_64 through the same transform.
  std::mt19937_64 a(5), b(5);
  const double z = standard_normal(a);
  const double u1 = (static_cast<double>(b() >> 11) + 0.5) * 0x1.0p-53;
  const double u2 = static_cast<double>(b() >> 11) * 0x1.0p-53;
  EXPECT_EQ(z, std::sqrt(-2 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2));
}

}  // namespace
}  // namespace kestrel
