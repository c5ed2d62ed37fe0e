// Any byte string saved as a sparse-model JSON file must either read to a sparse model or
// raise InvalidInput.
#include "fuzz_support.hpp"
#include "kestrel/io/sparse_model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = kestrel::fuzz::scratch_file(data, size, ".json");
  try {
    const auto model = kestrel::io::read_sparse_model(path);
    if (model.A().rows() != model.A().cols()) __builtin_trap();
  } catch (const kestrel::InvalidInput&) {
  }
  return 0;
}
