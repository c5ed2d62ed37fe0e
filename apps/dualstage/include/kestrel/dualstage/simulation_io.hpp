// Outputs of `kestrel dualstage simulate` and `montecarlo` (docs/formats.md "Dual-stage design
// and simulation"): metrics and summaries as JSON, time series as CSV. Angles in the metrics are
// in degrees (the paper quotes degrees), the time series in SI units (rad, m, V).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "kestrel/dualstage/monte_carlo.hpp"
#include "kestrel/dualstage/simulation.hpp"

namespace kestrel::dualstage {

inline constexpr const char* kMetricsFormat = "kestrel-dualstage-metrics";
inline constexpr const char* kMonteCarloFormat = "kestrel-dualstage-montecarlo";
inline constexpr int kSimulationFormatVersion = 1;

nlohmann::json parameter_vector_to_json(const ParameterVector& theta);
nlohmann::json metrics_to_json(const SimulationMetrics& metrics);
nlohmann::json truth_to_json(const TruthPlantSettings& truth);
nlohmann::json distribution_to_json(const Distribution& distribution);

// Summary, then every failed draw with its plant and reason, then all draws' metrics.
nlohmann::json monte_carlo_to_json(const MonteCarloSummary& summary,
                                   const MonteCarloOptions& options);

// The logged series (header row, one row per log step); empty input gives the header only.
std::string series_csv(const SimulationResult& result);

}  // namespace kestrel::dualstage
