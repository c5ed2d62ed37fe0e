// Any byte string must either read as a dual-stage design configuration in the format
// KESTREL_FUZZ_FORMAT (json, yaml or toml) or raise InvalidInput; aliases, duplicate keys and
// non-finite numbers are refused by the document reader.
#include <string_view>

#include "fuzz_support.hpp"
#include "kestrel/dualstage/config.hpp"
#include "kestrel/io/structured_document.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json document =
        kestrel::io::parse_document(text, kestrel::io::DocumentFormat::KESTREL_FUZZ_FORMAT);
    const auto config =
        kestrel::dualstage::config_from_json(document, std::filesystem::temp_directory_path());
    kestrel::dualstage::validate(config);
  } catch (const kestrel::InvalidInput&) {
  }
  return 0;
}
