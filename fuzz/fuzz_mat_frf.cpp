// Any byte string saved as a .mat file must either read to an FRF (increasing frequencies,
// finite values) or raise InvalidInput, within scripts/fuzz.sh's memory limit: the declared
// sizes are checked against the bytes present before matio allocates.
#include <cmath>

#include "fuzz_support.hpp"
#include "kestrel/weights/frf_readers.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = kestrel::fuzz::scratch_file(data, size, ".mat");
  try {
    const auto frf = kestrel::weights::read_frf_mat(path);
    for (kestrel::Index k = 0; k < frf.num_frequencies(); ++k) {
      if (!(frf.frequencies()(k) >= 0.0) || !frf.at(k).allFinite()) __builtin_trap();
      if (k > 0 && !(frf.frequencies()(k) > frf.frequencies()(k - 1))) __builtin_trap();
    }
  } catch (const kestrel::InvalidInput&) {
  }
  return 0;
}
