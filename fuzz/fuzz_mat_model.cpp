// Any byte string saved as a .mat file must either read to a dense model (io::read_model picks
// the .mat reader by the extension) or raise InvalidInput, within scripts/fuzz.sh's memory limit.
#include "fuzz_support.hpp"
#include "kestrel/io/model_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = kestrel::fuzz::scratch_file(data, size, ".mat");
  try {
    const auto file = kestrel::io::read_model(path);
    if (file.model.A().rows() != file.model.A().cols()) __builtin_trap();
  } catch (const kestrel::InvalidInput&) {
  }
  return 0;
}
