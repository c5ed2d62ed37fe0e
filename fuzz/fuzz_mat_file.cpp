// Any byte string saved as a .mat file must either open, with every variable Kestrel's readers
// ask for read whole (or absent), or raise InvalidInput; never read past what the file holds nor
// allocate more than its declared sizes allow (the check before matio, kestrel/io/mat_file.hpp).
#include <matio.h>

#include "fuzz_support.hpp"
#include "kestrel/io/mat_file.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = kestrel::fuzz::scratch_file(data, size, ".mat");
  try {
    kestrel::io::MatReader file(path);
    for (const char* name : {"w", "f", "H", "coherence", "A", "B", "C", "D", "E"}) {
      try {
        const kestrel::io::MatVariable v = file.read(name);
        if (v && v->class_type != MAT_C_SPARSE && v->nbytes > 0 && v->data == nullptr)
          __builtin_trap();
      } catch (const kestrel::InvalidInput&) {
      }
    }
  } catch (const kestrel::InvalidInput&) {
  }
  return 0;
}
