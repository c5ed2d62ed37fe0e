// The dense Riccati problem file of `kestrel care` / `kestrel dare` (docs/formats.md, "Riccati
// problems and results"): the one reader, used by the CLI and by its fuzz target.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "kestrel/solvers/riccati.hpp"

namespace kestrel::io {

// {"A", "B", "Q", "R"} with optional "S", "E"; or {"A", "G", "Q"}. Unknown fields are errors
// (a misspelt "s" would otherwise silently drop the cross term). Throws InvalidInput starting
// with `path`.
solvers::RiccatiProblem riccati_problem_from_json(const nlohmann::json& document,
                                                  const std::string& path);
// Reads, parses and converts the file; every message starts with the path.
solvers::RiccatiProblem read_riccati_problem(const std::string& path);

}  // namespace kestrel::io
