#include "kestrel/base/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "kestrel/base/invalid_input.hpp"

namespace kestrel {

int worker_count(int requested, std::int64_t items) {
  if (requested < 0)
    throw_invalid("threads", "expected >= 0 (0 = all cores), got " + std::to_string(requested));
  const int hardware = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const std::int64_t wanted = requested > 0 ? requested : hardware;
  return static_cast<int>(std::clamp<std::int64_t>(std::min(wanted, items), 1, wanted));
}

void run_workers(int workers, const std::function<void()>& worker) {
  if (workers < 1) throw_invalid("workers", "expected >= 1, got " + std::to_string(workers));
  std::exception_ptr first_error;
  std::mutex error_mutex;
  auto guarded = [&] {
    try {
      worker();
    } catch (...) {
      const std::lock_guard<std::mutex> lock(error_mutex);
      if (!first_error) first_error = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(workers - 1));
  for (int t = 1; t < workers; ++t) pool.emplace_back(guarded);
  guarded();  // the calling thread is one of the pool
  for (std::thread& thread : pool) thread.join();
  if (first_error) std::rethrow_exception(first_error);
}

void parallel_for(std::int64_t count, int threads, const std::function<void(std::int64_t)>& body) {
  if (count <= 0) return;
  std::atomic<std::int64_t> next{0};
  std::atomic<bool> failed{false};
  run_workers(worker_count(threads, count), [&] {
    for (std::int64_t i = next++; i < count && !failed; i = next++) {
      try {
        body(i);
      } catch (...) {
        failed = true;
        throw;
      }
    }
  });
}

}  // namespace kestrel
