#include "weights_plot.hpp"

#include <unistd.h>

#include <cstdlib>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "kestrel/io/atomic_file.hpp"

namespace kestrel::cli {

namespace {

namespace fs = std::filesystem;

void write_curve(const fs::path& path, const std::vector<double>& x, const std::vector<double>& y) {
  std::ostringstream out;
  out << std::setprecision(17);
  for (std::size_t k = 0; k < x.size(); ++k) out << x[k] << " " << y[k] << "\n";
  io::write_file_atomically(path, out.str());
}

std::string shell_quoted(const fs::path& path) {
  std::string text = path.string();
  text.insert(text.begin(), '\'');  // (not "'" + ...: GCC 12 warns falsely, -Wrestrict)
  text.push_back('\'');
  return text;
}

// Removes the scratch folder however the rendering ends.
struct ScratchDir {
  fs::path path;
  ~ScratchDir() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
};

}  // namespace

std::string w1_plot_script(const weights::W1PlotData& data, const weights::W1FitResult& fit,
                           const fs::path& dir, const fs::path& svg) {
  std::ostringstream s;
  s << std::setprecision(4);
  s << "set terminal svg size 900,520 dynamic noenhanced font 'Arial,12'\n"
    << "set output " << shell_quoted(svg) << "\n"
    << "set grid\nset key top right\nset logscale x\n"
    << "set xlabel 'frequency [Hz]'\nset ylabel 'magnitude [dB]'\n"
    << "set title 'W1 of order " << fit.order << ": max excess " << fit.max_excess_db
    << " dB, min margin " << fit.min_margin_db << " dB"
    << (fit.certified ? " (certified between grid points)" : " (NOT certified)") << "'\n"
    << "set label 1 sprintf('tightest point %.4g Hz', " << std::setprecision(10) << data.tightest_hz
    << ") at " << data.tightest_hz << ", " << data.tightest_db << " offset 1,-1 tc 'red'\n"
    << "plot " << shell_quoted(dir / "radius.dat")
    << " using 1:2 with lines lw 1 lc 'black' title 'r (radius at the grid points)', "
    << shell_quoted(dir / "envelope.dat")
    << " using 1:2 with lines lw 1 dt 2 lc 'dark-green' title 'step envelope max(r_k, r_k+1)', "
    << shell_quoted(dir / "weight.dat") << " using 1:2 with lines lw 2 lc 'blue' title '|W1|', "
    << shell_quoted(dir / "tightest.dat")
    << " using 1:2 with points pt 6 ps 1.5 lc 'red' title 'tightest point'\n";
  return s.str();
}

void write_w1_plot(const fs::path& out, const weights::W1PlotData& data,
                   const weights::W1FitResult& fit, const std::string& gnuplot) {
  const fs::path target = fs::absolute(out);
  std::string scratch_name = target.filename().string();
  scratch_name.insert(scratch_name.begin(), '.');
  scratch_name += ".plot-" + std::to_string(::getpid());
  ScratchDir scratch{target.parent_path() / scratch_name};
  fs::remove_all(scratch.path);
  std::error_code error;
  fs::create_directory(scratch.path, error);  // not its parents: a missing folder fails
  if (error)
    throw std::runtime_error(out.string() + ": cannot create the plot's scratch folder " +
                             scratch.path.string() + ": " + error.message());
  write_curve(scratch.path / "radius.dat", data.radius.freq_hz, data.radius.magnitude_db);
  write_curve(scratch.path / "envelope.dat", data.envelope.freq_hz, data.envelope.magnitude_db);
  write_curve(scratch.path / "weight.dat", data.weight.freq_hz, data.weight.magnitude_db);
  write_curve(scratch.path / "tightest.dat", {data.tightest_hz}, {data.tightest_db});
  const fs::path script = scratch.path / "w1.gp", svg = scratch.path / "w1.svg",
                 log = scratch.path / "gnuplot.log";
  io::write_file_atomically(script, w1_plot_script(data, fit, scratch.path, svg));
  const std::string command = shell_quoted(fs::path(gnuplot)) + " " + shell_quoted(script) +
                              " >/dev/null 2> " + shell_quoted(log);
  if (std::system(command.c_str()) != 0 || !fs::exists(svg)) {
    std::string text = fs::exists(log) ? io::read_file(log) : "";
    for (char& c : text)
      if (c == '\n') c = ' ';
    throw std::runtime_error(out.string() +
                             ": gnuplot failed on the W1 plot: " + text.substr(0, 300));
  }
  const std::string text = io::read_file(svg);
  if (text.find("</svg>") == std::string::npos)
    throw std::runtime_error(out.string() + ": gnuplot wrote an incomplete SVG");
  io::write_file_atomically(out, text);
}

}  // namespace kestrel::cli
