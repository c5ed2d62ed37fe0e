#include "kestrel/design/stages.hpp"

#include <stdexcept>

namespace kestrel::design {

void StageRunner::run(int index, const std::string& name, const std::function<void()>& work) const {
  const std::string label = std::to_string(index) + "/" + std::to_string(total_);
  if (progress_ != nullptr) *progress_ << "[" << label << "] " << name << " ...\n";
  try {
    work();
  } catch (const std::exception& e) {
    throw std::runtime_error("stage " + label + " (" + name + ") failed: " + e.what());
  }
}

}  // namespace kestrel::design
