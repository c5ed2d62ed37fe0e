// Model files: the Kestrel state-space JSON (docs/formats.md) and COMPleib plants.
//
//   {"A": [[...]], "B": [[...]], "C": [[...]], "D": [[...]], "Ts": 0,
//    "n": 2, "m": 1, "p": 1, "inputs": ["u"], "outputs": ["y"], "ncon": 1, "nmeas": 1}
//
// Matrices are row-major nested arrays; "[]" is an empty matrix whose shape follows
// from n, m, p. Numbers are written in shortest round-trip form.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "kestrel/lti/state_space.hpp"

namespace kestrel::io {

// Generalized-plant partition as MATLAB's hinfsyn counts it: the last ncon inputs
// are controls, the last nmeas outputs are measurements.
struct PlantPartition {
  Index ncon = 0;
  Index nmeas = 0;
};

struct ModelFile {
  lti::StateSpace model;
  std::optional<PlantPartition> partition;  // set for generalized plants
  std::string format;                       // "kestrel", "compleib" or "mat"
  std::string name;                         // "name" field when present
};

// Reads a row-major nested-array matrix. rows/cols < 0 mean "take from the data"; an
// empty array takes both from them (0 where unknown). Throws InvalidInput naming the
// field, the row/column and what was expected.
Matrix matrix_from_json(const nlohmann::json& value, std::string_view field, Index rows = -1,
                        Index cols = -1);
nlohmann::json matrix_to_json(const Matrix& M);

// Parses either format (COMPleib is recognised by its "nx" and "B1" fields).
ModelFile model_from_json(const nlohmann::json& document);
// Reads and parses a model file, chosen by extension: ".mat" (any case) is a MATLAB file
// (io/model_mat.hpp), anything else JSON of either format. Every error message starts with
// the path.
ModelFile read_model(const std::filesystem::path& path);
// Parses JSON text; a syntax error names the line and column.
nlohmann::json parse_json(std::string_view text);

nlohmann::json model_to_json(const lti::StateSpace& model,
                             const std::optional<PlantPartition>& partition = std::nullopt);
// Writes atomically (temporary file + rename).
void write_model(const std::filesystem::path& path, const lti::StateSpace& model,
                 const std::optional<PlantPartition>& partition = std::nullopt);

}  // namespace kestrel::io
