#include <exception>
#include <iostream>
#include <thread>

#include "dispatcher.hpp"
#include "kestrel/solvers/common.hpp"
#include "mpi_runner.hpp"  // NOLINT: empty without MPI

namespace kestrel::campaign {

namespace detail {

void run_threads(const Task& task, Dispatcher& dispatcher, int threads) {
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    try {
      for (;;) {
        const std::vector<std::int64_t> chunk = dispatcher.take(1);
        if (chunk.empty()) return;
        dispatcher.deliver(chunk.front(), run_one(task, chunk.front()));
      }
    } catch (...) {  // the journal could not be written: stop everyone, report once
      dispatcher.cancel();
      const std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();  // the calling thread is one of the pool
  for (std::thread& thread : pool) thread.join();
  if (error) std::rethrow_exception(error);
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
  const int hardware = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int threads =
      static_cast<int>(std::min<std::int64_t>(std::max<std::int64_t>(1, dispatcher.pending()),
                                              options.threads > 0 ? options.threads : hardware));
  detail::run_threads(task, dispatcher, threads);
  return dispatcher.finish(1, threads);
}

}  // namespace kestrel::campaign
