// The MPI protocol, two tags on MPI_COMM_WORLD:
//   kTagRows (rank r -> 0): the rows of r's last chunk (none on the first message), which is also
//     r's request for more work. Encoding: per row, int64 index, int64 length, the bytes.
//   kTagWork (0 -> r): the next chunk, int64 indices; an empty chunk tells r to stop.
// PMPI_ names throughout: see session.cpp. Only the main thread calls MPI (MPI_THREAD_FUNNELED);
// rank 0's compute thread does not.
#include "mpi_runner.hpp"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <iostream>
#include <memory>
#include <thread>

namespace kestrel::campaign::detail {

namespace {

constexpr int kTagRows = 1;
constexpr int kTagWork = 2;
// Rank 0 polls for messages instead of blocking in MPI_Recv, which spins a core in Open MPI and
// would take it from rank 0's compute thread. The pause doubles while nothing arrives, from 50 us
// to 2 ms: a request waits at most about 2 ms, and an idle poller wakes 500 times a second (a
// fixed 200 us poll cost 8 percent more CPU per run at -np 2, measured: docs/scale-out.md).
constexpr auto kShortestPause = std::chrono::microseconds(50);
constexpr auto kLongestPause = std::chrono::microseconds(2000);

void append(std::string& buffer, std::int64_t index, const std::string& row) {
  const auto length = static_cast<std::int64_t>(row.size());
  buffer.append(reinterpret_cast<const char*>(&index), sizeof index);
  buffer.append(reinterpret_cast<const char*>(&length), sizeof length);
  buffer += row;
}

template <typename Deliver>
void decode(const std::vector<char>& buffer, Deliver&& deliver) {
  std::size_t at = 0;
  while (at + 2 * sizeof(std::int64_t) <= buffer.size()) {
    std::int64_t index = 0, length = 0;
    std::memcpy(&index, buffer.data() + at, sizeof index);
    std::memcpy(&length, buffer.data() + at + sizeof index, sizeof length);
    at += 2 * sizeof(std::int64_t);
    deliver(index, std::string(buffer.data() + at, static_cast<std::size_t>(length)));
    at += static_cast<std::size_t>(length);
  }
}

[[noreturn]] void abort_job(const RunnerOptions& options, int rank, const std::string& what) {
  std::cerr << options.label << ": rank " << rank << ": " << what
            << " (the campaign stops; the journal keeps its rows: rerun with --resume)\n"
            << std::flush;
  PMPI_Abort(MPI_COMM_WORLD, 1);
  std::abort();
}

// Answers every worker's first request with "stop": rank 0 could not start the campaign (a
// journal of another campaign, an unwritable directory), and the workers then end normally.
void release_workers(Session& session) {
  std::vector<char> buffer;
  for (int worker = 1; worker < session.size(); ++worker) {
    MPI_Status status;
    PMPI_Probe(MPI_ANY_SOURCE, kTagRows, MPI_COMM_WORLD, &status);
    int count = 0;
    PMPI_Get_count(&status, MPI_BYTE, &count);
    buffer.resize(static_cast<std::size_t>(count));
    PMPI_Recv(buffer.data(), count, MPI_BYTE, status.MPI_SOURCE, kTagRows, MPI_COMM_WORLD,
              MPI_STATUS_IGNORE);
    PMPI_Send(nullptr, 0, MPI_INT64_T, status.MPI_SOURCE, kTagWork, MPI_COMM_WORLD);
  }
}

// The journal's rows and a dispatcher over the rest; errors before any work is handed out stop
// the workers cleanly and reach the command as on one process.
std::unique_ptr<Dispatcher> start(Session& session, const Task& task,
                                  const RunnerOptions& options) {
  try {
    std::vector<std::string> rows;
    if (options.resume && std::filesystem::exists(options.journal))
      rows = read_journal(options.journal, task);
    return std::make_unique<Dispatcher>(task, options, std::move(rows));
  } catch (...) {
    release_workers(session);
    throw;
  }
}

Outcome root(Session& session, const Task& task, const RunnerOptions& options) {
  const std::unique_ptr<Dispatcher> started = start(session, task, options);
  Dispatcher& dispatcher = *started;
  std::exception_ptr local_error;
  std::thread local([&] {
    try {
      run_threads(task, dispatcher, 1);
    } catch (...) {
      local_error = std::current_exception();
    }
  });
  try {
    int active = session.size() - 1;
    std::vector<char> buffer;
    auto pause = kShortestPause;
    while (active > 0) {
      int flag = 0;
      MPI_Status status;
      PMPI_Iprobe(MPI_ANY_SOURCE, kTagRows, MPI_COMM_WORLD, &flag, &status);
      if (!flag) {
        std::this_thread::sleep_for(pause);
        pause = std::min(2 * pause, kLongestPause);
        continue;
      }
      pause = kShortestPause;
      int count = 0;
      PMPI_Get_count(&status, MPI_BYTE, &count);
      buffer.resize(static_cast<std::size_t>(count));
      PMPI_Recv(buffer.data(), count, MPI_BYTE, status.MPI_SOURCE, kTagRows, MPI_COMM_WORLD,
                MPI_STATUS_IGNORE);
      decode(buffer, [&](std::int64_t index, std::string row) {
        dispatcher.deliver(index, std::move(row));
      });
      const std::vector<std::int64_t> chunk =
          dispatcher.take(dispatcher.chunk_size(session.size()));
      PMPI_Send(chunk.data(), static_cast<int>(chunk.size()), MPI_INT64_T, status.MPI_SOURCE,
                kTagWork, MPI_COMM_WORLD);
      if (chunk.empty()) --active;
    }
  } catch (const std::exception& error) {
    abort_job(options, 0, error.what());
  }
  local.join();
  if (local_error) {
    try {
      std::rethrow_exception(local_error);
    } catch (const std::exception& error) {
      abort_job(options, 0, error.what());
    }
  }
  return dispatcher.finish(session.size(), 1);
}

Outcome worker(Session& session, const Task& task, const RunnerOptions& options) {
  Outcome outcome;
  outcome.root = false;
  outcome.ranks = session.size();
  std::string rows;  // empty: the first request
  std::vector<std::int64_t> chunk;
  try {
    for (;;) {
      PMPI_Send(rows.data(), static_cast<int>(rows.size()), MPI_BYTE, 0, kTagRows, MPI_COMM_WORLD);
      MPI_Status status;
      PMPI_Probe(0, kTagWork, MPI_COMM_WORLD, &status);
      int count = 0;
      PMPI_Get_count(&status, MPI_INT64_T, &count);
      chunk.resize(static_cast<std::size_t>(count));
      PMPI_Recv(chunk.data(), count, MPI_INT64_T, 0, kTagWork, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      if (chunk.empty()) break;
      rows.clear();
      for (std::int64_t index : chunk) {
        append(rows, index, run_one(task, index));
        ++outcome.computed;
      }
    }
  } catch (const std::exception& error) {
    abort_job(options, session.rank(), error.what());
  }
  return outcome;
}

}  // namespace

Outcome run_mpi(Session& session, const Task& task, const RunnerOptions& options) {
  return session.root() ? root(session, task, options) : worker(session, task, options);
}

}  // namespace kestrel::campaign::detail
