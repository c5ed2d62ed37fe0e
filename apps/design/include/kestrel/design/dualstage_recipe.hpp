// The seed's method as one run (`kestrel design`, recipe dualstage): design from the measured
// FRFs (weights, gamma-iteration, checks), the paper's time-domain cases AH vs conventional
// (H-lin), a Monte-Carlo run, the generated controller compiled and replayed bit for bit
// against the library, summary.json and report.html (docs/design-command.md).
#pragma once

#include <filesystem>
#include <ostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace kestrel::design {

inline constexpr const char* kSummaryFormat = "kestrel-design-summary";

struct DualStageRunOptions {
  std::filesystem::path config;     // design configuration (JSON, YAML or TOML)
  int runs = 20;                    // Monte-Carlo draws
  double duration = 0.0;            // seconds per simulation and draw; 0: each scenario's
  bool skip_compile = false;        // generate the controller source, do not compile/replay it
  std::vector<std::string> bounds;  // Monte-Carlo factor ranges, "name=lower:upper"
  // A failed verification check (summary.json "checks": the sampled loop of the implemented
  // structure, divergence, saturation in the Monte-Carlo) is an error unless this is set; with
  // it the outputs are kept and the failures are only recorded.
  bool allow_unverified = false;
};

// Throws InvalidInput naming the option (runs < 1, a bad bound, duration < 0).
void validate(const DualStageRunOptions& options);

// Runs the six stages ("[i/6] name ..." on `progress`, nullptr: silent), writing every file
// under `dir` (a fresh, empty directory: the caller makes it appear whole, see
// io::StagedDirectory), and returns the contents of summary.json. Throws InvalidInput (bad
// options) or std::runtime_error naming the stage that failed, or, after every file is written
// and unless options.allow_unverified, "check <name> failed: ..." for the first failed check.
nlohmann::json run_dualstage_recipe(const DualStageRunOptions& options,
                                    const std::filesystem::path& dir, std::ostream* progress);

// The one-line result: bandwidths, case 2 errors, Monte-Carlo failures, controller status.
std::string summary_line(const nlohmann::json& summary);

// A directory `kestrel design` wrote before it kept a manifest: its summary.json, and nothing
// at the top beyond what a run writes. Such a directory may be replaced (io::StagedDirectory).
bool is_earlier_design_output(const std::filesystem::path& dir);

}  // namespace kestrel::design
