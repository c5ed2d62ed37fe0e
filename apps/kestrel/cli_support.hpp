// What every kestrel subcommand shares: loading models, writing outputs atomically,
// and the error type that becomes one line on stderr.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "kestrel/io/json_numbers.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel::weights {
struct FrfCsvOptions;
}

namespace kestrel::cli {

// A subcommand registers itself on the app; its callback does the work and may throw
// InvalidInput or std::runtime_error, which main turns into "kestrel <cmd>: <message>".
void register_info(CLI::App& app);
void register_poles(CLI::App& app);
void register_zeros(CLI::App& app);
void register_freqresp(CLI::App& app);
void register_c2d(CLI::App& app);
void register_d2c(CLI::App& app);
void register_norm(CLI::App& app);
void register_lsim(CLI::App& app);
void register_step(CLI::App& app);
void register_hinfnorm(CLI::App& app);
void register_hinfsyn(CLI::App& app);
void register_weights(CLI::App& app);
void register_identify(CLI::App& app);  // kestrel identify (command_identify.cpp)
void register_care(CLI::App& app);
void register_dare(CLI::App& app);
void register_bench(CLI::App& app);
// Adds "hinfsyn" under "bench" (command_hinfsyn.cpp; called by register_bench).
void register_bench_hinfsyn(CLI::App& bench);
void register_dualstage(CLI::App& app);
void register_codegen(CLI::App& app);
void register_design_pipeline(CLI::App& app);  // kestrel design (command_design.cpp)
void register_connect(CLI::App& app);  // command_connect.cpp
void register_augw(CLI::App& app);     // command_augw.cpp
// The `dualstage simulate` and `dualstage montecarlo` subcommands (command_dualstage_simulate.cpp).
void register_dualstage_simulate(CLI::App& dualstage_group);
void register_dualstage_montecarlo(CLI::App& dualstage_group);

// Thrown after a result whose status is not ok has been written: main prints the message
// (one line) and exits with status 2.
class NoSolution : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Newlines become spaces: every error is one line on stderr.
std::string one_line(std::string text);
// "kestrel dualstage design": the program and the subcommands that were parsed.
std::string command_line_name(const CLI::App& app);
// The files named on the parsed subcommands' options ("--model M.json, --frf a.csv"), for a
// message that must name the input without knowing which command failed; "the input" when none.
std::string input_files(const CLI::App& app);

// Out of memory is one line naming the input, exit status 1, wherever it happens: a reserve
// freed at the first failed allocation (which then throws std::bad_alloc) leaves the unwinding
// memory to release what was built (nlohmann's destructor allocates), and a terminate handler
// turns an exception that still escapes (from a destructor or a noexcept function) into that
// line. `app` names the command and its input files.
void install_out_of_memory_handlers(const CLI::App& app);

// The explicit column mapping of CSV/TSV FRF files, for every command that reads --frf:
// --freq-col, --freq-unit hz|rad/s, --mag-col, --mag-unit dB|linear, --phase-col,
// --phase-unit deg|rad, --re-col, --im-col, written into `csv` (which must outlive the parse;
// pass it to weights::read_frf_file). What is not given is found from the header.
void add_frf_csv_options(CLI::App& command, weights::FrfCsvOptions& csv);

// Adds the required "--model FILE" option.
CLI::Option* add_model_option(CLI::App& command, std::string& path);
io::ModelFile load_model(const std::string& path);

// Writes text to the file (atomically) or, for "" or "-", to stdout.
void emit(const std::string& out_path, const std::string& text);
void emit_json(const std::string& out_path, const nlohmann::json& document);

// Numbers JSON cannot hold: the one convention of kestrel/io/json_numbers.hpp.
using io::complex_to_json;
using io::number_to_json;

// "a,b,c" -> {"a", "b", "c"} (std::getline semantics: a trailing separator adds nothing).
std::vector<std::string> split_list(const std::string& text, char separator = ',');

// "1,2,3" -> vector; a bad entry is InvalidInput naming the option.
Vector parse_vector(const std::string& text, const char* option);


}  // namespace kestrel::cli
