// Helpers shared by the test suites: seeded random models, matrix comparisons,
// and access to ../shared data (skipping when it is absent).
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <string>

#include "kestrel/base/types.hpp"

namespace kestrel::testing {

// Deterministic Gaussian matrix from a seed.
Matrix random_matrix(Index rows, Index cols, std::uint64_t seed);

// A random stable A (eigenvalues with real part in [-max_decay, -min_decay]),
// built as V * blockdiag(real poles, 2x2 rotations) * V^-1 with a well-conditioned V.
Matrix random_stable_matrix(Index n, std::uint64_t seed, double min_decay = 0.1,
                            double max_decay = 10.0);

// ||a - b||_F / max(||b||_F, tiny) for real and complex matrices.
double relative_difference(const Matrix& a, const Matrix& b);
double relative_difference(const ComplexMatrix& a, const ComplexMatrix& b);

// Reference data named by its place in ../shared (<relative>, e.g. "compleib/json/AC4.json"):
// a file from the repository's data/ when it ships there (data/README.md: slicot_benchmark_data
// -> data/slicot, compleib/json -> data/compleib, rail -> data/rail), else from ../shared; a
// folder from ../shared when present (data/ holds a subset of COMPleib and rail), else data/.
// Empty when neither has it.
std::filesystem::path shared_path(const std::string& relative);
// The repository's copy of ../shared/<relative> (same mapping), or empty when it ships none.
std::filesystem::path bundled_path(const std::string& relative);
std::filesystem::path test_data_path(const std::string& relative);

}  // namespace kestrel::testing

// Skips the current test, with a message, when shared_path(relative) finds nothing.
#define KESTREL_REQUIRE_SHARED(var, relative)                                  \
  const std::filesystem::path var = ::kestrel::testing::shared_path(relative); \
  if (var.empty()) GTEST_SKIP() << "../shared/" << (relative) << " not present; skipped"
