// kestrel freqresp: frequency response as CSV (Bode, real/imaginary, or singular values).
#include <cmath>
#include <numbers>

#include "cli_support.hpp"
#include "kestrel/io/csv_table.hpp"
#include "kestrel/io/sparse_model.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/sparse_frequency_response.hpp"

namespace kestrel::cli {

namespace {

struct FreqrespArgs {
  std::string model, out, grid, format = "bode";
  double w_min = 0.0, w_max = 0.0;
  Index points = 400;
  unsigned threads = 0;
  bool no_condest = false;
};

// The explicit grid (--grid, or --wmin/--wmax), empty when neither is given.
Vector explicit_grid(const FreqrespArgs& args) {
  if (!args.grid.empty()) {
    const io::CsvTable table = io::read_csv_table(args.grid);
    for (const auto& name : table.header) {
      if (name == "w_rad_s") return table.values.col(table.column(name));
      if (name == "freq_hz") return table.values.col(table.column(name)) * (2.0 * std::numbers::pi);
    }
    throw_invalid("--grid", "expected a column named w_rad_s or freq_hz in " + args.grid);
  }
  if (args.w_min > 0.0 || args.w_max > 0.0) {
    return lti::log_frequency_grid(args.w_min, args.w_max, args.points);
  }
  return Vector();
}

Vector frequency_grid(const FreqrespArgs& args, const lti::StateSpace& sys) {
  const Vector w = explicit_grid(args);
  return w.size() > 0 ? w : lti::default_frequency_grid(sys, args.points);
}

// "out_in" with CSV-hostile characters replaced.
std::string channel(const std::string& output, const std::string& input) {
  std::string name = output + "_" + input;
  for (char& c : name)
    if (c == ',' || c == ';' || c == '\t' || c == '"' || c == ' ') c = '_';
  return name;
}

// Model: lti::StateSpace or lti::SparseStateSpace (only sizes and signal names are used).
template <typename Model>
std::string format_response(const FreqrespArgs& args, const Model& sys,
                            const lti::FrequencyResponse& response) {
  const Index nw = response.num_frequencies(), p = sys.num_outputs(), m = sys.num_inputs();
  std::vector<std::string> header{"w_rad_s", "freq_hz"};
  Index columns = 0;
  if (args.format == "sigma") {
    for (Index i = 0; i < std::min(p, m); ++i) header.push_back("sigma" + std::to_string(i + 1));
  } else {
    const char* first = args.format == "bode" ? "_mag_db" : "_re";
    const char* second = args.format == "bode" ? "_phase_deg" : "_im";
    for (Index j = 0; j < m; ++j) {
      for (Index i = 0; i < p; ++i) {
        const std::string name = channel(sys.output_names()[i], sys.input_names()[j]);
        header.push_back(name + first);
        header.push_back(name + second);
      }
    }
  }
  header.push_back("near_pole");
  columns = static_cast<Index>(header.size());
  Matrix values(nw, columns);
  values.col(0) = response.frequencies();
  values.col(1) = response.frequencies() / (2.0 * std::numbers::pi);
  if (args.format == "sigma") {
    const Matrix sigma = lti::singular_values(response);  // min(p, m) x nw
    values.middleCols(2, sigma.rows()) = sigma.transpose();
  } else if (args.format == "bode") {
    const lti::BodeData bode = lti::bode(response);
    for (Index k = 0; k < nw; ++k) {
      Index c = 2;
      for (Index j = 0; j < m; ++j)
        for (Index i = 0; i < p; ++i) {
          values(k, c++) = bode.magnitude_db[static_cast<std::size_t>(k)](i, j);
          values(k, c++) = bode.phase_deg[static_cast<std::size_t>(k)](i, j);
        }
    }
  } else {
    for (Index k = 0; k < nw; ++k) {
      Index c = 2;
      for (Index j = 0; j < m; ++j)
        for (Index i = 0; i < p; ++i) {
          values(k, c++) = response.at(k)(i, j).real();
          values(k, c++) = response.at(k)(i, j).imag();
        }
    }
  }
  for (Index k = 0; k < nw; ++k) {
    const auto& flags = response.near_pole();
    values(k, columns - 1) = !flags.empty() && flags[static_cast<std::size_t>(k)] ? 1.0 : 0.0;
  }
  return io::format_csv_table(header, values);
}

}  // namespace

void register_freqresp(CLI::App& app) {
  auto* command = app.add_subcommand(
      "freqresp", "frequency response H(jw) (or H(e^jwTs)) as CSV, one row per frequency");
  auto args = std::make_shared<FreqrespArgs>();
  command
      ->add_option("--model,-m", args->model,
                   "model JSON (Kestrel format or a COMPleib plant), or a sparse model (.mat, JSON "
                   "with A_mtx, Matrix Market base)")
      ->required();
  command->add_option("--out,-o", args->out, "output CSV file (default: stdout)");
  command->add_option("--wmin", args->w_min, "lowest frequency, rad/s (with --wmax)");
  command->add_option("--wmax", args->w_max, "highest frequency, rad/s (with --wmin)");
  command->add_option("--points", args->points, "number of log-spaced frequencies")
      ->check(CLI::Range(2, 10000000));
  command->add_option("--grid", args->grid, "CSV file with a w_rad_s or freq_hz column");
  command
      ->add_option("--format", args->format,
                   "bode (magnitude dB, unwrapped phase deg), reim, or sigma (singular values)")
      ->check(CLI::IsMember({"bode", "reim", "sigma"}));
  command->add_option("--threads", args->threads,
                      "sparse models: threads over frequencies (default: all cores)");
  command->add_flag("--no-condest", args->no_condest,
                    "sparse models: skip the per-frequency 1-norm condition estimate (near_pole "
                    "then flags a KLU pivot ratio below 1e-12)");
  command->callback([args] {
    if (io::is_sparse_model_path(args->model)) {
      // Sparse descriptor model: KLU per frequency; no pole-based default grid.
      const lti::SparseStateSpace sys = io::read_sparse_model(args->model);
      const Vector w = explicit_grid(*args);
      if (w.size() == 0)
        throw InvalidInput("--wmin: a sparse model needs --wmin and --wmax (or --grid)");
      lti::SparseFrequencyResponseOptions options;
      options.threads = args->threads;
      options.estimate_condition = !args->no_condest;
      emit(args->out, format_response(*args, sys, lti::frequency_response(sys, w, options)));
      return;
    }
    if (args->no_condest) throw InvalidInput("--no-condest: only for sparse models");
    const io::ModelFile file = load_model(args->model);
    const Vector w = frequency_grid(*args, file.model);
    const lti::FrequencyResponse response = lti::frequency_response(file.model, w);
    emit(args->out, format_response(*args, file.model, response));
  });
}

}  // namespace kestrel::cli
