// The one worker pool: independent pieces of work spread over threads, the calling thread
// being one of them, and the first exception any worker throws rethrown on the caller's thread
// once all have stopped (an exception escaping a std::thread would terminate the program).
#pragma once

#include <cstdint>
#include <functional>

namespace kestrel {

// Threads for `items` independent pieces: `requested` (0 = every hardware thread), at least 1
// and at most `items`. Throws InvalidInput for requested < 0.
int worker_count(int requested, std::int64_t items);

// Runs worker() on `workers` threads (workers >= 1) and waits for all of them. A worker that
// shares a queue with the others should stop taking from it once one has failed (see
// parallel_for); the others are not interrupted.
void run_workers(int workers, const std::function<void()>& worker);

// Calls body(i) for every i in [0, count), on worker_count(threads, count) threads, in no
// particular order. After the first exception no new index is handed out; the exception is
// rethrown once the running calls have returned.
void parallel_for(std::int64_t count, int threads, const std::function<void(std::int64_t)>& body);

}  // namespace kestrel
