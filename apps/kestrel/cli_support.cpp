#include "cli_support.hpp"

#include <cmath>
#include <iostream>
#include <sstream>

#include "kestrel/io/atomic_file.hpp"

namespace kestrel::cli {

CLI::Option* add_model_option(CLI::App& command, std::string& path) {
  return command.add_option("--model,-m", path, "model JSON (Kestrel format or a COMPleib plant)")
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

nlohmann::json number_to_json(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  return value;
}

nlohmann::json complex_to_json(const Complex& z) { return {{"re", z.real()}, {"im", z.imag()}}; }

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
