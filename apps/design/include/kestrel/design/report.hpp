// The report of `kestrel design`: DIR/report.html, self-contained (inline SVG), rendered from
// summary.json alone; the plots are drawn by gnuplot (SVG terminal).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace kestrel::design {

// "" when gnuplot is not on PATH.
std::string find_gnuplot();

// Renders every plot with gnuplot (scratch files under dir/report/) and writes
// dir/report.html atomically. Throws std::runtime_error when gnuplot fails.
void write_design_report(const nlohmann::json& summary, const std::filesystem::path& dir,
                         const std::string& gnuplot);

}  // namespace kestrel::design
