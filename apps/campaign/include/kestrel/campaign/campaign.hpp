// Campaigns: R independent runs, run(i) for i in [0, R), executed serially, on threads or across
// MPI ranks (docs/scale-out.md). The runner knows nothing of what a run computes: a run returns
// one row, a line of text that depends only on i, and rank 0 gets every row back in index order.
//
// Load balancing is dynamic: rank 0 hands out run indices in small chunks as ranks ask for work,
// so runs of different lengths do not leave ranks idle. Rank 0 appends each row to a journal as
// it arrives (flushed), so an interrupted campaign continues with `resume` from the rows written.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

namespace kestrel::campaign {

// The MPI environment: initialized when the process was started by mpirun (Open MPI) and Kestrel
// was built with KESTREL_WITH_MPI; otherwise one rank that runs its campaign on threads. One per
// process, constructed after the arguments are validated and destroyed at the end of the command.
// It also makes BLAS single-threaded: the runs are the parallelism.
class Session {
 public:
  Session();
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool root() const { return rank_ == 0; }
  bool mpi() const { return mpi_; }  // true under mpirun, even with one rank

 private:
  int rank_ = 0;
  int size_ = 1;
  bool mpi_ = false;
};

// True when this build can run campaigns across MPI ranks.
bool built_with_mpi();

struct Task {
  std::int64_t runs = 0;
  // One line naming the campaign (its options); a journal written for another header is refused.
  std::string header;
  // The row of run i: one line without '\n', the same bytes whichever rank or thread runs it.
  std::function<std::string(std::int64_t index)> run;
  // The row recorded for run i when run(i) threw; error is the exception's what().
  std::function<std::string(std::int64_t index, const std::string& error)> error_row;
  // Checks a row read back from the journal on --resume and throws on one that run() could
  // not have written (an edited or damaged journal); unset: rows are taken as they are.
  std::function<void(std::int64_t index, const std::string& row)> check_row;
};

struct RunnerOptions {
  int threads = 0;  // threaded path: worker threads, 0 = all cores; under MPI one run per rank
  std::filesystem::path journal;     // rank 0 appends "<index>\t<row>\n" here as runs finish
  bool resume = false;               // continue from the journal's rows instead of starting over
  std::int64_t stop_after = 0;       // stop handing out work after this many new rows (0: never)
  std::string label;                 // progress prefix, e.g. "kestrel dualstage montecarlo"
  std::ostream* progress = nullptr;  // rank 0's progress lines (runs done, rate, time left)
  double progress_interval_s = 2.0;  // at most one line per this many seconds (and the last)
};

struct Outcome {
  bool root = true;
  bool complete = false;          // every run has a row (false on other ranks, or stopped)
  std::vector<std::string> rows;  // rank 0: rows[i] is run i's row ("" for runs not done)
  std::int64_t resumed = 0;       // rows taken from the journal
  std::int64_t computed = 0;      // rows computed in this call
  int ranks = 1;
  int threads = 1;  // compute threads of the threaded path (1 per rank under MPI)
  double seconds = 0.0;
};

// Runs every run without a row. Throws InvalidInput for bad options or a journal of another
// campaign (all ranks check the options; rank 0 alone reads the journal, before any work). An
// error on a rank during the campaign is printed and aborts the MPI job: the journal keeps the
// rows written so far.
Outcome run_campaign(Session& session, const Task& task, const RunnerOptions& options);

// The journal's rows by index (the complete lines of the header's campaign; a last line cut off
// mid-write is dropped). Throws InvalidInput naming the file for another header or a bad line.
std::vector<std::string> read_journal(const std::filesystem::path& journal, const Task& task);

// "7,13" -> {7, 13}: the comma-separated run indices of `option` in [0, runs).
std::vector<std::int64_t> parse_indices(const std::string& text, const char* option,
                                        std::int64_t runs);

}  // namespace kestrel::campaign
