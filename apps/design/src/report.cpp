#include "kestrel/design/report.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "kestrel/io/atomic_file.hpp"

namespace kestrel::design {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

double number(const json& value) {
  if (value.is_number()) return value.get<double>();
  if (value.is_string()) return std::strtod(value.get<std::string>().c_str(), nullptr);
  return std::numeric_limits<double>::quiet_NaN();
}

std::string format(const json& value, int digits = 4) {
  if (value.is_null()) return "-";
  if (value.is_string()) return value.get<std::string>();
  std::ostringstream out;
  out << std::setprecision(digits) << number(value);
  return out.str();
}

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else
      out += c;
  }
  return out;
}

// Columns of equal length as a whitespace-separated data file for gnuplot.
void write_columns(const fs::path& path, const std::vector<const json*>& columns) {
  std::ostringstream out;
  out << std::setprecision(17);
  const std::size_t rows = columns.front()->size();
  for (std::size_t k = 0; k < rows; ++k) {
    for (std::size_t j = 0; j < columns.size(); ++j)
      out << (j ? " " : "") << number((*columns[j])[k]);
    out << "\n";
  }
  io::write_file_atomically(path, out.str());
}

// Renders one gnuplot script to SVG and returns it ready to inline: no XML prolog, ids
// prefixed with the plot's name so that several SVGs can share the page.
std::string render(const std::string& gnuplot, const fs::path& scratch, const std::string& name,
                   const std::string& body) {
  // Paths relative to the scratch directory, where gnuplot runs: the scripts stay valid once
  // the run directory has moved into place (io::StagedDirectory).
  const fs::path script = scratch / (name + ".gp"), svg = scratch / (name + ".svg");
  io::write_file_atomically(
      script, "set terminal svg size 720,420 dynamic enhanced font 'Arial,12'\nset output '" +
                  name + ".svg'\nset grid\nset key outside right top\n" + body + "\n");
  const std::string command = "cd '" + scratch.string() + "' && '" +
                              fs::absolute(gnuplot).string() + "' '" + name + ".gp' 2> '" + name +
                              ".log'";
  if (std::system(command.c_str()) != 0 || !fs::exists(svg)) {
    std::string log = io::read_file(scratch / (name + ".log"));
    for (char& c : log)
      if (c == '\n') c = ' ';
    throw std::runtime_error("gnuplot failed on the " + name + " plot: " + log.substr(0, 300));
  }
  std::string text = io::read_file(svg);
  const std::size_t start = text.find("<svg");
  if (start == std::string::npos) throw std::runtime_error("gnuplot wrote no SVG for " + name);
  text = text.substr(start);
  for (const std::string from : {"gnuplot_", "gpPt"}) {
    std::string replaced;
    std::size_t at = 0;
    for (std::size_t hit; (hit = text.find(from, at)) != std::string::npos; at = hit + from.size())
      replaced += text.substr(at, hit - at) + name + "_" + from;
    text = replaced + text.substr(at);
  }
  return text;
}

struct Page {
  std::ostringstream html;
  std::string gnuplot;
  fs::path scratch;

  void figure(const std::string& name, const std::string& caption, const std::string& body) {
    html << "<figure id=\"plot-" << name << "\">\n"
         << render(gnuplot, scratch, name, body) << "\n<figcaption>" << escape(caption)
         << "</figcaption></figure>\n";
  }
};

// "inertia 0.8, lens_frequency 1.05, ...": a JSON object of factors as words that wrap (a raw
// JSON dump is one unbreakable token that makes the page scroll sideways).
std::string factor_list(const json& factors) {
  std::string out;
  if (!factors.is_object()) return format(factors);
  for (const auto& [name, value] : factors.items()) {
    if (!out.empty()) out += ", ";
    out += name + " " + format(value);
  }
  return out;
}

// Measured runs often coincide over most of the band: drawn thick to thin (run 1 widest), each
// stays visible as a rim around the ones drawn after it.
double run_line_width(std::size_t run, std::size_t runs) {
  return 1.0 + 1.5 * static_cast<double>(runs - 1 - run);
}

// A data file of the scratch directory, as the scripts name it (relative: see render).
std::string dat(const std::string& name) {
  std::string quoted = "'";
  quoted += name + ".dat";
  quoted += '\'';
  return quoted;
}

void frequency_plots(Page& page, const json& frequency, const json& design) {
  for (const char* stage : {"gimbal", "lens"}) {
    const json& data = frequency[stage];
    if (data.is_null()) continue;
    const std::string s = stage;
    std::vector<const json*> columns = {&data["freq_hz"], &data["nominal"], &data["radius"],
                                        &data["W1_over_rho"]};
    for (const json& run : data["runs"]) columns.push_back(&run);
    const bool has_target = data.contains("fit_target");
    if (has_target) columns.push_back(&data["fit_target"]);
    write_columns(page.scratch / ("frf_" + s + ".dat"), columns);
    std::ostringstream plot;
    plot << "set logscale xy\nset format y '10^{%T}'\nset xlabel 'frequency [Hz]'\n"
         << "set ylabel '|G| [rad/V]'\nplot ";
    for (std::size_t r = 0; r < data["runs"].size(); ++r)
      plot << dat("frf_" + s) << " using 1:" << 5 + r << " with lines lw "
           << run_line_width(r, data["runs"].size()) << " title 'run " << r + 1 << "', ";
    plot << dat("frf_" + s) << " using 1:2 with lines lw 3 lc 'black' title 'nominal'";
    page.figure("frf_" + s,
                "Measured FRFs (" + s + ") against the nominal model (runs drawn thick to thin, "
                "so that coinciding runs stay visible)",
                plot.str());

    std::ostringstream radius;
    radius << "set logscale xy\nset format y '10^{%T}'\nset xlabel 'frequency [Hz]'\n"
           << "set ylabel 'magnitude [v units]'\n";
    const json& weight = design["weights"][stage];
    // W1 is fitted and certified inside the band only: shaded, so that a weight below the
    // radius outside it does not read as a failed overbound.
    const bool has_band = weight.contains("fit_band_hz") && weight["fit_band_hz"].size() == 2;
    if (has_band)
      radius << "set object 1 rect from " << number(weight["fit_band_hz"][0]) << ", graph 0 to "
             << number(weight["fit_band_hz"][1])
             << ", graph 1 behind fillcolor rgb '#e8eef8' fillstyle solid 1.0 noborder\n";
    if (weight.contains("tightest_frequency_hz"))
      radius << "set arrow from " << number(weight["tightest_frequency_hz"]) << ", graph 0 to "
             << number(weight["tightest_frequency_hz"])
             << ", graph 1 nohead dt 2 lc 'red'\nset label 'tightest point' at "
             << number(weight["tightest_frequency_hz"])
             << ", graph 0.95 right tc 'red' offset -0.5,0\n";
    radius << "plot " << dat("frf_" + s) << " using 1:3 with lines lw 2 title '|Delta| radius', "
           << dat("frf_" + s) << " using 1:4 with lines lw 2 title '|W1| / rho'";
    if (has_target)
      radius << ", " << dat("frf_" + s) << " using 1:" << 5 + data["runs"].size()
             << " with lines lw 1 dt 2 title 'fit target (certified)'";
    page.figure("radius_" + s,
                "Additive uncertainty radius of the measured runs and the weight (" + s + ")" +
                    (has_band ? std::string("; shaded: the band W1 is fitted and certified on")
                              : std::string()),
                radius.str());
  }
}

void loop_plots(Page& page, const json& loop, const json& closed) {
  write_columns(page.scratch / "loop.dat", {&loop["freq_hz"], &loop["coarse"], &loop["overall"],
                                            &loop["sensitivity"], &loop["inverse_W2"]});
  page.figure("sensitivity", "1/|W2| against |S| = |e/yd| and |T| = |yT/yd|",
              "set logscale xy\nset format y '10^{%T}'\nset xlabel 'frequency [Hz]'\n"
              "set ylabel 'magnitude'\nplot " +
                  dat("loop") + " using 1:4 with lines lw 2 title '|S|', " + dat("loop") +
                  " using 1:3 with lines lw 2 title '|T|', " + dat("loop") +
                  " using 1:5 with lines lw 2 dt 2 title '1/|W2|'");
  std::ostringstream plot;
  const double coarse = number(closed["coarse_bandwidth_hz"]);
  const double overall = number(closed["overall_bandwidth_hz"]);
  plot << "set logscale x\nset xlabel 'frequency [Hz]'\nset ylabel 'magnitude [dB]'\n"
       << "set arrow from graph 0, first -3 to graph 1, first -3 nohead dt 3 lc 'black'\n"
       << "set label '-3 dB' at graph 0.02, first -2.2\n"
       << "set arrow from " << coarse << ", graph 0 to " << coarse
       << ", graph 1 nohead dt 2 lc 'blue'\n"
       << "set label sprintf('coarse %.1f Hz', " << coarse << ") at " << coarse
       << ", graph 0.1 tc 'blue' offset 0.5,0\n"
       << "set arrow from " << overall << ", graph 0 to " << overall
       << ", graph 1 nohead dt 2 lc 'red'\n"
       << "set label sprintf('overall %.1f Hz', " << overall << ") at " << overall
       << ", graph 0.2 tc 'red' offset 0.5,0\n"
       << "plot " << dat("loop")
       << " using 1:(20*log10($2)) with lines lw 2 lc 'blue' title '|theta/yd| (coarse)', "
       << dat("loop")
       << " using 1:(20*log10($3)) with lines lw 2 lc 'red' title '|yT/yd| (overall)'";
  page.figure("closed_loop", "Closed-loop magnitudes of both stages with the bandwidths",
              plot.str());
}

void time_plots(Page& page, const json& simulation) {
  for (const char* id : {"case1", "case2", "case3", "experiment"}) {
    const json& ah = simulation[id]["adaptive"]["time_series"];
    const json& lin = simulation[id]["conventional"]["time_series"];
    const std::string c = id;
    write_columns(page.scratch / ("track_" + c + "_ah.dat"), {&ah["t"], &ah["e_deg"]});
    write_columns(page.scratch / ("track_" + c + "_lin.dat"), {&lin["t"], &lin["e_deg"]});
    page.figure("tracking_" + c,
                "Tracking error e = yd - yT, " + c + ": AH vs conventional (measured sensors)",
                "set xlabel 't [s]'\nset ylabel 'e [deg]'\nplot " + dat("track_" + c + "_lin") +
                    " using 1:2 with lines lw 1 title 'conventional', " +
                    dat("track_" + c + "_ah") + " using 1:2 with lines lw 2 title 'AH'");
  }
  const json& case3 = simulation["case3"]["adaptive"];
  write_columns(page.scratch / "coulomb.dat",
                {&case3["time_series"]["t"], &case3["time_series"]["theta_y2"]});
  page.figure("coulomb", "Case 3: the Coulomb coefficient estimate theta_y2 against the truth",
              "set xlabel 't [s]'\nset ylabel 'theta_y2 [1/s^2]'\nplot " + dat("coulomb") +
                  " using 1:2 with lines lw 2 title 'estimate', " +
                  format(case3["coulomb_truth"], 17) + " with lines dt 2 lw 2 title 'truth'");
}

// A histogram of log10(max |e|): a diverged or failed draw can sit decades above the others.
void monte_carlo_plot(Page& page, const json& mc) {
  const json& draws = mc["draw_max_error_deg"];
  write_columns(page.scratch / "montecarlo.dat", {&draws});
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const json& value : draws)
    if (number(value) > 0.0) {
      lo = std::min(lo, std::log10(number(value)));
      hi = std::max(hi, std::log10(number(value)));
    }
  if (!(hi >= lo)) throw std::runtime_error("the Monte-Carlo draws have no positive max |e|");
  const double limit = std::log10(number(mc["limit_deg"]));
  lo = std::min(lo, limit);
  hi = std::max(hi, limit);
  const double width = hi > lo ? (hi - lo) / 20.0 : 0.05;
  std::ostringstream plot;
  plot << std::setprecision(17) << "width = " << width << "\nlo = " << lo
       << "\nbin(x) = lo + width * floor((x - lo) / width) + width / 2\n"
       << "set boxwidth width * 0.9\nset style fill solid 0.6\n"
       << "set xlabel 'log_{10} max |e| [deg]'\nset ylabel 'draws'\nset yrange [0:*]\n"
       // The range holds every bin and the limit with a bin to spare, so the limit line and
       // its label sit inside the axes, clear of the key.
       << "set xrange [" << lo - width << ":" << hi + 1.5 * width << "]\n"
       << "set arrow from " << limit << ", graph 0 to " << limit
       << ", graph 1 nohead dt 2 lc 'red'\nset label 'limit' at " << limit
       << ", graph 0.95 right tc 'red' offset -0.5,0\nplot " << dat("montecarlo")
       << " using (bin(log10($1))):(1.0) smooth frequency with boxes title 'draws'";
  page.figure("montecarlo",
              "Monte-Carlo: max |e| of " + format(mc["runs"]) + " random truth plants (" +
                  format(mc["case"]) + ", AH), " + format(mc["failures"]) + " failed",
              plot.str());
}

void tables(std::ostringstream& html, const json& summary) {
  html << "<h2>Kestrel against the paper</h2>\n<table><tr><th>quantity</th><th>paper</th>"
          "<th>Kestrel</th><th>unit</th></tr>\n";
  for (const json& row : summary["paper"])
    html << "<tr><td>" << escape(row["quantity"].get<std::string>()) << "</td><td>"
         << format(row["paper"]) << "</td><td>" << format(row["kestrel"]) << "</td><td>"
         << escape(row["unit"].get<std::string>()) << "</td></tr>\n";
  html << "</table>\n<p>Conventional: an H-inf state feedback designed separately on the "
          "uncompensated plant and run without compensation (docs/dualstage.md); H-lin is the AH "
          "gain with the nominal linear inversion, H-raw the AH gain alone. Errors with the "
          "configured measurement channel (sensors).</p>\n";
  const json& design = summary["design"];
  const json& verification = summary["controller"]["verification"];
  const json& mc = summary["monte_carlo"];
  html << "<h2>Design</h2>\n<table>\n"
       << "<tr><td>gamma_opt / gamma</td><td>" << format(design["gamma_opt"]) << " / "
       << format(design["gamma"]) << "</td></tr>\n"
       << "<tr><td>rho (gimbal, lens)</td><td>" << format(design["weights"]["gimbal"]["rho"])
       << ", " << format(design["weights"]["lens"]["rho"]) << "</td></tr>\n"
       << "<tr><td>peak |S|, peak |T|</td><td>" << format(design["closed_loop"]["peak_sensitivity"])
       << ", " << format(design["closed_loop"]["peak_complementary"]) << "</td></tr>\n"
       << "<tr><td>robustness</td><td>" << escape(format(design["robustness"]["message"]))
       << "</td></tr>\n"
       << "<tr><td>Monte-Carlo</td><td>" << format(mc["runs"]) << " draws, "
       << format(mc["failures"]) << " failed (limit " << format(mc["limit_deg"])
       << " deg); max |e| p50 " << format(mc["max_error_deg"]["p50"]) << ", p95 "
       << format(mc["max_error_deg"]["p95"]) << ", worst " << format(mc["max_error_deg"]["max"])
       << " deg</td></tr>\n"
       << "<tr><td>linear loop at the box corners</td><td>" << format(mc["corners"]["unstable"])
       << " of " << format(mc["corners"]["tested"]) << " unstable; worst max Re "
       << format(mc["corners"]["worst_max_real_pole"]) << " at "
       << escape(factor_list(mc["corners"]["worst_factors"])) << "</td></tr>\n"
       << "<tr><td>generated controller</td><td>" << escape(format(summary["controller"]["source"]))
       << ": " << escape(format(verification["status"]));
  if (verification.contains("steps"))
    html << ", " << format(verification["steps"]) << " golden steps ("
         << format(verification["golden_case"]) << "), " << format(verification["mismatches"])
         << " differ in any bit";
  if (verification.contains("reason"))
    html << " (" << escape(format(verification["reason"])) << ")";
  html << "</td></tr>\n</table>\n<h2>Time-domain cases (max / RMS |e| in deg; measured "
          "sensors, ideal sensing in brackets)</h2>\n<table><tr><th>case</th><th>AH</th>"
          "<th>H-lin</th><th>H-raw</th><th>conventional</th></tr>\n";
  for (const char* id : {"case1", "case2", "case3", "experiment"}) {
    const json& c = summary["simulation"][id];
    const json& ideal =
        summary.contains("simulation_ideal") ? summary["simulation_ideal"][id] : json::object();
    html << "<tr><td>" << id << "</td>";
    for (const char* controller : {"adaptive", "nominal_linear", "none", "conventional"}) {
      html << "<td>" << format(c[controller]["max_error_deg"]) << " / "
           << format(c[controller]["rms_error_deg"]);
      if (ideal.contains(controller))
        html << " (" << format(ideal[controller]["max_error_deg"]) << ")";
      html << "</td>";
    }
    html << "</tr>\n";
  }
  html << "</table>\n";
}

// The verdict, first thing on the page: a coloured banner, green when every check passed.
void banner(std::ostringstream& html, bool passed, const std::string& headline,
            const std::vector<std::string>& details) {
  html << "<div class=\"verdict " << (passed ? "pass" : "fail") << "\"><strong>"
       << escape(headline) << "</strong>";
  if (!details.empty()) {
    html << "<ul>";
    for (const std::string& line : details) html << "<li>" << escape(line) << "</li>";
    html << "</ul>";
  }
  html << "</div>\n";
}

void dualstage_banner(std::ostringstream& html, const json& summary) {
  std::vector<std::string> problems;
  const json& verification = summary["controller"]["verification"];
  if (verification["status"] != "passed")
    problems.push_back("generated controller: " + format(verification["status"]));
  const json& mc = summary["monte_carlo"];
  if (number(mc["failures"]) > 0)
    problems.push_back("Monte-Carlo: " + format(mc["failures"]) + " of " + format(mc["runs"]) +
                       " draws failed");
  if (number(mc["corners"]["unstable"]) > 0)
    problems.push_back("linear loop unstable at " + format(mc["corners"]["unstable"]) + " of " +
                       format(mc["corners"]["tested"]) + " parameter corners");
  banner(html, problems.empty(),
         problems.empty() ? "Verified: controller replayed bit for bit, every Monte-Carlo draw "
                            "and parameter corner within limits"
                          : "Not verified",
         problems);
}

void loop_banner(std::ostringstream& html, const json& summary) {
  std::vector<std::string> failed;
  for (const json& line : summary["verdict"]["failed"]) failed.push_back(line.get<std::string>());
  const bool certified = summary["verdict"]["certified"].get<bool>();
  const json& m = summary["margins"];
  std::string headline =
      certified ? "Certified on the measured data: robust stability peak " +
                      format(summary["robust_stability"]["peak"]) + " < 1, every measured run "
                      "stable with the implemented controller; bandwidth " +
                      format(summary["bandwidth_hz"]) + " Hz, worst disk margin " +
                      format(m["disk"]["gain_db"]) + " dB / " + format(m["disk"]["phase_deg"]) +
                      " deg"
                : "NOT certified";
  if (summary["verification"]["status"] == "skipped")
    failed.push_back("generated controller not compiled and replayed: " +
                     format(summary["verification"]["reason"]));
  banner(html, certified && failed.empty(), headline, failed);
}

void loop_tables(std::ostringstream& html, const json& summary) {
  const json& rs = summary["robust_stability"];
  const json& m = summary["margins"];
  const json& c = summary["controller"];
  const std::string channel = rs["form"] == "additive" ? "||W1 K S||" : "||W1 T||";
  html << "<h2>Design</h2>\n<table>\n"
       << "<tr><td>nominal</td><td>"
       << (summary["nominal"]["identified"].get<bool>() ? "identified from the runs, " : "given, ")
       << format(summary["nominal"]["states"]) << " states</td></tr>\n"
       << "<tr><td>W1 (" << escape(format(rs["form"])) << ")</td><td>order "
       << format(summary["uncertainty"]["order"]) << ", max excess "
       << format(summary["uncertainty"]["max_excess_db"]) << " dB, "
       << (summary["uncertainty"]["certified"].get<bool>() ? "certified" : "not certified")
       << " on the radius of the runs</td></tr>\n"
       << "<tr><td>gamma_opt / gamma</td><td>" << format(summary["synthesis"]["gamma_opt"])
       << " / " << format(summary["synthesis"]["gamma"]) << "</td></tr>\n"
       << "<tr><td>" << escape(channel) << " (nominal, implemented)</td><td>"
       << format(rs["peak"]) << " at " << format(rs["peak_hz"]) << " Hz</td></tr>\n"
       << "<tr><td>bandwidth, peak |S|</td><td>" << format(summary["bandwidth_hz"]) << " Hz, "
       << format(summary["peak_sensitivity"]) << " at " << format(summary["peak_sensitivity_hz"])
       << " Hz</td></tr>\n"
       << "<tr><td>margins, nominal sampled loop</td><td>GM " << format(m["nominal"]["gain_db"])
       << " dB, PM " << format(m["nominal"]["phase_deg"]) << " deg, disk "
       << format(m["nominal"]["disk"]["gain_db"]) << " dB / "
       << format(m["nominal"]["disk"]["phase_deg"]) << " deg</td></tr>\n"
       << "<tr><td>margins, worst over the runs</td><td>GM " << format(m["gain_db"]) << " dB, PM "
       << format(m["phase_deg"]) << " deg, disk " << format(m["disk"]["gain_db"]) << " dB / "
       << format(m["disk"]["phase_deg"]) << " deg</td></tr>\n"
       << "<tr><td>controller</td><td>" << format(c["states"]) << " states, Ts "
       << format(c["sample_time"]) << " s, " << format(c["computation_delay"])
       << " sample(s) of delay, " << escape(format(c["discretization"]))
       << "; sampled closed loop spectral radius " << format(c["discrete_radius"], 8)
       << "</td></tr>\n"
       << "<tr><td>generated controller</td><td>" << escape(format(c["source"])) << ": "
       << escape(format(summary["verification"]["status"]));
  if (summary["verification"].contains("steps"))
    html << ", " << format(summary["verification"]["steps"]) << " steps, "
         << format(summary["verification"]["mismatches"]) << " differ in any bit";
  html << "</td></tr>\n</table>\n<h2>Measured runs</h2>\n<table><tr><th>run</th><th>winding</th>"
          "<th>closed loop</th><th>GM [dB]</th><th>PM [deg]</th><th>disk [dB / deg]</th></tr>\n";
  for (const json& run : rs["runs"])
    html << "<tr><td>" << escape(format(run["name"])) << "</td><td>" << format(run["winding"])
         << "</td><td>" << (run["stable"].get<bool>() ? "stable" : "UNSTABLE") << "</td><td>"
         << format(run["margins"]["gain_db"]) << "</td><td>" << format(run["margins"]["phase_deg"])
         << "</td><td>" << format(run["margins"]["disk"]["gain_db"]) << " / "
         << format(run["margins"]["disk"]["phase_deg"]) << "</td></tr>\n";
  html << "</table>\n";
}

void loop_frequency_plots(Page& page, const json& f) {
  std::vector<const json*> columns = {&f["freq_hz"], &f["nominal"], &f["radius"], &f["W1"],
                                      &f["sensitivity"], &f["complementary"], &f["inverse_Wp"]};
  for (const json& run : f["runs"]) columns.push_back(&run);
  write_columns(page.scratch / "loop_frf.dat", columns);
  std::ostringstream plot;
  plot << "set logscale xy\nset format y '10^{%T}'\nset xlabel 'frequency [Hz]'\n"
       << "set ylabel '|G|'\nplot ";
  for (std::size_t r = 0; r < f["runs"].size(); ++r)
    plot << dat("loop_frf") << " using 1:" << 8 + r << " with lines lw "
         << run_line_width(r, f["runs"].size()) << " title 'run " << r + 1 << "', ";
  plot << dat("loop_frf") << " using 1:2 with lines lw 3 lc 'black' title 'nominal'";
  page.figure("loop_frf",
              "Measured runs against the nominal model (drawn thick to thin, so that coinciding "
              "runs stay visible)",
              plot.str());
  page.figure("loop_radius", "Uncertainty radius of the runs about the nominal and |W1|",
              "set logscale xy\nset format y '10^{%T}'\nset xlabel 'frequency [Hz]'\n"
              "set ylabel 'magnitude'\nplot " +
                  dat("loop_frf") + " using 1:3 with lines lw 2 title 'radius', " +
                  dat("loop_frf") + " using 1:4 with lines lw 2 title '|W1| (certified)'");
  page.figure("loop_sensitivity", "|S| and |T| of the implemented controller on the nominal",
              "set logscale xy\nset format y '10^{%T}'\nset xlabel 'frequency [Hz]'\n"
              "set ylabel 'magnitude'\nplot " +
                  dat("loop_frf") + " using 1:5 with lines lw 2 title '|S|', " + dat("loop_frf") +
                  " using 1:6 with lines lw 2 title '|T|', " + dat("loop_frf") +
                  " using 1:7 with lines lw 2 dt 2 title '1/|Wp|'");
}

}  // namespace

std::string find_gnuplot() {
  const char* path = std::getenv("PATH");
  std::stringstream directories(path ? path : "");
  for (std::string directory; std::getline(directories, directory, ':');) {
    const fs::path candidate = fs::path(directory) / "gnuplot";
    if (!directory.empty() && ::access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return "";
}

void write_design_report(const json& summary, const fs::path& dir, const std::string& gnuplot) {
  Page page;
  page.gnuplot = gnuplot;
  page.scratch = fs::absolute(dir / "report");
  fs::create_directories(page.scratch);
  page.html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Kestrel design "
               "report</title>\n<style>body{font-family:sans-serif;max-width:1000px;margin:auto}"
               "table{border-collapse:collapse}td,th{border:1px solid #aaa;padding:2px 8px}"
               "figure{margin:1em 0}svg{max-width:100%;height:auto}"
               ".verdict{padding:0.8em 1em;margin:1em 0;border-radius:6px;color:#fff}"
               ".verdict.pass{background:#2e7d32}.verdict.fail{background:#c62828}"
               "</style></head><body>\n";
  const bool loop = summary.value("recipe", "dualstage") == "loop";
  if (loop)
    loop_banner(page.html, summary);
  else
    dualstage_banner(page.html, summary);
  page.html << "<h1>Kestrel design report</h1>\n<p>Configuration: "
            << escape(format(summary["config"])) << "</p>\n";
  if (loop) {
    loop_tables(page.html, summary);
    page.html << "<h2>Plots</h2>\n";
    loop_frequency_plots(page, summary["frequency"]);
    page.html << "</body></html>\n";
    io::write_file_atomically(dir / "report.html", page.html.str());
    return;
  }
  tables(page.html, summary);
  page.html << "<h2>Plots</h2>\n";
  frequency_plots(page, summary["frequency"], summary["design"]);
  loop_plots(page, summary["frequency"]["closed_loop"], summary["design"]["closed_loop"]);
  time_plots(page, summary["simulation"]);
  monte_carlo_plot(page, summary["monte_carlo"]);
  page.html << "</body></html>\n";
  io::write_file_atomically(dir / "report.html", page.html.str());
}

}  // namespace kestrel::design
