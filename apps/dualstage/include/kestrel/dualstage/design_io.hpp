// design.json (docs/formats.md "Dual-stage design and simulation"): the weights, the augmented
// plant, the gain, P, gamma and the gamma log, the nominal plant, the control period and the
// adaptation set-up: everything the runtime controller, the simulation and the code generator
// need, so that they never redo the synthesis.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

#include "kestrel/dualstage/design.hpp"
#include "kestrel/dualstage/design_procedure.hpp"

namespace kestrel::dualstage {

inline constexpr const char* kDesignFormat = "kestrel-dualstage-design";
inline constexpr int kDesignFormatVersion = 1;

// summary (optional) is stored under "summary" for people; readers ignore it.
nlohmann::json design_to_json(const Design& design, const nlohmann::json& summary = nullptr);

// Validates everything a consumer relies on and throws InvalidInput naming the field: the
// format tag, W1 and W2 2 x 2 and continuous, the augmented plant equal to equation (21) of
// these weights (a K designed for other weights is rejected), K 2 x ne and P ne x ne symmetric,
// all finite, 0 < gamma_opt <= gamma, control_period > 0, plant and adaptation meaningful.
Design design_from_json(const nlohmann::json& document);

// Atomic write (the file appears whole or not at all).
void write_design(const std::filesystem::path& path, const Design& design,
                  const nlohmann::json& summary = nullptr);
// Every error message starts with the path.
Design read_design(const std::filesystem::path& path);

// The people-facing summary of a design run: gamma, rho, the weight fits and their
// certificates, bandwidths and peaks, poles, the robustness checks, the rho iterations.
nlohmann::json design_summary(const DesignReport& report);

// The closed-loop magnitudes of analyze_closed_loop as CSV: freq_hz, coarse, overall,
// sensitivity (plots of the report).
std::string closed_loop_csv(const ClosedLoopAnalysis& analysis);

// The files of `kestrel dualstage design` in dir (created): design.json (with summary),
// W1.json, W2.json, augmented.json, closed_loop.csv, summary.json; each atomic.
void write_design_directory(const std::filesystem::path& dir, const DesignReport& report,
                            const nlohmann::json& summary);

}  // namespace kestrel::dualstage
