#include "kestrel/design/dualstage_recipe.hpp"

#include <algorithm>
#include <filesystem>
#include <ostream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "kestrel/design/report.hpp"
#include "kestrel/design/stages.hpp"
#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/controller_codegen.hpp"
#include "kestrel/dualstage/controller_verification.hpp"
#include "kestrel/dualstage/conventional_design.hpp"
#include "kestrel/dualstage/design_io.hpp"
#include "kestrel/dualstage/design_margins.hpp"
#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/dualstage/monte_carlo.hpp"
#include "kestrel/dualstage/parameter_corners.hpp"
#include "kestrel/dualstage/simulation_io.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/json_numbers.hpp"
#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "kestrel/weights/uncertainty.hpp"

namespace kestrel::design {

namespace {

namespace ds = dualstage;
namespace fs = std::filesystem;
using io::number_to_json;
using nlohmann::json;

constexpr int kStages = 6;
constexpr double kTwoPi = 6.283185307179586;
constexpr int kGoldenSteps = 3000;     // 0.3 s of Case 2 at 10 kHz
constexpr int kMaxSeriesPoints = 600;  // per time series in summary.json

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
json stage_frequency_data(const std::vector<fs::path>& files, const weights::FrfCsvOptions& csv,
                          const lti::StateSpace& nominal,
                          double input_gain, const lti::StateSpace& W1, double rho,
                          const ds::StageWeight& stage) {
  if (files.empty()) return nullptr;
  const std::vector<lti::FrequencyResponse> runs = ds::read_measured_runs(files, csv);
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
  return {{"gimbal", stage_frequency_data(config.weights.gimbal_frf, config.weights.frf_csv, gimbal,
                                          gimbal_gain,
                                          lti::select(report.design.W1, {0}, {0}),
                                          report.rho_gimbal, report.gimbal_weight)},
          {"lens", stage_frequency_data(config.weights.lens_frf, config.weights.frf_csv, lens,
                                        lens_gain,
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
           cases["case1"]["conventional"]["max_error_deg"]),
       row("case 2 max |e|, AH", "deg", 0.012, cases["case2"]["adaptive"]["max_error_deg"]),
       row("case 2 max |e|, conventional", "deg", 0.042,
           cases["case2"]["conventional"]["max_error_deg"]),
       row("experiment max |e|, AH", "deg", 0.012,
           cases["experiment"]["adaptive"]["max_error_deg"]),
       row("experiment max |e|, conventional", "deg", 0.041,
           cases["experiment"]["conventional"]["max_error_deg"]),
       row("conventional overall bandwidth", "Hz", 104.0,
           summary["conventional"]["overall_bandwidth_hz"])});
}

// One verification check in summary["checks"] (a failed one is an error unless
// --allow-unverified); a divergence check is recorded once, at its first failure.
void add_check(json& summary, const std::string& name, bool passed, const std::string& message) {
  if (!summary.contains("checks")) summary["checks"] = json::array();
  for (const json& check : summary["checks"])
    if (check["name"] == name) return;
  summary["checks"].push_back({{"name", name}, {"passed", passed}, {"message", message}});
}

json conventional_summary(const ds::ConventionalDesign& c) {
  return {{"rho_gimbal", c.rho_gimbal},
          {"rho_lens", c.rho_lens},
          {"gamma_opt", c.design.gamma_opt},
          {"coarse_bandwidth_hz", c.closed_loop.coarse_bandwidth_hz},
          {"overall_bandwidth_hz", c.closed_loop.overall_bandwidth_hz},
          {"target_bandwidth_hz", c.target_bandwidth_hz},
          {"target_reached", c.target_reached},
          {"bandwidth_jump_hz", json::array({c.upper_branch_hz, c.lower_branch_hz})},
          {"peak_sensitivity", c.closed_loop.peak_sensitivity},
          {"peak_complementary", c.closed_loop.peak_complementary},
          {"max_real_pole", c.closed_loop.max_real_pole}};
}

// Loop-at-a-time and multi-loop margins at the plant inputs of the AH design's linear loop
// (H-lin, which equals the AH loop at nominal estimates): the top-level gimbal / lens /
// multiloop entries are those of the measured model; "nominal", "measured" and "sampled" (the
// measured model seen by the implemented controller: ZOH at Ts and its one-period computation
// delay) in full.
json design_margins(const ds::DesignConfig& config, const ds::DesignReport& report) {
  const ds::Design& d = report.design;
  const ds::Compensation c = ds::Compensation::nominal_linear;
  const lti::StateSpace measured = ds::measured_stages(d.nominal, config.measured);
  const int delay = config.sensors.ideal ? 0 : config.sensors.computation_delay;
  const json on_measured = ds::margins_to_json(ds::input_loop_margins(d, c, measured));
  json out = on_measured;
  out["model"] = "measured";
  out["nominal"] = ds::margins_to_json(ds::input_loop_margins(d, c, ds::nominal_stages(d.nominal)));
  out["measured"] = on_measured;
  out["sampled"] =
      ds::margins_to_json(ds::input_loop_margins(d, c, measured, d.control_period, delay));
  return out;
}

}  // namespace

void validate(const DualStageRunOptions& options) {
  if (options.runs < 1) throw_invalid("--runs", "expected >= 1, got " + std::to_string(options.runs));
  ds::MonteCarloBounds checked;  // bad --bound values fail before any stage runs
  for (const std::string& spec : options.bounds) ds::set_bound(checked, spec);
  if (options.duration < 0.0)
    throw_invalid("--duration", "expected > 0, got " + format_double(options.duration));
}

json run_dualstage_recipe(const DualStageRunOptions& options, const fs::path& out,
                          std::ostream* progress) {
  validate(options);
  const StageRunner stages(kStages, progress);
  json summary = {{"format", kSummaryFormat},
                  {"version", 1},
                  {"config", options.config.filename().string()},
                  {"checks", json::array()}};

  ds::DesignConfig config;
  ds::DesignReport report;
  ds::ConventionalDesign conventional;
  stages.run(1, "design", [&] {
    config = ds::read_config(options.config);
    report = ds::design_dualstage(config);
    config.sensors.validate(report.design.control_period);  // bandwidths below Nyquist
    conventional = ds::design_conventional(config, report);
    summary["conventional"] = conventional_summary(conventional);
    summary["margins"] = design_margins(config, report);
    const json& sampled = summary["margins"]["sampled"];
    add_check(summary, "sampled_loop", sampled["stable"].get<bool>(),
              "the measured model under the implemented controller (ZOH at Ts = " +
                  format_double(report.design.control_period) + " s, " +
                  std::to_string(sampled["delay_samples"].get<int>()) +
                  " period(s) of computation delay) has closed-loop spectral radius " +
                  format_double(sampled["spectral_radius"].get<double>()));
    const json design_summary = ds::design_summary(report);
    ds::write_design_directory(out / "design", report, design_summary);
    io::write_file_atomically(out / "design" / "config.json",
                              ds::config_to_json(config).dump(2) + "\n");
    summary["design"] = design_summary;
    summary["frequency"] = frequency_data(config, report);
  });

  const std::vector<ds::CaseId> cases = {ds::CaseId::case1, ds::CaseId::case2, ds::CaseId::case3,
                                         ds::CaseId::experiment};
  // The four controllers of the comparison: AH, H-lin and H-raw share K; the conventional one
  // has its own (designed on the uncompensated plant) and runs uncompensated.
  const std::vector<std::string> controllers = {"adaptive", "nominal_linear", "none",
                                                "conventional"};
  auto controller_for = [&](const std::string& name) {
    ds::ControllerOptions controller_options;
    if (name == "conventional") {
      controller_options.compensation = ds::Compensation::none;
      return ds::make_controller(conventional.design, controller_options);
    }
    controller_options.compensation = ds::compensation_from_string(name);
    return ds::make_controller(report.design, controller_options);
  };
  json metrics = {{"format", ds::kMetricsFormat},
                  {"version", ds::kSimulationFormatVersion},
                  {"design", "../design/design.json"},
                  {"control_period", report.design.control_period},
                  {"sensors", ds::sensor_settings_to_json(config.sensors)},
                  {"cases", json::object()},
                  {"ideal", json::object()}};
  // "cases": the configuration's measurement channel (the headline); "ideal": the exact state,
  // no delay, no quantization (the bound), each with the four controllers.
  for (const bool ideal : {false, true})
    for (ds::CaseId id : cases)
      for (const std::string& controller : controllers) {
        const std::string name = std::string(ds::to_string(id)) + "_" + controller;
        const std::string label = ideal ? "ideal " + name : name;
        stages.run(2, "simulate " + label, [&] {
          ds::Scenario scenario = ds::make_scenario(id, report.design.nominal, options.duration);
          scenario.sensors = ideal ? ds::ideal_sensors() : config.sensors;
          if (ideal) scenario.log_interval = 0.0;
          const ds::SimulationResult result = ds::simulate(controller_for(controller), scenario);
          if (!ideal && controller == "adaptive" && result.metrics.diverged)
            add_check(summary, "divergence", false,
                      "AH diverged in " + name +
                          " at t = " + format_double(result.metrics.diverged_at) + " s");
          json entry = ds::metrics_to_json(result.metrics);
          entry["duration"] = scenario.duration;
          if (ideal) {
            metrics["ideal"][ds::to_string(id)][controller] = entry;
            summary["simulation_ideal"][ds::to_string(id)][controller] = entry;
            return;
          }
          entry["series"] = name + ".csv";
          metrics["cases"][ds::to_string(id)][controller] = entry;
          entry["coulomb_truth"] = scenario.truth.plant.gimbal.theta_y2();
          entry["time_series"] = decimated_series(result);
          summary["simulation"][ds::to_string(id)][controller] = entry;
          fs::create_directories(out / "simulation");
          io::write_file_atomically(out / "simulation" / (name + ".csv"), ds::series_csv(result));
        });
      }
  add_check(summary, "divergence", true, "no AH case diverged with the measurement channel");
  stages.run(2, "simulation/metrics.json", [&] {
    io::write_file_atomically(out / "simulation" / "metrics.json", metrics.dump(2) + "\n");
  });

  stages.run(3, "monte-carlo (" + std::to_string(options.runs) + " runs)", [&] {
    ds::MonteCarloOptions mc_options;
    mc_options.runs = options.runs;
    for (const std::string& spec : options.bounds) ds::set_bound(mc_options.bounds, spec);
    mc_options.duration = options.duration;
    mc_options.sensors = config.sensors;
    const ds::MonteCarloSummary mc =
        ds::run_monte_carlo(controller_for("adaptive"), report.design.nominal, mc_options);
    json document = ds::monte_carlo_to_json(mc, mc_options);
    std::string rows;  // runs.jsonl, which montecarlo.json refers to (as dualstage montecarlo)
    for (const ds::MonteCarloDraw& draw : mc.draws) rows += ds::draw_to_json(draw).dump() + "\n";
    fs::create_directories(out / "montecarlo");
    io::write_file_atomically(out / "montecarlo" / "runs.jsonl", rows);
    io::write_file_atomically(out / "montecarlo" / "montecarlo.json", document.dump(2) + "\n");
    json max_errors = json::array();
    for (const auto& draw : mc.draws) max_errors.push_back(draw.metrics.max_error_deg);
    int diverged = 0, saturated = 0;
    for (const auto& draw : mc.draws) {
      diverged += draw.metrics.diverged || draw.failure.rfind("simulation failed", 0) == 0;
      saturated += draw.failure.rfind("saturated", 0) == 0;
    }
    add_check(summary, "montecarlo_divergence", diverged == 0,
              std::to_string(diverged) + " of " + std::to_string(mc.runs) +
                  " Monte-Carlo draws diverged or failed to run");
    add_check(summary, "montecarlo_saturation", saturated == 0,
              std::to_string(saturated) + " of " + std::to_string(mc.runs) +
                  " Monte-Carlo draws at an amplifier limit in more than " +
                  format_double(mc_options.max_saturated_fraction) + " of the steps");
    const ds::CornerCheck corners =
        ds::check_parameter_corners(report.design, config.measured, mc_options.bounds);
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
                              {"sensors", config.sensors.ideal ? "ideal" : "measured"},
                              {"seed", mc_options.seed},
                              {"case", ds::to_string(mc_options.case_id)},
                              {"limit_deg", mc_options.max_error_limit_deg},
                              {"max_error_deg", ds::distribution_to_json(mc.max_error_deg)},
                              {"draw_max_error_deg", max_errors}};
  });

  stages.run(4, "controller (generate, compile, replay)", [&] {
    const ds::ControllerModel model = controller_for("adaptive");
    codegen::ModuleOptions module_options;
    module_options.name = "kestrel_controller";
    module_options.name_space = "kestrel_generated";
    const codegen::GeneratedModule module = ds::generate_controller_module(model, module_options);
    fs::create_directories(out / "controller");
    io::write_file_atomically(out / "controller" / module.header_name, module.header);
    io::write_file_atomically(out / "controller" / module.source_name, module.source);
    json entry = {{"compensation", "adaptive"},
                  {"header", module.header_name},
                  {"source", module.source_name},
                  {"multiply_adds", module.multiply_adds}};
    const std::string cxx = options.skip_compile ? "" : ds::find_cxx_compiler();
    if (cxx.empty()) {
      entry["verification"] = {
          {"status", "skipped"},
          {"reason", options.skip_compile ? "--skip-compile" : "no C++ compiler ($CXX or c++)"}};
      if (stages.progress() != nullptr)
        *stages.progress() << "    skipped the compile and replay: "
                           << entry["verification"]["reason"].get<std::string>() << "\n";
    } else {
      const ds::Scenario scenario = ds::make_scenario(ds::CaseId::case2, report.design.nominal);
      const std::vector<double> inputs = ds::record_closed_loop(model, scenario, kGoldenSteps);
      const ds::VerificationResult result = ds::verify_generated_controller(
          model, module, module_options.name_space, inputs, out / "controller" / "verify", cxx);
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

  stages.run(5, "summary.json", [&] {
    summary["paper"] = paper_comparison(summary);
    io::write_file_atomically(out / "summary.json", summary.dump(1) + "\n");
  });

  stages.run(6, "report.html", [&] {
    const std::string gnuplot = find_gnuplot();
    if (gnuplot.empty())
      throw std::runtime_error("gnuplot is not on PATH (Debian: apt-get install gnuplot-nox)");
    // The report sees only what summary.json holds.
    write_design_report(io::parse_json(io::read_file(out / "summary.json")), out, gnuplot);
  });
  if (!options.allow_unverified)
    for (const json& check : summary["checks"])
      if (!check["passed"].get<bool>())
        throw std::runtime_error("check " + check["name"].get<std::string>() +
                                 " failed: " + check["message"].get<std::string>() +
                                 " (--allow-unverified keeps the outputs)");
  return summary;
}

std::string summary_line(const json& summary) {
  const json& loop = summary["design"]["closed_loop"];
  const json& case2 = summary["simulation"]["case2"];
  std::ostringstream os;
  os << "bandwidths " << loop["coarse_bandwidth_hz"].get<double>() << " Hz coarse, "
     << loop["overall_bandwidth_hz"].get<double>() << " Hz overall; case 2 max |e| "
     << case2["adaptive"]["max_error_deg"].get<double>() << " deg AH, "
     << case2["conventional"]["max_error_deg"].get<double>() << " deg conventional ("
     << (summary["monte_carlo"]["sensors"] == "ideal" ? "ideal sensing" : "sensors") << "); "
     << "Monte-Carlo " << summary["monte_carlo"]["failures"].get<int>() << "/"
     << summary["monte_carlo"]["runs"].get<int>() << " failed; controller "
     << summary["controller"]["verification"]["status"].get<std::string>();
  return os.str();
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


}  // namespace kestrel::design
