// kestrel dualstage simulate / montecarlo: the scenarios of docs/dualstage-model.md section 8 and the
// Monte-Carlo robustness runs, on a design.json written by `kestrel dualstage design`.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "kestrel/campaign/campaign.hpp"
#include "kestrel/codegen/state_space_module.hpp"
#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/design_io.hpp"
#include "kestrel/dualstage/monte_carlo.hpp"
#include "kestrel/dualstage/simulation_io.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/model_json.hpp"
#include "kestrel/io/structured_document.hpp"

namespace kestrel::cli {

namespace {

namespace ds = dualstage;

std::vector<ds::CaseId> parse_cases(const std::string& name) {
  if (name == "all")
    return {ds::CaseId::case1, ds::CaseId::case2, ds::CaseId::case3, ds::CaseId::experiment};
  try {
    return {ds::case_from_string(name)};
  } catch (const InvalidInput&) {
    throw InvalidInput("--case: expected 1, 2, 3, experiment or all, got '" + name + "'");
  }
}

std::vector<ds::Compensation> parse_compensations(const std::string& name) {
  if (name == "all")
    return {ds::Compensation::adaptive, ds::Compensation::nominal_linear, ds::Compensation::none};
  try {
    return {ds::compensation_from_string(name)};
  } catch (const InvalidInput&) {
    throw InvalidInput("--compensation: expected adaptive, nominal_linear, none or all, got '" +
                       name + "'");
  }
}

// FNV-1a of the design file (the one FNV-1a, codegen's data hash): a resumed journal must come
// from the same design.
std::string fnv1a_hex(const std::string& text) {
  char buffer[17];
  std::snprintf(buffer, sizeof buffer, "%016llx",
                static_cast<unsigned long long>(codegen::fnv1a_hash(text)));
  return buffer;
}

// --sensors: empty = ideal sensing (the exact state); "default" = the realistic defaults; else a
// JSON, YAML or TOML file with the "sensors" keys of the design configuration (a whole design
// configuration works: its "sensors" section is read), missing keys at their defaults.
ds::SensorSettings sensors_from_option(const std::string& spec, double control_period) {
  if (spec.empty()) return ds::ideal_sensors();
  ds::SensorSettings sensors;
  if (spec != "default") {
    const nlohmann::json document = io::read_document(spec);
    if (!document.is_object())
      throw InvalidInput(spec + ": expected an object with the sensors keys");
    try {
      ds::read_sensor_settings(document.contains("sensors") ? document.at("sensors") : document,
                               sensors, "sensors.");
    } catch (const InvalidInput& error) {
      throw InvalidInput(spec + ": " + error.what());
    }
  }
  sensors.validate(control_period);
  return sensors;
}

const char* kSensorsHelp =
    "measurement channel: a JSON/YAML/TOML file with the `sensors` keys of the design "
    "configuration (docs/user-guide.md), or `default` for the realistic defaults (default: "
    "ideal sensing, the exact state)";

ds::ControllerModel controller_for(const ds::Design& design, ds::Compensation compensation) {
  ds::ControllerOptions options;
  options.compensation = compensation;
  return ds::make_controller(design, options);
}

}  // namespace

void register_dualstage_simulate(CLI::App& group) {
  auto* command = group.add_subcommand(
      "simulate",
      "time-domain scenarios (case 1: 5 deg at 0.3 Hz; 2: base 2 deg at 2 Hz; 3: case 2 with "
      "+10% Coulomb friction; experiment: case 2 on the measured truth) on the truth plant");
  struct Args {
    std::string case_name = "all", compensation = "all", design, out, sensors;
    double duration = 0.0, log_interval = 1e-3;
  };
  auto args = std::make_shared<Args>();
  command->add_option("--case", args->case_name, "1, 2, 3, experiment or all (default all)");
  command->add_option("--design,-d", args->design, "design.json from `kestrel dualstage design`")
      ->required();
  command->add_option("--out,-o", args->out, "output directory")->required();
  command->add_option("--compensation", args->compensation,
                      "adaptive (AH), nominal_linear (H-lin), none (H-raw) or all (default all)");
  command->add_option("--duration", args->duration, "seconds (default: the scenario's)");
  command->add_option("--log-interval", args->log_interval,
                      "time-series row every this many seconds (default 1e-3)");
  command->add_option("--sensors", args->sensors, kSensorsHelp);
  command->callback([args] {
    const std::vector<ds::CaseId> cases = parse_cases(args->case_name);
    const std::vector<ds::Compensation> compensations = parse_compensations(args->compensation);
    if (!(args->log_interval > 0.0))
      throw InvalidInput("--log-interval: expected > 0, got " + format_double(args->log_interval));
    if (args->duration < 0.0)
      throw InvalidInput("--duration: expected > 0, got " + format_double(args->duration));
    const ds::Design design = ds::read_design(args->design);
    const ds::SensorSettings sensors = sensors_from_option(args->sensors, design.control_period);

    // Everything is computed before the first file is written; each file is atomic.
    nlohmann::json metrics = {{"format", ds::kMetricsFormat},
                              {"version", ds::kSimulationFormatVersion},
                              {"design", args->design},
                              {"control_period", design.control_period},
                              {"sensors", ds::sensor_settings_to_json(sensors)},
                              {"cases", nlohmann::json::object()}};
    std::vector<std::pair<std::string, std::string>> files;
    for (ds::Compensation compensation : compensations) {
      const ds::ControllerModel controller = controller_for(design, compensation);
      for (ds::CaseId id : cases) {
        ds::Scenario scenario = ds::make_scenario(id, design.nominal, args->duration);
        scenario.log_interval = args->log_interval;
        scenario.sensors = sensors;
        const ds::SimulationResult result = ds::simulate(controller, scenario);
        const std::string name = std::string(ds::to_string(id)) + "_" + ds::to_string(compensation);
        std::cerr << "kestrel dualstage simulate: " << name << ": max |e| "
                  << result.metrics.max_error_deg << " deg, rms " << result.metrics.rms_error_deg
                  << " deg" << (result.metrics.diverged ? " (diverged)" : "") << "\n";
        nlohmann::json entry = ds::metrics_to_json(result.metrics);
        entry["duration"] = scenario.duration;
        entry["series"] = name + ".csv";
        metrics["cases"][ds::to_string(id)][ds::to_string(compensation)] = std::move(entry);
        files.emplace_back(name + ".csv", ds::series_csv(result));
      }
    }
    const std::filesystem::path out = args->out;
    std::filesystem::create_directories(out);
    for (const auto& [name, text] : files) io::write_file_atomically(out / name, text);
    io::write_file_atomically(out / "metrics.json", metrics.dump(2) + "\n");
    std::cout << "wrote " << (out / "metrics.json").string() << " and " << files.size()
              << " time series\n";
  });
}

void register_dualstage_montecarlo(CLI::App& group) {
  auto* command = group.add_subcommand(
      "montecarlo",
      "random truth plants (inertia, motor constants, friction, lens, resonances) within "
      "factor bounds, each simulated in one scenario: on all cores, or across MPI ranks under "
      "mpirun (docs/scale-out.md)");
  struct Args {
    std::string design, out, case_name = "experiment", compensation = "adaptive", fail_runs,
                             sensors;
    std::vector<std::string> bounds;
    int runs = 100, threads = 0;
    std::int64_t stop_after = 0;
    std::uint64_t seed = 1;
    double duration = 0.0, max_error_deg = 0.011;
    bool resume = false;
  };
  auto args = std::make_shared<Args>();
  command->add_option("--design,-d", args->design, "design.json from `kestrel dualstage design`")
      ->required();
  command->add_option("--out,-o", args->out, "output directory")->required();
  command->add_option("--runs,-n", args->runs, "number of draws (default 100)");
  command->add_option("--seed", args->seed, "seed of the draw sequence (default 1)");
  command->add_option("--threads", args->threads,
                      "worker threads (default 0: all cores; under mpirun one per rank)");
  command->add_option("--case", args->case_name, "1, 2, 3 or experiment (default experiment)");
  command->add_option("--compensation", args->compensation,
                      "adaptive, nominal_linear or none (default adaptive)");
  command->add_option("--duration", args->duration, "seconds per draw (default: the scenario's)");
  command->add_option("--max-error-deg", args->max_error_deg,
                      "a draw fails above this max |e| (default 0.011, the paper's AH)");
  command->add_option("--bound", args->bounds,
                      "name=lower:upper factor range of one parameter, repeatable (e.g. "
                      "lens_frequency=0.9:1.1; defaults: docs/dualstage-simulation.md)");
  command->add_option("--sensors", args->sensors, kSensorsHelp);
  command->add_flag("--resume", args->resume,
                    "continue an interrupted campaign from OUT/runs.journal");
  // Test hooks (docs/scale-out.md): make runs throw, or stop a campaign part way.
  command->add_option("--fail-runs", args->fail_runs, "runs that throw, e.g. 7,13 (testing)")
      ->group("Testing");
  command
      ->add_option("--stop-after", args->stop_after,
                   "stop after this many new runs, as if interrupted (testing)")
      ->group("Testing");
  command->callback([args] {
    ds::MonteCarloOptions options;
    const std::vector<ds::CaseId> cases = parse_cases(args->case_name);
    if (cases.size() != 1) throw InvalidInput("--case: expected one case, got 'all'");
    const std::vector<ds::Compensation> compensations = parse_compensations(args->compensation);
    if (compensations.size() != 1)
      throw InvalidInput("--compensation: expected one compensation, got 'all'");
    options.case_id = cases.front();
    options.runs = args->runs;
    options.seed = args->seed;
    options.threads = args->threads;
    options.duration = args->duration;
    options.max_error_limit_deg = args->max_error_deg;
    for (const std::string& spec : args->bounds) ds::set_bound(options.bounds, spec);
    ds::validate(options);
    const std::vector<std::int64_t> fail_list =
        campaign::parse_indices(args->fail_runs, "--fail-runs", options.runs);
    const std::set<std::int64_t> fail_runs(fail_list.begin(), fail_list.end());
    campaign::Session session;  // MPI (under mpirun) and single-threaded BLAS from here on
    const std::string design_text = io::read_file(args->design);
    const ds::Design design = ds::read_design(args->design);
    options.sensors = sensors_from_option(args->sensors, design.control_period);
    const ds::ControllerModel controller = controller_for(design, compensations.front());
    const ds::Scenario scenario =
        ds::make_scenario(options.case_id, design.nominal, options.duration);

    campaign::Task task;
    task.runs = options.runs;
    nlohmann::json header = ds::monte_carlo_options_to_json(options);
    header["compensation"] = ds::to_string(compensations.front());
    header["design_fnv1a"] = fnv1a_hex(design_text);
    task.header = header.dump();
    task.run = [&](std::int64_t i) {
      if (fail_runs.count(i)) throw std::runtime_error("injected failure (--fail-runs)");
      return ds::draw_to_json(ds::run_draw(controller, scenario, options, static_cast<int>(i)))
          .dump();
    };
    task.error_row = [&](std::int64_t i, const std::string& error) {
      return ds::draw_to_json(ds::failed_draw(scenario, options, static_cast<int>(i), error))
          .dump();
    };
    task.check_row = [&](std::int64_t i, const std::string& row) {
      if (ds::draw_from_json(io::parse_json(row), scenario.truth).index != i)
        throw InvalidInput("its index differs from the run's");
    };
    const std::filesystem::path out = args->out;
    campaign::RunnerOptions runner;
    runner.threads = args->threads;
    runner.journal = out / "runs.journal";
    runner.resume = args->resume;
    runner.stop_after = args->stop_after;
    runner.label = "kestrel dualstage montecarlo";
    runner.progress = &std::cerr;

    const campaign::Outcome outcome = campaign::run_campaign(session, task, runner);
    if (!outcome.root) return;
    if (!outcome.complete)
      throw std::runtime_error("stopped after " + std::to_string(outcome.computed) +
                               " new runs (--stop-after): " + runner.journal.string() + " holds " +
                               std::to_string(outcome.resumed + outcome.computed) + " of " +
                               std::to_string(task.runs) + " rows; continue with --resume");
    // The summary is computed from the rows as written, so a resumed campaign (rows read back
    // from the journal) gives the same bytes as an uninterrupted one.
    std::vector<ds::MonteCarloDraw> draws;
    draws.reserve(outcome.rows.size());
    std::string rows_text;
    for (const std::string& row : outcome.rows) {
      draws.push_back(ds::draw_from_json(io::parse_json(row), scenario.truth));
      rows_text += row;
      rows_text += '\n';
    }
    const ds::MonteCarloSummary summary = ds::summarize(std::move(draws));
    const nlohmann::json document = ds::monte_carlo_to_json(summary, options);
    io::write_file_atomically(out / "runs.jsonl", rows_text);
    io::write_file_atomically(out / "montecarlo.json", document.dump(2) + "\n");
    std::filesystem::remove(runner.journal);
    std::cout << summary.runs << " draws, " << summary.failures << " failed; max |e| p50 "
              << summary.max_error_deg.p50 << " deg, p95 " << summary.max_error_deg.p95
              << " deg, worst " << summary.max_error_deg.max << " deg (draw " << summary.worst_index
              << ")\nwrote " << (out / "montecarlo.json").string() << " and "
              << (out / "runs.jsonl").string() << "\n";
  });
}

}  // namespace kestrel::cli
