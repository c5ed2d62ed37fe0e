// kestrel identify: a stable nominal model fitted to measured FRFs (weights::identify_model).
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "cli_support.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "kestrel/weights/identification.hpp"

namespace kestrel::cli {

namespace {

// "auto" -> -1; else an integer >= 1 (a negative or zero order is InvalidInput naming it).
int parse_order(const std::string& text) {
  if (text == "auto") return -1;
  char* end = nullptr;
  errno = 0;
  const long value = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno != 0)
    throw_invalid("--order", "expected a positive integer or auto, got '" + text + "'");
  if (value < 1)
    throw_invalid("--order", "expected a positive integer or auto, got " + std::to_string(value));
  return static_cast<int>(value);
}

// "auto" -> automatic; else a finite delay >= 0 in seconds.
void parse_delay(const std::string& text, weights::IdentificationOptions& options) {
  if (text.empty()) return;
  if (text == "auto") {
    options.delay_mode = weights::DelayMode::kAuto;
    return;
  }
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (*end != '\0' || !std::isfinite(value) || value < 0.0)
    throw_invalid("--delay", "expected auto or a delay >= 0 in seconds, got '" + text + "'");
  options.delay_mode = weights::DelayMode::kFixed;
  options.delay = value;
}

// "mean" -> -1; else a run index (0-based, in --frf order).
int parse_centre(const std::string& text) {
  if (text == "mean") return -1;
  char* end = nullptr;
  const long value = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || value < 0)
    throw_invalid("--centre", "expected mean or a run index >= 0, got '" + text + "'");
  return static_cast<int>(value);
}

}  // namespace

void register_identify(CLI::App& app) {
  auto* command = app.add_subcommand(
      "identify",
      "nominal model from measured FRFs: a stable, balanced state-space model by vector fitting "
      "(SISO), optionally with a delay");
  struct Args {
    std::vector<std::string> frf;
    std::string order = "auto", delay, centre = "mean", direct = "free", out, report;
    int max_order = 20, max_iterations = 100;
    bool no_coherence = false;
    weights::FrfCsvOptions csv;  // --freq-col ... (add_frf_csv_options)
  };
  auto args = std::make_shared<Args>();
  command->add_option("--frf", args->frf, "measured FRF files (CSV/TSV, UFF 58, .mat); repeat")
      ->required();
  add_frf_csv_options(*command, args->csv);
  command->add_option("--order", args->order,
                      "number of poles (states), or auto: the smallest order that no order up to "
                      "--max-order improves on by more than 10 % (default auto)");
  command->add_option("--max-order", args->max_order, "--order auto: highest order tried")
      ->check(CLI::Range(1, 200));
  command->add_option("--delay", args->delay,
                      "input-output delay: auto (estimated) or seconds; the model file carries it "
                      "as delay_s, outside the state-space matrices (default: none)");
  command->add_option("--centre", args->centre,
                      "data fitted: mean (complex mean of the runs) or a run index (0-based, in "
                      "--frf order)");
  command->add_option("--direct-term", args->direct, "D: free (proper) or zero (strictly proper)")
      ->check(CLI::IsMember({"free", "zero"}));
  command->add_flag("--no-coherence-weighting", args->no_coherence,
                    "weight every point alike (relative), ignoring the coherence");
  command->add_option("--max-iterations", args->max_iterations, "pole relocations per fit")
      ->check(CLI::Range(1, 10000));
  command->add_option("--out,-o", args->out, "model JSON (default: stdout)");
  command->add_option("--report", args->report,
                      "fit report JSON: errors per run and per decade, poles, order table, delay");
  command->callback([args] {
    weights::IdentificationOptions options;
    options.order = parse_order(args->order);
    options.max_order = args->max_order;
    parse_delay(args->delay, options);
    options.centre_run = parse_centre(args->centre);
    options.direct_term =
        args->direct == "zero" ? weights::DirectTerm::kZero : weights::DirectTerm::kFree;
    options.coherence_weighting = !args->no_coherence;
    options.max_iterations = args->max_iterations;
    std::vector<lti::FrequencyResponse> runs;
    for (const auto& path : args->frf) {
      for (auto& m : weights::read_frf_file(path, args->csv)) runs.push_back(std::move(m));
    }
    if (options.centre_run >= static_cast<int>(runs.size()))
      throw_invalid("--centre", "expected a run index in [0, " + std::to_string(runs.size() - 1) +
                                    "] (" + std::to_string(runs.size()) + " runs read), got " +
                                    args->centre);
    const weights::IdentificationResult result = weights::identify_model(runs, options);
    nlohmann::json model = io::model_to_json(result.model);
    model["delay_s"] = result.delay;
    model["description"] =
        "kestrel identify: order " + std::to_string(result.order) +
        "; the plant is this model times exp(-s delay_s), the delay is not in A, B, C, D";
    nlohmann::json report = weights::to_json(result);
    report["files"] = args->frf;
    // Report, then the model: a caller that finds the model finds the report too.
    if (!args->report.empty()) emit_json(args->report, report);
    emit_json(args->out, model);
  });
}

}  // namespace kestrel::cli
