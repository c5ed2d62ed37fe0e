// kestrel design: the whole method in one command (kestrel/design/dualstage_recipe.hpp), run
// into a staging directory that takes DIR's place only once complete (docs/design-command.md).
#include <filesystem>
#include <iostream>

#include "cli_support.hpp"
#include "kestrel/benchmarks/data_dir.hpp"
#include "kestrel/design/dualstage_recipe.hpp"
#include "kestrel/design/loop_recipe.hpp"
#include "kestrel/io/staged_directory.hpp"

namespace kestrel::cli {

namespace {

namespace fs = std::filesystem;

struct DesignArgs {
  design::DualStageRunOptions run;
  std::string config, out = "out/design";
};

// recipe: loop. A failed check is a WARNING line each; without --allow-unverified the run
// then exits 2 and DIR stays as it was.
void run_loop_design(const DesignArgs& args) {
  design::LoopRunOptions options;
  options.config = args.config;
  options.skip_compile = args.run.skip_compile;
  // A bad configuration fails before anything is created.
  const design::LoopConfig config = design::read_loop_config(options.config);
  io::StagedDirectory run_directory(args.out, design::is_earlier_design_output);
  const nlohmann::json summary =
      design::run_loop_recipe(config, options, run_directory.path(), &std::cerr);
  const std::vector<std::string> failed = design::failed_checks(summary);
  for (const std::string& line : failed) std::cerr << "WARNING: " << line << "\n";
  if (!failed.empty() && !args.run.allow_unverified)
    throw NoSolution("the design failed " + std::to_string(failed.size()) +
                     " check(s); nothing written to " + args.out +
                     " (--allow-unverified keeps the files)");
  run_directory.commit();
  const fs::path shown = args.out;
  std::cout << design::loop_summary_line(summary) << "\nwrote " << (shown / "report.html").string()
            << ", " << (shown / "summary.json").string() << " and "
            << (shown / "controller.json").string() << "\n";
}

void run_design(DesignArgs args, const CLI::App& command) {
  if (!args.config.empty() && design::config_recipe(args.config) == design::Recipe::loop) {
    for (const char* option : {"--runs", "--bound", "--duration"})
      if (command.get_option(option)->count() > 0)
        throw_invalid(option, "applies to recipe dualstage only; " + args.config +
                                  " has recipe loop");
    return run_loop_design(args);
  }
  design::validate(args.run);  // bad options fail before anything is created
  args.run.config = args.config.empty()
                        ? benchmarks::bundled_data_dir() / "dualstage" / "default.json"
                        : fs::path(args.config);
  // A failed or interrupted run leaves the previous DIR as it was, and no file of an earlier
  // run survives.
  io::StagedDirectory run_directory(args.out, design::is_earlier_design_output);
  const nlohmann::json summary =
      design::run_dualstage_recipe(args.run, run_directory.path(), &std::cerr);
  run_directory.commit();
  const fs::path shown = args.out;
  std::cout << design::summary_line(summary) << "\nwrote " << (shown / "report.html").string()
            << " and " << (shown / "summary.json").string() << "\n";
}

}  // namespace

void register_design_pipeline(CLI::App& app) {
  auto* command = app.add_subcommand(
      "design",
      "the whole method: design from the measured FRFs, time-domain cases AH vs conventional, "
      "Monte-Carlo, generated controller compiled and replayed bit for bit, summary.json and "
      "report.html");
  auto args = std::make_shared<DesignArgs>();
  command->add_option("--config,-c", args->config,
                      "design configuration, JSON, YAML or TOML by extension; its recipe key "
                      "picks the method: dualstage (default) or loop (default: "
                      "data/dualstage/default.json)");
  command->add_option("--out,-o", args->out, "output directory (default out/design)");
  command->add_option("--runs,-n", args->run.runs, "Monte-Carlo draws (default 20)");
  command->add_option("--bound", args->run.bounds,
                      "Monte-Carlo factor range name=lower:upper, repeatable (as in `dualstage "
                      "montecarlo --bound`)");
  command->add_option("--duration", args->run.duration,
                      "seconds per simulation and draw (default: each scenario's)");
  command->add_flag("--skip-compile", args->run.skip_compile,
                    "generate the controller source but do not compile and replay it");
  command->add_flag("--allow-unverified", args->run.allow_unverified,
                    "keep the outputs and exit 0 when a verification check fails (dualstage: "
                    "summary.json \"checks\": sampled loop with the delay, divergence, "
                    "Monte-Carlo saturation; loop: each failed check is still a WARNING line)");
  command->callback([args, command] { run_design(*args, *command); });
}

}  // namespace kestrel::cli
