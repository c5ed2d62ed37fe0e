// The Riccati solvers run some LAPACK kernels (Hessenberg QR, the doubling's recompression,
// small LUs) on one OpenBLAS thread and restore the thread count afterwards; solves that run
// concurrently must not leave it at one.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>
#include <vector>

#include "kestrel/solvers/riccati.hpp"
#include "test_support.hpp"

extern "C" {
void openblas_set_num_threads(int num_threads);
int openblas_get_num_threads(void);
}

namespace kestrel::solvers {
namespace {

RiccatiProblem stable_problem(Index n, Index m, std::uint64_t seed) {
  RiccatiProblem p;
  p.A = testing::random_matrix(n, n, seed) / std::sqrt(double(n)) - 0.5 * Matrix::Identity(n, n);
  p.B = testing::random_matrix(n, m, seed + 1);
  const Matrix C = testing::random_matrix(m, n, seed + 2);
  p.Q = C.transpose() * C;
  p.R = Matrix::Identity(m, m);
  return p;
}

TEST(BlasThreads, CountComesBackAfterConcurrentSolves) {
  const int before = openblas_get_num_threads();
  openblas_set_num_threads(2);  // a count other than one, whatever the machine has
  std::vector<std::thread> threads;
  std::vector<int> ok(4, 0);
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([t, &ok] {
      const RiccatiProblem p = stable_problem(60, 3, 900 + std::uint64_t(t));
      for (int k = 0; k < 10; ++k) ok[t] += solve_care(p).ok() ? 1 : 0;
    });
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(openblas_get_num_threads(), 2);
  for (int t = 0; t < 4; ++t) EXPECT_EQ(ok[t], 10) << "thread " << t;
  openblas_set_num_threads(before);
}

}  // namespace
}  // namespace kestrel::solvers
