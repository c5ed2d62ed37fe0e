// Any byte string as a `kestrel connect` YAML configuration must either read to a ConnectSpec
// and interconnect, or raise InvalidInput (model files named in it resolve in the temporary
// folder, where they are normally absent: that too is InvalidInput).
#include <filesystem>
#include <string_view>

#include "kestrel/io/connect_config.hpp"
#include "kestrel/io/structured_document.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto document = kestrel::io::parse_document(text, kestrel::io::DocumentFormat::yaml);
    const auto config = kestrel::io::connect_config_from_json(
        document, std::filesystem::temp_directory_path() / "kestrel_fuzz_connect_absent");
    const auto result = kestrel::lti::connect(config.spec, config.options);
    if (result.states_after > result.states_before) __builtin_trap();
  } catch (const kestrel::InvalidInput&) {
  }
  return 0;
}
