// Configuration documents in JSON, YAML or TOML, read into one JSON tree so that every consumer
// validates a single representation. The format follows the file extension (.json, .yaml/.yml,
// .toml). Errors are InvalidInput naming the path and, where the parser knows it, line and
// column.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string_view>

namespace kestrel::io {

enum class DocumentFormat { json, yaml, toml };

// From the extension; throws InvalidInput for any other.
DocumentFormat document_format(const std::filesystem::path& path);

// YAML: mappings with scalar keys (duplicates rejected), sequences, and plain scalars typed as
// null (~, null, empty), bool (true/false), integer, floating point (.inf/.nan rejected) or
// string; quoted scalars stay strings. TOML: tables, arrays, strings, integers, floats, booleans;
// dates and times are rejected.
nlohmann::json parse_document(std::string_view text, DocumentFormat format);
nlohmann::json read_document(const std::filesystem::path& path);

}  // namespace kestrel::io
