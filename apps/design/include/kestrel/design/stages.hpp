// The numbered stages of a design recipe: a progress line per stage, and any failure becomes
// one error naming the stage ("stage 3/6 (monte-carlo) failed: ...").
#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace kestrel::design {

class StageRunner {
 public:
  // progress: where "[i/N] name ..." lines go (nullptr: nowhere).
  StageRunner(int total, std::ostream* progress) : total_(total), progress_(progress) {}

  // Runs work(); rethrows any exception as std::runtime_error naming stage `index`.
  void run(int index, const std::string& name, const std::function<void()>& work) const;

  std::ostream* progress() const { return progress_; }

 private:
  int total_;
  std::ostream* progress_;
};

}  // namespace kestrel::design
