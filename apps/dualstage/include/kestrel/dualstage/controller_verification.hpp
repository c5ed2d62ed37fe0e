// Verification of a generated dual-stage controller module against the library's
// controller_step: golden vectors recorded in a closed loop with the truth plant, the module
// compiled with the system C++ compiler and a replay driver, the outputs compared bit for bit.
// Shared by the codegen tests and `kestrel design`.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "kestrel/codegen/state_space_module.hpp"
#include "kestrel/dualstage/controller.hpp"
#include "kestrel/dualstage/simulation.hpp"

namespace kestrel::dualstage {

// 8 values per step: theta, omega, relative_rate, eta, eta_rate, yd, yd_rate, yd_accel; the
// controller (controller_step) closes the loop on the scenario's truth plant (RK4, 10 substeps
// per control period).
std::vector<double> record_closed_loop(const ControllerModel& model, const Scenario& scenario,
                                       int steps);

// The C++ compiler for generated code: $CXX when set, else `c++` on PATH; "" when neither.
std::string find_cxx_compiler();

struct ReplayResult {
  std::vector<double> rows;  // 3 per step: status, umy, uf (as doubles)
  std::string symbols;       // undefined symbols of the module object (nm -uC)
};

// Writes the module and a replay driver to dir, compiles them (-std=c++17 -O2
// -ffp-contract=off and the target warnings as errors) with cxx, and runs the driver on the
// inputs (8 doubles per step, converted to the module's real type `real`: "double" or "float").
// The module must use namespace name_space. extra_flags go to both compile and link (e.g.
// sanitizers). Throws std::runtime_error with the compiler log or the driver's failure.
ReplayResult compile_and_replay(const codegen::GeneratedModule& module, const std::string& real,
                                const std::string& name_space, const std::vector<double>& inputs,
                                const std::filesystem::path& dir, const std::string& cxx,
                                const std::string& extra_flags = "");

struct VerificationResult {
  int steps = 0;
  int mismatches = 0;       // steps whose status, umy or uf differ in any bit
  int first_mismatch = -1;  // step index
  double max_abs_difference = 0.0;
  bool forbidden_symbols = false;  // malloc, operator new, printf or __cxa_throw referenced
  std::string message;             // one line
  bool passed() const { return mismatches == 0 && !forbidden_symbols && steps > 0; }
};

// Replays inputs (record_closed_loop) through the compiled double module and through
// controller_step, and compares status (0 expected), umy and uf bit for bit.
VerificationResult verify_generated_controller(const ControllerModel& model,
                                               const codegen::GeneratedModule& module,
                                               const std::string& name_space,
                                               const std::vector<double>& inputs,
                                               const std::filesystem::path& dir,
                                               const std::string& cxx);

}  // namespace kestrel::dualstage
