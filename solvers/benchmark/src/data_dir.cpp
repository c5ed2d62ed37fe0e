#include "kestrel/benchmarks/data_dir.hpp"

#include <cstdlib>
#include <system_error>

namespace kestrel::benchmarks {

namespace {

bool is_folder(const std::filesystem::path& path) {
  std::error_code error;
  return !path.empty() && std::filesystem::is_directory(path, error);
}

// Folder of the running executable (Linux: /proc/self/exe), empty if unknown.
std::filesystem::path executable_dir() {
  std::error_code error;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", error);
  return error ? std::filesystem::path() : exe.parent_path();
}

}  // namespace

std::filesystem::path bundled_data_dir() {
  if (const char* env = std::getenv("KESTREL_DATA"); env != nullptr && *env != '\0') return env;
  if (const auto bin = executable_dir(); !bin.empty()) {
    const auto installed = bin.parent_path() / "share" / "kestrel" / "data";
    if (is_folder(installed)) return installed;
  }
#ifdef KESTREL_SOURCE_DATA_DIR
  if (is_folder(KESTREL_SOURCE_DATA_DIR)) return KESTREL_SOURCE_DATA_DIR;
#endif
  return {};
}

std::filesystem::path collection_dir(std::string_view collection,
                                     const std::filesystem::path& explicit_dir,
                                     const char* variable) {
  if (!explicit_dir.empty()) return explicit_dir;
  if (variable != nullptr) {
    if (const char* env = std::getenv(variable); env != nullptr && *env != '\0') return env;
  }
  const std::filesystem::path root = bundled_data_dir();
  return root.empty() ? root : root / collection;
}

}  // namespace kestrel::benchmarks
