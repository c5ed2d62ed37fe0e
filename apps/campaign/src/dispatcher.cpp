#include "dispatcher.hpp"

#include <algorithm>
#include <cmath>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include "kestrel/io/atomic_file.hpp"

namespace kestrel::campaign::detail {

namespace {

std::string format_seconds(double s) {
  std::ostringstream out;
  out.precision(s < 10 ? 2 : 0);
  out << std::fixed << s << " s";
  return out.str();
}

}  // namespace

std::string run_one(const Task& task, std::int64_t index) {
  std::string row;
  try {
    row = task.run(index);
    if (row.empty() || row.find('\n') != std::string::npos)
      throw std::logic_error("the run's row is empty or spans lines");
  } catch (const std::exception& error) {
    row = task.error_row(index, error.what());
  } catch (...) {
    row = task.error_row(index, "unknown exception");
  }
  return row;
}

Dispatcher::Dispatcher(const Task& task, const RunnerOptions& options,
                       std::vector<std::string> rows)
    : options_(options), runs_(task.runs), rows_(std::move(rows)) {
  rows_.resize(static_cast<std::size_t>(runs_));
  std::ostringstream kept;
  kept << journal_header(task) << '\n';
  for (std::int64_t i = 0; i < runs_; ++i) {
    const std::string& row = rows_[static_cast<std::size_t>(i)];
    if (row.empty())
      pending_.push_back(i);
    else {
      ++resumed_;
      kept << i << '\t' << row << '\n';
    }
  }
  // A resumed journal is rewritten whole first (dropping a torn last line), then appended to.
  std::filesystem::create_directories(std::filesystem::absolute(options.journal).parent_path());
  io::write_file_atomically(options.journal, kept.str());
  journal_.open(options.journal, std::ios::binary | std::ios::app);
  if (!journal_)
    throw std::runtime_error(options.journal.string() + ": cannot open the journal to append");
  start_ = last_report_ = std::chrono::steady_clock::now();
}

std::vector<std::int64_t> Dispatcher::take(std::int64_t most) {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::int64_t> chunk;
  std::size_t end = std::min(pending_.size(), next_ + static_cast<std::size_t>(most));
  if (options_.stop_after > 0) end = std::min(end, static_cast<std::size_t>(options_.stop_after));
  if (cancelled_) end = next_;
  for (; next_ < end; ++next_) chunk.push_back(pending_[next_]);
  return chunk;
}

std::int64_t Dispatcher::chunk_size(int ranks) {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto left = static_cast<std::int64_t>(pending_.size() - next_);
  return std::clamp<std::int64_t>(left / (4 * std::max(1, ranks)), 1, 16);
}

void Dispatcher::cancel() {
  const std::lock_guard<std::mutex> lock(mutex_);
  cancelled_ = true;
}

void Dispatcher::deliver(std::int64_t index, std::string row) {
  const std::lock_guard<std::mutex> lock(mutex_);
  journal_ << index << '\t' << row << '\n';
  journal_.flush();
  if (!journal_) throw std::runtime_error(options_.journal.string() + ": write failed");
  rows_[static_cast<std::size_t>(index)] = std::move(row);
  ++computed_;
  report(false);
}

void Dispatcher::report(bool last) {
  if (!options_.progress) return;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_report_).count();
  const std::int64_t done = resumed_ + computed_;
  if (!last && since < options_.progress_interval_s && done != runs_) return;
  last_report_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed > 0 ? static_cast<double>(computed_) / elapsed : 0.0;
  std::ostringstream line;
  line << options_.label << ": " << done << "/" << runs_ << " runs";
  if (resumed_ > 0) line << " (" << resumed_ << " resumed)";
  line.precision(3);
  line << ", " << rate << " runs/s";
  const std::int64_t left = runs_ - done;
  if (left > 0 && rate > 0)
    line << ", " << format_seconds(static_cast<double>(left) / rate) << " left";
  else
    line << ", " << format_seconds(elapsed) << " elapsed";
  *options_.progress << line.str() << '\n' << std::flush;
}

Outcome Dispatcher::finish(int ranks, int threads) {
  const std::lock_guard<std::mutex> lock(mutex_);
  journal_.close();
  if (resumed_ + computed_ != runs_) report(true);  // stopped early: say where
  Outcome outcome;
  outcome.root = true;
  outcome.resumed = resumed_;
  outcome.computed = computed_;
  outcome.complete = resumed_ + computed_ == runs_;
  outcome.ranks = ranks;
  outcome.threads = threads;
  outcome.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  outcome.rows = std::move(rows_);
  return outcome;
}

}  // namespace kestrel::campaign::detail
