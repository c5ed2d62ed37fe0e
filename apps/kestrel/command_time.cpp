// kestrel lsim | step: time responses as CSV.
#include <sstream>

#include "cli_support.hpp"
#include "kestrel/io/csv_table.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/time_response.hpp"

namespace kestrel::cli {

namespace {

// Output table: t, then the named columns of y (and x when asked).
std::string response_table(const lti::TimeResponse& response, const std::vector<std::string>& names,
                           bool with_states) {
  std::vector<std::string> header{"t"};
  header.insert(header.end(), names.begin(), names.end());
  Index columns = 1 + response.y.cols();
  if (with_states) {
    for (Index i = 0; i < response.x.cols(); ++i) header.push_back("x" + std::to_string(i + 1));
    columns += response.x.cols();
  }
  Matrix values(response.t.size(), columns);
  values.col(0) = response.t;
  values.middleCols(1, response.y.cols()) = response.y;
  if (with_states) values.rightCols(response.x.cols()) = response.x;
  return io::format_csv_table(header, values);
}

// Final time that shows the slowest stable mode settle: 7 time constants, at least 1e-3 s.
double default_final_time(const lti::StateSpace& sys) {
  const ComplexVector p = lti::poles(sys);
  double slowest = 1e-3;
  for (Index i = 0; i < p.size(); ++i) {
    const double rate = sys.is_discrete()
                            ? -std::log(std::max(std::abs(p(i)), 1e-300)) / sys.sample_time()
                            : -p(i).real();
    if (rate > 1e-9) slowest = std::max(slowest, 7.0 / rate);
  }
  return std::min(slowest, 1e4);
}

}  // namespace

void register_lsim(CLI::App& app) {
  auto* command = app.add_subcommand(
      "lsim", "response to a sampled input (exact ZOH propagation for continuous models; CSV)");
  struct Args {
    std::string model, input, out, x0;
    bool states = false;
  };
  auto args = std::make_shared<Args>();
  add_model_option(*command, args->model);
  command
      ->add_option("--input,-u", args->input,
                   "CSV with a column t (uniform, increasing) and one column per model input, "
                   "by name, or in order after t")
      ->required();
  command->add_option("--x0", args->x0, "initial state, comma-separated (default 0)");
  command->add_option("--out,-o", args->out, "output CSV file (default: stdout)");
  command->add_flag("--states", args->states, "also write the states x1..xn");
  command->callback([args] {
    const io::ModelFile file = load_model(args->model);
    const lti::StateSpace& sys = file.model;
    const io::CsvTable table = io::read_csv_table(args->input);
    const Index time_column = table.column("t");
    Matrix u(table.values.rows(), sys.num_inputs());
    const bool by_name = std::all_of(
        sys.input_names().begin(), sys.input_names().end(), [&](const std::string& name) {
          return std::find(table.header.begin(), table.header.end(), name) != table.header.end();
        });
    if (!by_name && table.values.cols() != sys.num_inputs() + 1) {
      throw_invalid("--input", "expected a column t and " + std::to_string(sys.num_inputs()) +
                                   " input columns (or columns named as the model's inputs), got " +
                                   std::to_string(table.values.cols()) + " columns");
    }
    for (Index j = 0; j < sys.num_inputs(); ++j) {
      const Index column = by_name ? table.column(sys.input_names()[static_cast<std::size_t>(j)])
                                   : (j < time_column ? j : j + 1);
      u.col(j) = table.values.col(column);
    }
    const Vector x0 =
        args->x0.empty() ? Vector::Zero(sys.num_states()) : parse_vector(args->x0, "--x0");
    const lti::TimeResponse response = lti::lsim(sys, u, table.values.col(time_column), x0);
    emit(args->out, response_table(response, sys.output_names(), args->states));
  });
}

void register_step(CLI::App& app) {
  auto* command = app.add_subcommand("step", "unit step response of every input channel (CSV)");
  struct Args {
    std::string model, out;
    double final_time = 0.0;
    Index points = 1001;
  };
  auto args = std::make_shared<Args>();
  add_model_option(*command, args->model);
  command->add_option("--tfinal", args->final_time,
                      "final time, s (default: 7 time constants of the slowest stable mode)");
  command->add_option("--points", args->points, "number of samples (continuous models)")
      ->check(CLI::Range(2, 100000000));
  command->add_option("--out,-o", args->out, "output CSV file (default: stdout)");
  command->callback([args] {
    const io::ModelFile file = load_model(args->model);
    const lti::StateSpace& sys = file.model;
    const double final_time = args->final_time > 0.0 ? args->final_time : default_final_time(sys);
    Vector t;
    if (sys.is_discrete()) {
      const Index samples = static_cast<Index>(std::floor(final_time / sys.sample_time())) + 1;
      t = Vector::LinSpaced(samples, 0.0, double(samples - 1)) * sys.sample_time();
    } else {
      t = Vector::LinSpaced(args->points, 0.0, final_time);
    }
    const std::vector<lti::TimeResponse> responses = lti::step(sys, t);
    // One block of columns per input: <output>_from_<input>.
    lti::TimeResponse all{t, Matrix(t.size(), sys.num_outputs() * sys.num_inputs()),
                          Matrix(t.size(), 0)};
    std::vector<std::string> names;
    for (Index j = 0; j < sys.num_inputs(); ++j) {
      all.y.middleCols(j * sys.num_outputs(), sys.num_outputs()) =
          responses[static_cast<std::size_t>(j)].y;
      for (const auto& output : sys.output_names()) {
        names.push_back(output + "_from_" + sys.input_names()[static_cast<std::size_t>(j)]);
      }
    }
    emit(args->out, response_table(all, names, false));
  });
}

}  // namespace kestrel::cli
