// kestrel design: the whole method in one command, from the measured FRFs to verified controller
// source and a report: design (weights, gamma-iteration, checks), the paper's time-domain cases
// AH vs conventional (H-lin), a Monte-Carlo run, the generated controller compiled and replayed
// bit for bit against the library, DIR/summary.json and DIR/report.html (docs/design-command.md).
#include <filesystem>
#include <functional>
#include <iostream>
#include <set>

#include "cli_support.hpp"
#include "design_report.hpp"
#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/controller_codegen.hpp"
#include "kestrel/dualstage/controller_verification.hpp"
#include "kestrel/dualstage/design_io.hpp"
#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/dualstage/monte_carlo.hpp"
#include "kestrel/dualstage/parameter_corners.hpp"
#include "kestrel/dualstage/simulation_io.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/staged_directory.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "kestrel/weights/uncertainty.hpp"

namespace kestrel::cli {

namespace {

namespace ds = dualstage;
namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kStages = 6;
constexpr double kTwoPi = 6.283185307179586;
constexpr int kGoldenSteps = 3000;     // 0.3 s of Case 2 at 10 kHz
constexpr int kMaxSeriesPoints = 600;  // per time series in summary.json
constexpr const char* kSummaryFormat = "kestrel-design-summary";

struct DesignArgs {
  std::string config, out = "out/design";
  int runs = 20;
  double duration = 0.0;
  bool skip_compile = false;
  std::vector<std::string> bounds;  // Monte-Carlo factor ranges, "name=lower:upper"
};

// Runs one stage: progress line on stderr, and any failure becomes one line naming the stage.
void stage(int index, const std::string& name, const std::function<void()>& work) {
  std::cerr << "[" << index << "/" << kStages << "] " << name << " ...\n";
  try {
    work();
  } catch (const std::exception& e) {
    throw std::runtime_error("stage " + std::to_string(index) + "/" + std::to_string(kStages) +
                             " (" + name + ") failed: " + e.what());
  }
}

json vector_json(const Vector& v) {
  json out = json::array();
  for (Index k = 0; k < v.size(); ++k) out.push_back(number_to_json(v(k)));
  return out;
}

// |H| of the first channel at w (rad/s).
Vector magnitude(const lti::StateSpace& sys, const Vector& w) {
  const lti::FrequencyResponse response = lti::frequency_response(sys, w);
  Vector out(w.size());
  for (Index k = 0; k < w.size(); ++k) out(k) = std::abs(response.at(k)(0, 0));
  return out;
}

// The measured runs against the nominal angle channel, the additive radius in v units (as the
// weights floor computes it) and |W1| (rho included) on the measured grid.
json stage_frequency_data(const std::vector<fs::path>& files, const lti::StateSpace& nominal,
                          double input_gain, const lti::StateSpace& W1, double rho,
                          const ds::StageWeight& stage) {
  if (files.empty()) return nullptr;
  std::vector<lti::FrequencyResponse> runs;
  for (const auto& path : files) runs.push_back(weights::read_frf_csv(path));
  runs = weights::combine_measurements(runs).measurements;
  const Vector w = runs.front().frequencies();
  const weights::UncertaintyRadius radius = weights::uncertainty_radius(runs, nominal);
  json out = {{"freq_hz", vector_json(w / kTwoPi)},
              {"nominal", vector_json(magnitude(nominal, w))},
              {"radius", vector_json(radius.radius / input_gain)},
              {"W1_over_rho", vector_json(magnitude(W1, w) / rho)},
              {"runs", json::array()}};
  for (const auto& run : runs) {
    Vector m(w.size());
    for (Index k = 0; k < w.size(); ++k) m(k) = std::abs(run.at(k)(0, 0));
    out["runs"].push_back(vector_json(m));
  }
  // The curve the fit was certified against (held flat outside the fit band).
  if (stage.fit && stage.fit_target.size() == w.size())
    out["fit_target"] = vector_json(stage.fit_target);
  return out;
}

json frequency_data(const ds::DesignConfig& config, const ds::DesignReport& report) {
  const lti::StateSpace gimbal =
      lti::select(ds::gimbal_nominal_model(config.nominal.gimbal), {0}, {0});
  const lti::StateSpace lens = lti::select(ds::lens_nominal_model(config.nominal.lens), {0}, {0});
  const double gimbal_gain = config.nominal.gimbal.theta_yu();
  const double lens_gain = config.nominal.lens.los_gain * config.nominal.lens.theta_fu();
  const ds::ClosedLoopAnalysis& loop = report.closed_loop;
  const Vector w = loop.frequencies_hz * kTwoPi;
  return {{"gimbal", stage_frequency_data(config.weights.gimbal_frf, gimbal, gimbal_gain,
                                          lti::select(report.design.W1, {0}, {0}),
                                          report.rho_gimbal, report.gimbal_weight)},
          {"lens", stage_frequency_data(config.weights.lens_frf, lens, lens_gain,
                                        lti::select(report.design.W1, {1}, {1}), report.rho_lens,
                                        report.lens_weight)},
          {"closed_loop",
           {{"freq_hz", vector_json(loop.frequencies_hz)},
            {"coarse", vector_json(loop.coarse)},
            {"overall", vector_json(loop.overall)},
            {"sensitivity", vector_json(loop.sensitivity)},
            {"inverse_W2", vector_json(magnitude(report.design.W2, w).cwiseInverse())}}}};
}

// Every n-th row of columns t, e (deg) and th_y2 of a series, at most kMaxSeriesPoints rows.
json decimated_series(const ds::SimulationResult& result) {
  const Index rows = result.series.rows();
  const Index every = std::max<Index>(1, (rows + kMaxSeriesPoints - 1) / kMaxSeriesPoints);
  auto column = [&](const char* name) {
    const auto it = std::find(result.header.begin(), result.header.end(), name);
    return static_cast<Index>(it - result.header.begin());
  };
  const Index t = column("t"), e = column("e"), c = column("th_y2");
  json out = {{"t", json::array()}, {"e_deg", json::array()}, {"theta_y2", json::array()}};
  for (Index k = 0; k < rows; k += every) {
    out["t"].push_back(result.series(k, t));
    out["e_deg"].push_back(number_to_json(result.series(k, e) * 180.0 / 3.141592653589793));
    out["theta_y2"].push_back(number_to_json(result.series(k, c)));
  }
  return out;
}

json paper_comparison(const json& summary) {
  auto row = [](const char* quantity, const char* unit, double paper, const json& kestrel) {
    return json{{"quantity", quantity}, {"unit", unit}, {"paper", paper}, {"kestrel", kestrel}};
  };
  const json& design = summary["design"]["closed_loop"];
  const json& cases = summary["simulation"];
  return json::array(
      {row("coarse bandwidth", "Hz", 27.0, design["coarse_bandwidth_hz"]),
       row("overall bandwidth", "Hz", 104.0, design["overall_bandwidth_hz"]),
       row("case 1 max |e|, AH", "deg", 0.011, cases["case1"]["adaptive"]["max_error_deg"]),
       row("case 1 max |e|, conventional", "deg", 0.041,
           cases["case1"]["nominal_linear"]["max_error_deg"]),
       row("case 2 max |e|, AH", "deg", 0.012, cases["case2"]["adaptive"]["max_error_deg"]),
       row("case 2 max |e|, conventional", "deg", 0.042,
           cases["case2"]["nominal_linear"]["max_error_deg"])});
}

// A directory `kestrel design` wrote before it kept a manifest: its summary.json, and nothing at
// the top beyond what a run writes. Such a directory may be replaced (io::StagedDirectory).
bool is_earlier_design_output(const fs::path& dir) {
  static const std::set<std::string> kEntries = {
      "design", "simulation", "montecarlo", "controller", "report", "summary.json", "report.html"};
  for (const auto& entry : fs::directory_iterator(dir))
    if (kEntries.count(entry.path().filename().string()) == 0) return false;
  try {
    const json summary = io::parse_json(io::read_file(dir / "summary.json"));
    return summary.is_object() && summary.value("format", "") == kSummaryFormat;
  } catch (const std::exception&) {
    return false;
  }
}

void run_design(const DesignArgs& args) {
  if (args.runs < 1) throw_invalid("--runs", "expected >= 1, got " + std::to_string(args.runs));
  ds::MonteCarloBounds checked;  // bad --bound values fail before any stage runs
  for (const std::string& spec : args.bounds) ds::set_bound(checked, spec);
  if (args.duration < 0.0)
    throw_invalid("--duration", "expected > 0, got " + format_double(args.duration));
  // The run is written beside DIR and takes its place only once complete: a failed or
  // interrupted run leaves the previous DIR as it was, and no file of an earlier run survives.
  io::StagedDirectory run_directory(args.out, is_earlier_design_output);
  const fs::path out = run_directory.path();
  const fs::path config_path = args.config.empty()
                                   ? fs::path(KESTREL_DATA_DIR) / "dualstage" / "default.json"
                                   : fs::path(args.config);
  json summary = {
      {"format", kSummaryFormat}, {"version", 1}, {"config", config_path.filename().string()}};

  ds::DesignConfig config;
  ds::DesignReport report;
  stage(1, "design", [&] {
    config = ds::read_config(config_path);
    report = ds::design_dualstage(config);
    const json design_summary = ds::design_summary(report);
    ds::write_design_directory(out / "design", report, design_summary);
    io::write_file_atomically(out / "design" / "config.json",
                              ds::config_to_json(config).dump(2) + "\n");
    summary["design"] = design_summary;
    summary["frequency"] = frequency_data(config, report);
  });

  const std::vector<ds::CaseId> cases = {ds::CaseId::case1, ds::CaseId::case2, ds::CaseId::case3,
                                         ds::CaseId::experiment};
  const std::vector<ds::Compensation> compensations = {ds::Compensation::adaptive,
                                                       ds::Compensation::nominal_linear};
  auto controller_for = [&](ds::Compensation compensation) {
    ds::ControllerOptions options;
    options.compensation = compensation;
    return ds::make_controller(report.design, options);
  };
  json metrics = {{"format", ds::kMetricsFormat},
                  {"version", ds::kSimulationFormatVersion},
                  {"design", "../design/design.json"},
                  {"control_period", report.design.control_period},
                  {"cases", json::object()}};
  for (ds::CaseId id : cases)
    for (ds::Compensation compensation : compensations) {
      const std::string name = std::string(ds::to_string(id)) + "_" + ds::to_string(compensation);
      stage(2, "simulate " + name, [&] {
        const ds::Scenario scenario = ds::make_scenario(id, report.design.nominal, args.duration);
        const ds::SimulationResult result = ds::simulate(controller_for(compensation), scenario);
        json entry = ds::metrics_to_json(result.metrics);
        entry["duration"] = scenario.duration;
        entry["series"] = name + ".csv";
        metrics["cases"][ds::to_string(id)][ds::to_string(compensation)] = entry;
        entry["coulomb_truth"] = scenario.truth.plant.gimbal.theta_y2();
        entry["time_series"] = decimated_series(result);
        summary["simulation"][ds::to_string(id)][ds::to_string(compensation)] = entry;
        fs::create_directories(out / "simulation");
        io::write_file_atomically(out / "simulation" / (name + ".csv"), ds::series_csv(result));
      });
    }
  stage(2, "simulation/metrics.json", [&] {
    io::write_file_atomically(out / "simulation" / "metrics.json", metrics.dump(2) + "\n");
  });

  stage(3, "monte-carlo (" + std::to_string(args.runs) + " runs)", [&] {
    ds::MonteCarloOptions options;
    options.runs = args.runs;
    for (const std::string& spec : args.bounds) ds::set_bound(options.bounds, spec);
    options.duration = args.duration;
    const ds::MonteCarloSummary mc = ds::run_monte_carlo(controller_for(ds::Compensation::adaptive),
                                                         report.design.nominal, options);
    json document = ds::monte_carlo_to_json(mc, options);
    std::string rows;  // runs.jsonl, which montecarlo.json refers to (as dualstage montecarlo)
    for (const ds::MonteCarloDraw& draw : mc.draws) rows += ds::draw_to_json(draw).dump() + "\n";
    fs::create_directories(out / "montecarlo");
    io::write_file_atomically(out / "montecarlo" / "runs.jsonl", rows);
    io::write_file_atomically(out / "montecarlo" / "montecarlo.json", document.dump(2) + "\n");
    json max_errors = json::array();
    for (const auto& draw : mc.draws) max_errors.push_back(draw.metrics.max_error_deg);
    const ds::CornerCheck corners =
        ds::check_parameter_corners(report.design, config.measured, options.bounds);
    json worst = json::object();
    for (std::size_t k = 0; k < corners.parameters.size(); ++k)
      worst[corners.parameters[k]] = corners.worst.factors[k];
    summary["monte_carlo"] = {{"runs", mc.runs},
                              {"corners",
                               {{"tested", corners.corners},
                                {"unstable", corners.unstable},
                                {"worst_max_real_pole", corners.worst.max_real_pole},
                                {"worst_factors", std::move(worst)}}},
                              {"failures", mc.failures},
                              {"seed", options.seed},
                              {"case", ds::to_string(options.case_id)},
                              {"limit_deg", options.max_error_limit_deg},
                              {"max_error_deg", ds::distribution_to_json(mc.max_error_deg)},
                              {"draw_max_error_deg", max_errors}};
  });

  stage(4, "controller (generate, compile, replay)", [&] {
    const ds::ControllerModel model = controller_for(ds::Compensation::adaptive);
    codegen::ModuleOptions options;
    options.name = "kestrel_controller";
    options.name_space = "kestrel_generated";
    const codegen::GeneratedModule module = ds::generate_controller_module(model, options);
    fs::create_directories(out / "controller");
    io::write_file_atomically(out / "controller" / module.header_name, module.header);
    io::write_file_atomically(out / "controller" / module.source_name, module.source);
    json entry = {{"compensation", "adaptive"},
                  {"header", module.header_name},
                  {"source", module.source_name},
                  {"multiply_adds", module.multiply_adds}};
    const std::string cxx = args.skip_compile ? "" : ds::find_cxx_compiler();
    if (cxx.empty()) {
      entry["verification"] = {
          {"status", "skipped"},
          {"reason", args.skip_compile ? "--skip-compile" : "no C++ compiler ($CXX or c++)"}};
      std::cerr << "    skipped the compile and replay: "
                << entry["verification"]["reason"].get<std::string>() << "\n";
    } else {
      const ds::Scenario scenario = ds::make_scenario(ds::CaseId::case2, report.design.nominal);
      const std::vector<double> inputs = ds::record_closed_loop(model, scenario, kGoldenSteps);
      const ds::VerificationResult result = ds::verify_generated_controller(
          model, module, options.name_space, inputs, out / "controller" / "verify", cxx);
      if (!result.passed())
        throw std::runtime_error("the generated controller is not bit-exact: " + result.message);
      entry["verification"] = {{"status", "passed"},
                               {"golden_case", "case2"},
                               {"steps", result.steps},
                               {"mismatches", result.mismatches},
                               {"max_abs_difference", result.max_abs_difference}};
    }
    summary["controller"] = entry;
  });

  stage(5, "summary.json", [&] {
    summary["paper"] = paper_comparison(summary);
    io::write_file_atomically(out / "summary.json", summary.dump(1) + "\n");
  });

  stage(6, "report.html", [&] {
    const std::string gnuplot = find_gnuplot();
    if (gnuplot.empty())
      throw std::runtime_error("gnuplot is not on PATH (Debian: apt-get install gnuplot-nox)");
    // The report sees only what summary.json holds.
    write_design_report(io::parse_json(io::read_file(out / "summary.json")), out, gnuplot);
  });
  run_directory.commit();
  const fs::path shown = args.out;
  const json& loop = summary["design"]["closed_loop"];
  const json& case2 = summary["simulation"]["case2"];
  std::cout << "bandwidths " << loop["coarse_bandwidth_hz"].get<double>() << " Hz coarse, "
            << loop["overall_bandwidth_hz"].get<double>() << " Hz overall; case 2 max |e| "
            << case2["adaptive"]["max_error_deg"].get<double>() << " deg AH, "
            << case2["nominal_linear"]["max_error_deg"].get<double>() << " deg H-lin; "
            << "Monte-Carlo " << summary["monte_carlo"]["failures"].get<int>() << "/" << args.runs
            << " failed; controller "
            << summary["controller"]["verification"]["status"].get<std::string>() << "\nwrote "
            << (shown / "report.html").string() << " and " << (shown / "summary.json").string()
            << "\n";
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
                      "design configuration, JSON, YAML or TOML by extension (default: "
                      "data/dualstage/default.json)");
  command->add_option("--out,-o", args->out, "output directory (default out/design)");
  command->add_option("--runs,-n", args->runs, "Monte-Carlo draws (default 20)");
  command->add_option("--bound", args->bounds,
                      "Monte-Carlo factor range name=lower:upper, repeatable (as in `dualstage "
                      "montecarlo --bound`)");
  command->add_option("--duration", args->duration,
                      "seconds per simulation and draw (default: each scenario's)");
  command->add_flag("--skip-compile", args->skip_compile,
                    "generate the controller source but do not compile and replay it");
  command->callback([args] { run_design(*args); });
}

}  // namespace kestrel::cli
