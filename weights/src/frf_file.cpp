#include <filesystem>
#include <string>
#include <vector>

#include "kestrel/weights/frf_readers.hpp"

namespace kestrel::weights {

std::vector<lti::FrequencyResponse> read_frf_file(const std::filesystem::path& path,
                                                  const FrfCsvOptions& csv) {
  const std::string extension = path.extension().string();
  if (extension == ".mat") return {read_frf_mat(path)};
  if (extension == ".uff" || extension == ".unv") {
    std::vector<lti::FrequencyResponse> all;
    for (auto& frf : read_uff58_frf(path)) all.push_back(std::move(frf.data));
    if (all.empty()) throw_invalid(path.string(), "no FRF (dataset 58, function type 4) in the file");
    return all;
  }
  return {read_frf_csv(path, csv)};
}

}  // namespace kestrel::weights
