// The campaign across MPI ranks (built with KESTREL_WITH_MPI only).
#pragma once

#include "dispatcher.hpp"

namespace kestrel::campaign::detail {

// The threaded loop of one process: take(1), run, deliver, until no work is left.
void run_threads(const Task& task, Dispatcher& dispatcher, int threads);

#ifdef KESTREL_WITH_MPI
// Rank 0 hands out chunks of indices on request and computes on a thread of its own; every other
// rank asks for a chunk, runs it and sends the rows back with its next request.
Outcome run_mpi(Session& session, const Task& task, const RunnerOptions& options);
#endif

}  // namespace kestrel::campaign::detail
