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
// 2: the draws moved out of montecarlo.json into the rows file runs.jsonl.
inline constexpr int kMonteCarloFormatVersion = 2;

nlohmann::json parameter_vector_to_json(const ParameterVector& theta);
nlohmann::json metrics_to_json(const SimulationMetrics& metrics);
nlohmann::json truth_to_json(const TruthPlantSettings& truth);
nlohmann::json distribution_to_json(const Distribution& distribution);

nlohmann::json factors_to_json(const MonteCarloFactors& factors);
MonteCarloFactors factors_from_json(const nlohmann::json& json);
// The inverse of metrics_to_json (null, JSON's NaN, reads back as NaN).
SimulationMetrics metrics_from_json(const nlohmann::json& json);

// One draw as a row of runs.jsonl: index, seed, status ("ok", "failed": outside the limits,
// "error": the simulation threw), failure, parameters (the factors) and metrics (not for
// "error"). The truth plant is not stored: it is apply_factors(base, parameters).
nlohmann::json draw_to_json(const MonteCarloDraw& draw);
MonteCarloDraw draw_from_json(const nlohmann::json& row, const TruthPlantSettings& base);

// The options, the summary (failures, worst draw, percentiles) and every failed draw with its
// parameters, plant and reason; the draws themselves are the rows file's.
nlohmann::json monte_carlo_to_json(const MonteCarloSummary& summary,
                                   const MonteCarloOptions& options);
// The options that make a campaign (montecarlo.json's first fields; a resumed journal must match).
nlohmann::json monte_carlo_options_to_json(const MonteCarloOptions& options);

// The logged series (header row, one row per log step); empty input gives the header only.
std::string series_csv(const SimulationResult& result);

}  // namespace kestrel::dualstage
