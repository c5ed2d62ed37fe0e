// Rank 0's side of a campaign: the indices still to run, handed out in chunks, and the rows as
// they come back (journal, progress). Shared by the local threads and the MPI message loop.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <mutex>
#include <string>
#include <vector>

#include "kestrel/campaign/campaign.hpp"

namespace kestrel::campaign::detail {

class Dispatcher {
 public:
  // rows: the rows already written (resume), "" where a run is still to do.
  Dispatcher(const Task& task, const RunnerOptions& options, std::vector<std::string> rows);

  // Up to `most` indices to run next, in increasing order; empty when there is no more work.
  std::vector<std::int64_t> take(std::int64_t most);
  // A chunk size for a rank among `ranks`: a share of what is left, so that the last runs are
  // spread thinly (guided scheduling), between 1 and 16 indices.
  std::int64_t chunk_size(int ranks);
  // Records run index's row: journal line (flushed), progress. Safe from any thread.
  void deliver(std::int64_t index, std::string row);
  // Stops handing out work (an error elsewhere).
  void cancel();

  Outcome finish(int ranks, int threads);
  std::int64_t pending() const { return static_cast<std::int64_t>(pending_.size()); }

 private:
  void report(bool last);

  const RunnerOptions& options_;
  std::int64_t runs_;
  std::vector<std::string> rows_;
  std::vector<std::int64_t> pending_;
  std::size_t next_ = 0;
  std::int64_t resumed_ = 0, computed_ = 0;
  bool cancelled_ = false;
  std::ofstream journal_;
  std::mutex mutex_;
  std::chrono::steady_clock::time_point start_, last_report_;
};

// run(i) that never throws: a throwing run, or a row that is empty or spans lines, gives the
// task's error row.
std::string run_one(const Task& task, std::int64_t index);

// The journal's first line for a task.
std::string journal_header(const Task& task);

}  // namespace kestrel::campaign::detail
