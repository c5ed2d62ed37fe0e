#include <iostream>

#include "dispatcher.hpp"
#include "kestrel/base/parallel.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "mpi_runner.hpp"  // NOLINT: empty without MPI

namespace kestrel::campaign {

namespace detail {

void run_threads(const Task& task, Dispatcher& dispatcher, int threads) {
  run_workers(threads, [&] {
    try {
      for (;;) {
        const std::vector<std::int64_t> chunk = dispatcher.take(1);
        if (chunk.empty()) return;
        dispatcher.deliver(chunk.front(), run_one(task, chunk.front()));
      }
    } catch (...) {  // the journal could not be written: stop everyone, report once
      dispatcher.cancel();
      throw;
    }
  });
}

}  // namespace detail

Outcome run_campaign(Session& session, const Task& task, const RunnerOptions& options) {
  if (task.runs < 1)
    throw InvalidInput("--runs: expected at least 1, got " + std::to_string(task.runs));
  if (options.threads < 0)
    throw InvalidInput("--threads: expected >= 0 (0 = all cores), got " +
                       std::to_string(options.threads));
  if (options.stop_after < 0)
    throw InvalidInput("--stop-after: expected >= 0, got " + std::to_string(options.stop_after));
  if (session.size() > 1 && options.threads > 1)
    throw InvalidInput("--threads: expected 0 or 1 under mpirun with " +
                       std::to_string(session.size()) + " ranks (one run per rank), got " +
                       std::to_string(options.threads));
#ifdef KESTREL_WITH_MPI
  if (session.size() > 1) return detail::run_mpi(session, task, options);
#endif

  std::vector<std::string> rows;
  if (options.resume && std::filesystem::exists(options.journal))
    rows = read_journal(options.journal, task);
  detail::Dispatcher dispatcher(task, options, std::move(rows));
  const int threads = worker_count(options.threads, dispatcher.pending());
  detail::run_threads(task, dispatcher, threads);
  return dispatcher.finish(1, threads);
}

}  // namespace kestrel::campaign
