#include "test_support.hpp"

#include <random>
#include <string>
#include <utility>

namespace kestrel::testing {

Matrix random_matrix(Index rows, Index cols, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix M(rows, cols);
  for (Index j = 0; j < cols; ++j)
    for (Index i = 0; i < rows; ++i) M(i, j) = normal(rng);
  return M;
}

Matrix random_stable_matrix(Index n, std::uint64_t seed, double min_decay, double max_decay) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> decay(min_decay, max_decay);
  std::uniform_real_distribution<double> frequency(0.1, 20.0);
  Matrix J = Matrix::Zero(n, n);
  Index i = 0;
  while (i < n) {
    if (i + 1 < n && (i % 3 == 0)) {
      const double re = -decay(rng), im = frequency(rng);
      J(i, i) = re;
      J(i + 1, i + 1) = re;
      J(i, i + 1) = im;
      J(i + 1, i) = -im;
      i += 2;
    } else {
      J(i, i) = -decay(rng);
      i += 1;
    }
  }
  // V = I + small random perturbation keeps cond(V) modest at every size.
  Matrix V = Matrix::Identity(n, n) + random_matrix(n, n, seed + 1) / (2.0 * std::sqrt(double(n)));
  return V * J * V.inverse();
}

double relative_difference(const Matrix& a, const Matrix& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

double relative_difference(const ComplexMatrix& a, const ComplexMatrix& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

std::filesystem::path bundled_path(const std::string& relative) {
  static const std::pair<std::string, std::string> kShipped[] = {
      {"slicot_benchmark_data", "slicot"}, {"compleib/json", "compleib"}, {"rail", "rail"}};
  for (const auto& [shared, bundled] : kShipped) {
    if (relative.compare(0, shared.size(), shared) != 0) continue;
    const std::string rest = relative.substr(shared.size());
    if (!rest.empty() && rest.front() != '/') continue;
    const auto path = std::filesystem::path(KESTREL_SOURCE_DIR) / "data" / (bundled + rest);
    return std::filesystem::exists(path) ? path : std::filesystem::path();
  }
  return {};
}

std::filesystem::path shared_path(const std::string& relative) {
  const std::filesystem::path shared = std::filesystem::path(KESTREL_SHARED_DIR) / relative;
  const std::filesystem::path bundled = bundled_path(relative);
  const bool shared_exists = std::filesystem::exists(shared);
  if (!bundled.empty() && !(shared_exists && std::filesystem::is_directory(shared))) return bundled;
  return shared_exists ? shared : std::filesystem::path();
}

std::filesystem::path test_data_path(const std::string& relative) {
  return std::filesystem::path(KESTREL_TEST_DATA_DIR) / relative;
}

}  // namespace kestrel::testing
