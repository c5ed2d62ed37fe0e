// What the file-based fuzz targets share: readers that take a path (matio opens files itself)
// get the input through one scratch file per process, overwritten on every call.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace kestrel::fuzz {

inline std::filesystem::path scratch_file(const std::uint8_t* data, std::size_t size,
                                          const std::string& extension) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                     ("kestrel_fuzz_" + std::to_string(::getpid()) + extension);
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

}  // namespace kestrel::fuzz
