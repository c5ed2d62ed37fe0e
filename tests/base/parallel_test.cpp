#include "kestrel/base/parallel.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "kestrel/base/invalid_input.hpp"

namespace kestrel {
namespace {

TEST(WorkerCount, ClampsToTheWorkAndToAtLeastOne) {
  EXPECT_EQ(worker_count(4, 100), 4);
  EXPECT_EQ(worker_count(4, 3), 3);
  EXPECT_EQ(worker_count(4, 0), 1);
  EXPECT_EQ(worker_count(1, 1000), 1);
  const int hardware = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  EXPECT_EQ(worker_count(0, 1 << 20), hardware);
  EXPECT_THROW(worker_count(-1, 10), InvalidInput);
}

TEST(ParallelFor, CallsEveryIndexExactlyOnceOnManyThreads) {
  constexpr std::int64_t count = 10007;
  std::vector<std::atomic<int>> calls(count);
  std::mutex ids_mutex;
  std::set<std::thread::id> ids;
  parallel_for(count, 4, [&](std::int64_t i) {
    ++calls[static_cast<std::size_t>(i)];
    const std::lock_guard<std::mutex> lock(ids_mutex);
    ids.insert(std::this_thread::get_id());
  });
  for (std::int64_t i = 0; i < count; ++i) ASSERT_EQ(calls[static_cast<std::size_t>(i)], 1) << i;
  EXPECT_GE(ids.size(), 1u);
  EXPECT_LE(ids.size(), 4u);
}

TEST(ParallelFor, NothingToDoCallsNothing) {
  int calls = 0;
  parallel_for(0, 4, [&](std::int64_t) { ++calls; });
  parallel_for(-3, 4, [&](std::int64_t) { ++calls; });
  EXPECT_EQ(calls, 0);
}

TEST(ParallelFor, RethrowsTheFirstErrorAndStopsHandingOutWork) {
  std::atomic<int> calls{0};
  try {
    parallel_for(100000, 3, [&](std::int64_t i) {
      ++calls;
      if (i == 10) throw std::runtime_error("item 10 failed");
    });
    FAIL() << "expected the worker's exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "item 10 failed");
  }
  // Every worker stops at its next index once one failed: far fewer than all were run.
  EXPECT_LT(calls.load(), 100000);
}

TEST(RunWorkers, RunsOnEachThreadTheCallerIncludedAndPropagatesAnException) {
  std::mutex ids_mutex;
  std::vector<std::thread::id> ids;
  run_workers(3, [&] {
    const std::lock_guard<std::mutex> lock(ids_mutex);
    ids.push_back(std::this_thread::get_id());
  });
  ASSERT_EQ(ids.size(), 3u);
  EXPECT_EQ(std::set<std::thread::id>(ids.begin(), ids.end()).size(), 3u);
  EXPECT_NE(std::find(ids.begin(), ids.end(), std::this_thread::get_id()), ids.end())
      << "the caller is one of the workers";
  EXPECT_THROW(run_workers(2, [] { throw InvalidInput("x: bad"); }), InvalidInput);
  EXPECT_THROW(run_workers(0, [] {}), InvalidInput);
}

}  // namespace
}  // namespace kestrel
