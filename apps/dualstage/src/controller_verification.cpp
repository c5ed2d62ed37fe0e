#include "kestrel/dualstage/controller_verification.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "kestrel/dualstage/plant.hpp"
#include "kestrel/io/atomic_file.hpp"

namespace kestrel::dualstage {

namespace fs = std::filesystem;

std::vector<double> record_closed_loop(const ControllerModel& model, const Scenario& scenario,
                                       int steps) {
  const TruthPlant plant(scenario.truth);
  ControllerData data = make_controller_data(model);
  PlantState x = plant.initial_state(scenario.reference.at(0.0).yd_rate);
  std::vector<double> record;
  record.reserve(static_cast<std::size_t>(steps) * 8);
  const int substeps = 10;
  for (int k = 0; k < steps; ++k) {
    const double t = k * model.Ts;
    const Reference r = scenario.reference.at(t);
    Measurements y;
    y.theta = x[kTheta];
    y.omega = x[kOmega];
    y.relative_rate = x[kOmega] - scenario.base.rate(t);
    y.eta = x[kEta];
    y.eta_rate = x[kEtaRate];
    for (double v :
         {y.theta, y.omega, y.relative_rate, y.eta, y.eta_rate, r.yd, r.yd_rate, r.yd_accel})
      record.push_back(v);
    const ControlOutput u = controller_step(model, data, y, r);
    for (int s = 0; s < substeps; ++s)
      plant.rk4_step(t + s * model.Ts / substeps, model.Ts / substeps, x, {u.umy, u.uf},
                     scenario.base);
  }
  return record;
}

namespace {

bool is_executable(const fs::path& path) {
  std::error_code error;
  return fs::is_regular_file(path, error) && ::access(path.c_str(), X_OK) == 0;
}

// Quotes for /bin/sh.
std::string quoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string driver_source(const codegen::GeneratedModule& module, const std::string& real,
                          const std::string& name_space) {
  const std::string n = module.header_name.substr(0, module.header_name.size() - 4);
  std::ostringstream s;
  s << "#include \"" << module.header_name << "\"\n#include <cstdio>\n";
  if (!name_space.empty()) s << "using namespace " << name_space << ";\n";
  s << "int main() {\n"
    << "  std::FILE* in = std::fopen(\"inputs.bin\", \"rb\");\n"
    << "  std::FILE* out = std::fopen(\"outputs.bin\", \"wb\");\n"
    << "  if (!in || !out) return 3;\n"
    << "  " << n << "_state s{};\n"
    << "  " << n << "_init(" << n << "_default_params, s);\n"
    << "  double v[8];\n"
    << "  while (std::fread(v, sizeof(double), 8, in) == 8) {\n"
    << "    using R = " << real << ";\n"
    << "    const " << n << "_measurements y{R(v[0]), R(v[1]), R(v[2]), R(v[3]), R(v[4])};\n"
    << "    const " << n << "_reference r{R(v[5]), R(v[6]), R(v[7])};\n"
    << "    " << n << "_outputs o{};\n"
    << "    const double row[3] = {double(int(" << n << "_step(" << n
    << "_default_params, s, y, r, o))), double(o.umy), double(o.uf)};\n"
    << "    std::fwrite(row, sizeof(double), 3, out);\n  }\n"
    << "  std::fclose(in);\n  std::fclose(out);\n  return 0;\n}\n";
  return s.str();
}

}  // namespace

std::string find_cxx_compiler() {
  if (const char* cxx = std::getenv("CXX"); cxx != nullptr && *cxx != '\0') return cxx;
  const char* path = std::getenv("PATH");
  std::stringstream directories(path ? path : "");
  for (std::string directory; std::getline(directories, directory, ':');)
    if (!directory.empty() && is_executable(fs::path(directory) / "c++"))
      return (fs::path(directory) / "c++").string();
  return "";
}

ReplayResult compile_and_replay(const codegen::GeneratedModule& module, const std::string& real,
                                const std::string& name_space, const std::vector<double>& inputs,
                                const fs::path& dir, const std::string& cxx,
                                const std::string& extra_flags) {
  fs::create_directories(dir);
  io::write_file_atomically(dir / module.header_name, module.header);
  io::write_file_atomically(dir / module.source_name, module.source);
  io::write_file_atomically(dir / "driver.cpp", driver_source(module, real, name_space));
  const std::string command =
      "cd " + quoted(dir.string()) + " && " + cxx +
      " -std=c++17 -O2 -ffp-contract=off -Wall -Wextra -Wpedantic -Werror -Wconversion "
      "-Wdouble-promotion -Wshadow " +
      extra_flags + " -c " + quoted(module.source_name) + " -o module.o 2> build.log && " + cxx +
      " -std=c++17 -O2 " + extra_flags +
      " driver.cpp module.o -o driver 2>> build.log && nm -uC module.o > "
      "symbols.txt 2>> build.log";
  if (std::system(command.c_str()) != 0) {
    std::string log = fs::exists(dir / "build.log") ? io::read_file(dir / "build.log") : "";
    for (char& c : log)
      if (c == '\n') c = ' ';
    throw std::runtime_error("compiling the generated module with " + cxx +
                             " failed: " + log.substr(0, 400));
  }
  io::write_file_atomically(
      dir / "inputs.bin",
      std::string(reinterpret_cast<const char*>(inputs.data()), inputs.size() * sizeof(double)));
  if (std::system(("cd " + quoted(dir.string()) + " && ./driver").c_str()) != 0)
    throw std::runtime_error("the replay driver failed in " + dir.string());
  const std::string raw = io::read_file(dir / "outputs.bin");
  ReplayResult result;
  result.rows.resize(raw.size() / sizeof(double));
  std::memcpy(result.rows.data(), raw.data(), result.rows.size() * sizeof(double));
  result.symbols = io::read_file(dir / "symbols.txt");
  return result;
}

VerificationResult verify_generated_controller(const ControllerModel& model,
                                               const codegen::GeneratedModule& module,
                                               const std::string& name_space,
                                               const std::vector<double>& inputs,
                                               const fs::path& dir, const std::string& cxx) {
  const ReplayResult replay = compile_and_replay(module, "double", name_space, inputs, dir, cxx);
  VerificationResult result;
  result.steps = static_cast<int>(inputs.size() / 8);
  for (const char* forbidden : {"malloc", "operator new", "printf", "__cxa_throw"})
    if (replay.symbols.find(forbidden) != std::string::npos) result.forbidden_symbols = true;
  if (replay.rows.size() != static_cast<std::size_t>(result.steps) * 3)
    throw std::runtime_error("the replay driver wrote " + std::to_string(replay.rows.size() / 3) +
                             " steps, expected " + std::to_string(result.steps));
  ControllerData data = make_controller_data(model);
  for (int k = 0; k < result.steps; ++k) {
    const double* v = &inputs[8 * static_cast<std::size_t>(k)];
    const ControlOutput u =
        controller_step(model, data, {v[0], v[1], v[2], v[3], v[4]}, {v[5], v[6], v[7]});
    const double* row = &replay.rows[3 * static_cast<std::size_t>(k)];
    const bool same = row[0] == 0.0 && std::memcmp(&row[1], &u.umy, sizeof(double)) == 0 &&
                      std::memcmp(&row[2], &u.uf, sizeof(double)) == 0;
    result.max_abs_difference =
        std::max({result.max_abs_difference, std::abs(row[1] - u.umy), std::abs(row[2] - u.uf)});
    if (!same) {
      if (result.first_mismatch < 0) result.first_mismatch = k;
      ++result.mismatches;
    }
  }
  std::ostringstream message;
  message << result.steps << " steps, " << result.mismatches << " differ";
  if (result.first_mismatch >= 0) message << " (first at step " << result.first_mismatch << ")";
  if (result.forbidden_symbols) message << "; the module references heap, stdio or exceptions";
  result.message = message.str();
  return result;
}

}  // namespace kestrel::dualstage
