// The one seeded random-number policy. Every random stream in Kestrel is a SplitMix64 stream
// (Steele, Lea & Flood 2014) from an explicit seed, never std::random_device and never a
// std:: distribution (their algorithms are implementation-defined, so results would change
// with the standard library): uniforms and normals are drawn from the raw 64-bit outputs by
// the transforms below, so a seed gives the same numbers on every platform with IEEE doubles
// and a correctly rounded log/cos. Parallel work uses one stream per item, seeded with
// substream_seed(seed, item), so results do not depend on the number of threads.
// (The CAREX-style random Riccati problems of the benchmarks draw from std::mt19937_64, which
// the standard specifies exactly, through the same transforms: their published tables pin it.)
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <utility>

namespace kestrel {

// The SplitMix64 output function: a bijective 64-bit mix.
constexpr std::uint64_t splitmix64_mix(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

inline constexpr std::uint64_t kSplitMix64Increment = 0x9E3779B97F4A7C15ull;  // 2^64 / phi

// A SplitMix64 stream; a UniformRandomBitGenerator, so it also works with std:: algorithms
// that only need raw bits (std::shuffle is implementation-defined too: avoid it for results).
class SplitMix64 {
 public:
  using result_type = std::uint64_t;
  explicit constexpr SplitMix64(std::uint64_t seed) : state_(seed) {}
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return std::numeric_limits<result_type>::max(); }
  constexpr result_type operator()() { return splitmix64_mix(state_ += kSplitMix64Increment); }

 private:
  std::uint64_t state_;
};

// The seed of stream `index` derived from `seed` (an independent-looking SplitMix64 start).
constexpr std::uint64_t substream_seed(std::uint64_t seed, std::uint64_t index) {
  return splitmix64_mix(seed + index * kSplitMix64Increment + kSplitMix64Increment);
}

// Uniform on [0, 1) with 53 random bits.
template <class Engine>
double uniform01(Engine& engine) {
  return static_cast<double>(engine() >> 11) * 0x1.0p-53;
}

// Uniform on (0, 1): never 0 or 1 (for logarithms).
template <class Engine>
double uniform_open01(Engine& engine) {
  return (static_cast<double>(engine() >> 11) + 0.5) * 0x1.0p-53;
}

// Uniform on [lower, upper).
template <class Engine>
double uniform(Engine& engine, double lower, double upper) {
  return lower + (upper - lower) * uniform01(engine);
}

// Standard normal by Box-Muller from two uniforms (the first in (0, 1), so the log is finite).
template <class Engine>
double standard_normal(Engine& engine) {
  const double u1 = uniform_open01(engine);
  const double u2 = uniform01(engine);
  return std::sqrt(-2 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
}

// Two independent standard normals from one Box-Muller step: r cos(phase), r sin(phase).
template <class Engine>
std::pair<double, double> standard_normal_pair(Engine& engine) {
  const double r = std::sqrt(-2.0 * std::log(uniform_open01(engine)));
  const double phase = 2.0 * std::numbers::pi * uniform_open01(engine);
  return {r * std::cos(phase), r * std::sin(phase)};
}

}  // namespace kestrel
