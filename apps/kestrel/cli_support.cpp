#include "cli_support.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <new>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/weights/frf_readers.hpp"

namespace kestrel::cli {

std::string one_line(std::string text) {
  for (char& c : text)
    if (c == '\n' || c == '\r') c = ' ';
  return text;
}

namespace {

std::vector<const CLI::App*> parsed_chain(const CLI::App& app) {
  std::vector<const CLI::App*> chain{&app};
  for (;;) {
    const auto subs = chain.back()->get_subcommands();
    if (subs.empty()) return chain;
    chain.push_back(subs.front());
  }
}

}  // namespace

std::string command_line_name(const CLI::App& app) {
  std::string name = app.get_name();
  const auto chain = parsed_chain(app);
  for (std::size_t k = 1; k < chain.size(); ++k) name += " " + chain[k]->get_name();
  return name;
}

std::string input_files(const CLI::App& app) {
  std::string list;
  for (const CLI::App* command : parsed_chain(app)) {
    for (const CLI::Option* option : command->get_options()) {
      if (option->get_expected_min() == 0) continue;  // a flag
      const std::string name = option->get_name();
      if (name == "--out" || name == "--report" || name == "--plot" || name == "--json" ||
          name == "--write-config" || name == "--controller-out")
        continue;  // outputs
      for (const std::string& value : option->results()) {
        std::error_code error;
        if (!std::filesystem::is_regular_file(value, error)) continue;
        list += (list.empty() ? "" : ", ") + name + " " + value;
      }
    }
  }
  return list.empty() ? "the input" : list;
}

namespace {

const CLI::App* g_app = nullptr;
char* g_reserve = nullptr;
constexpr std::size_t kReserveBytes = std::size_t{32} << 20;

void release_reserve_and_throw() {
  if (g_reserve == nullptr) throw std::bad_alloc();
  delete[] g_reserve;
  g_reserve = nullptr;
  throw std::bad_alloc();
}

[[noreturn]] void report_and_exit() {
  std::string what = "unexpected error";
  try {
    if (const std::exception_ptr error = std::current_exception()) std::rethrow_exception(error);
  } catch (const std::bad_alloc&) {
    what = "out of memory (std::bad_alloc)";
  } catch (const std::exception& error) {
    what = error.what();
  } catch (...) {
  }
  const std::string line = (g_app ? command_line_name(*g_app) : std::string("kestrel")) + ": " +
                           one_line(what) + " processing " +
                           (g_app ? input_files(*g_app) : std::string("the input")) + "\n";
  std::fwrite(line.data(), 1, line.size(), stderr);
  std::_Exit(1);
}

}  // namespace

void install_out_of_memory_handlers(const CLI::App& app) {
  g_app = &app;
  g_reserve = new char[kReserveBytes];
  std::set_new_handler(release_reserve_and_throw);
  std::set_terminate(report_and_exit);
}

void add_frf_csv_options(CLI::App& command, weights::FrfCsvOptions& csv) {
  using weights::ResponseLayout;
  const char* group = "FRF CSV columns (default: recognised from the header)";
  auto column = [&](const char* name, std::string& target, std::optional<ResponseLayout> layout,
                    const char* help) {
    return command
        .add_option_function<std::string>(
            name,
            [&csv, &target, layout](const std::string& value) {
              target = value;
              if (layout) csv.layout = layout;
            },
            help)
        ->group(group);
  };
  auto* freq = column("--freq-col", csv.frequency_column, std::nullopt,
                      "frequency column (header name as written, e.g. \"Frequency (Hz)\")");
  auto* mag = column("--mag-col", csv.magnitude_column, ResponseLayout::kMagnitudePhase,
                     "magnitude column");
  auto* phase = column("--phase-col", csv.phase_column, ResponseLayout::kMagnitudePhase,
                       "phase column");
  auto* re = column("--re-col", csv.real_column, ResponseLayout::kRealImaginary, "real-part column");
  auto* im = column("--im-col", csv.imaginary_column, ResponseLayout::kRealImaginary,
                    "imaginary-part column");
  for (auto* polar : {mag, phase})
    for (auto* cartesian : {re, im}) polar->excludes(cartesian);
  (void)freq;
  command
      .add_option_function<std::string>(
          "--freq-unit",
          [&csv](const std::string& value) {
            csv.frequency_unit = value == "hz" ? weights::FrequencyUnit::kHertz
                                               : weights::FrequencyUnit::kRadPerSecond;
          },
          "unit of the frequency column: hz | rad/s")
      ->transform(CLI::IsMember(std::vector<std::string>{"hz", "rad/s"}, CLI::ignore_case))
      ->group(group);
  command
      .add_option_function<std::string>(
          "--mag-unit",
          [&csv](const std::string& value) {
            csv.magnitude_unit = value == "db" ? weights::MagnitudeUnit::kDecibel
                                               : weights::MagnitudeUnit::kLinear;
          },
          "unit of the magnitude column: dB | linear")
      ->transform(CLI::IsMember(std::vector<std::string>{"db", "linear"}, CLI::ignore_case))
      ->group(group);
  command
      .add_option_function<std::string>(
          "--phase-unit",
          [&csv](const std::string& value) {
            csv.phase_unit =
                value == "deg" ? weights::PhaseUnit::kDegrees : weights::PhaseUnit::kRadians;
          },
          "unit of the phase column: deg | rad")
      ->transform(CLI::IsMember(std::vector<std::string>{"deg", "rad"}, CLI::ignore_case))
      ->group(group);
}

CLI::Option* add_model_option(CLI::App& command, std::string& path) {
  return command.add_option("--model,-m", path, "model file (Kestrel JSON, a COMPleib plant, or .mat with A, B, C, D, Ts)")
      ->required();
}

io::ModelFile load_model(const std::string& path) { return io::read_model(path); }

void emit(const std::string& out_path, const std::string& text) {
  if (out_path.empty() || out_path == "-") {
    std::cout << text;
    std::cout.flush();
    if (!std::cout) throw std::runtime_error("cannot write to standard output");
    return;
  }
  io::write_file_atomically(out_path, text);
}

void emit_json(const std::string& out_path, const nlohmann::json& document) {
  emit(out_path, document.dump(2) + "\n");
}


std::vector<std::string> split_list(const std::string& text, char separator) {
  std::vector<std::string> items;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, separator)) items.push_back(item);
  return items;
}

Vector parse_vector(const std::string& text, const char* option) {
  std::vector<double> values;
  for (const std::string& item : split_list(text)) {
    try {
      std::size_t used = 0;
      values.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw_invalid(option, "expected comma-separated numbers, got '" + item + "'");
    }
  }
  return Eigen::Map<Vector>(values.data(), static_cast<Index>(values.size()));
}

}  // namespace kestrel::cli
