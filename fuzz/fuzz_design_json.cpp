// Any byte string must either read as a design.json (and write back to one that reads the
// same) or raise InvalidInput.
#include <string_view>

#include "kestrel/dualstage/design_io.hpp"
#include "kestrel/io/model_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto design = kestrel::dualstage::design_from_json(kestrel::io::parse_json(text));
    const auto again =
        kestrel::dualstage::design_from_json(kestrel::dualstage::design_to_json(design));
    if (again.K != design.K || again.gamma != design.gamma) __builtin_trap();
  } catch (const kestrel::InvalidInput&) {
  }
  return 0;
}
