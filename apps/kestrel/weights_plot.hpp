// `kestrel weights fit --plot w1.svg`: the Bode magnitude plot of a W1 fit drawn by gnuplot (the
// SVG terminal, as the `kestrel design` report), written atomically.
#pragma once

#include <filesystem>
#include <string>

#include "kestrel/weights/w1_fit.hpp"
#include "kestrel/weights/w1_plot_data.hpp"

namespace kestrel::cli {

// The gnuplot script for data whose curves lie in radius.dat, envelope.dat, weight.dat and
// tightest.dat under `dir`, drawing into `svg`.
std::string w1_plot_script(const weights::W1PlotData& data, const weights::W1FitResult& fit,
                           const std::filesystem::path& dir, const std::filesystem::path& svg);

// Renders the plot with `gnuplot` (its path, see find_gnuplot) in a scratch folder beside `out`
// (removed afterwards) and renames the SVG onto `out` only when gnuplot succeeded. Throws
// std::runtime_error naming the plot when gnuplot fails or writes no SVG.
void write_w1_plot(const std::filesystem::path& out, const weights::W1PlotData& data,
                   const weights::W1FitResult& fit, const std::string& gnuplot);

}  // namespace kestrel::cli
