#include "kestrel/design/loop_recipe.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "kestrel/codegen/state_space_module.hpp"
#include "kestrel/design/report.hpp"
#include "kestrel/design/stages.hpp"
#include "kestrel/dualstage/controller_verification.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/json_numbers.hpp"
#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/discretization.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/gramians.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/mixed_sensitivity.hpp"
#include "kestrel/lti/transfer_function.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "kestrel/weights/frf_sanity.hpp"
#include "kestrel/weights/uncertainty.hpp"

namespace kestrel::design {

namespace {

namespace fs = std::filesystem;
using io::number_to_json;
using nlohmann::json;

constexpr int kStages = 8;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr Index kDenseGridPoints = 3000;  // the nominal checks' log grid up to Nyquist
constexpr double kCoverageFactor = 3.0;   // the data must reach 3 x the crossover
constexpr int kGoldenSteps = 4000;
constexpr const char* kModuleName = "loop_controller";
constexpr const char* kModuleNamespace = "kestrel_generated";
// A radius of exactly 0 (a run equal to the nominal) has no logarithm: it is floored at this
// fraction of the largest radius, which only raises W1.
constexpr double kRadiusFloor = 1e-6;
constexpr double kBalancedTruncation = 1e-12;

std::string number_text(double value, int digits = 4) {
  std::ostringstream out;
  out.precision(digits);
  out << value;
  return out.str();
}

json vector_json(const Vector& v) {
  json out = json::array();
  for (Index k = 0; k < v.size(); ++k) out.push_back(number_to_json(v(k)));
  return out;
}

ComplexVector siso_response(const lti::StateSpace& sys, const Vector& w) {
  const lti::FrequencyResponse response = lti::frequency_response(sys, w);
  ComplexVector out(w.size());
  for (Index k = 0; k < w.size(); ++k) out(k) = response.at(k)(0, 0);
  return out;
}

ComplexVector implemented_response(const lti::StateSpace& discrete, const Vector& w, Index delay) {
  const std::vector<ComplexMatrix> K = lti::implemented_controller_response(discrete, w, delay);
  ComplexVector out(w.size());
  for (Index k = 0; k < w.size(); ++k) out(k) = K[static_cast<std::size_t>(k)](0, 0);
  return out;
}

// A response restricted to w > 0 (the weight fit and the log grids need it).
lti::FrequencyResponse without_dc(const lti::FrequencyResponse& data) {
  if (data.frequencies()(0) > 0.0) return data;
  const Index n = data.num_frequencies() - 1;
  std::vector<ComplexMatrix> response(data.response().begin() + 1, data.response().end());
  std::vector<Matrix> coherence;
  if (data.has_coherence()) coherence.assign(data.coherence().begin() + 1, data.coherence().end());
  return lti::FrequencyResponse(data.frequencies().tail(n), std::move(response),
                                std::move(coherence), data.channels());
}

void require_siso_continuous(const lti::StateSpace& model, const std::string& what) {
  if (model.num_inputs() != 1 || model.num_outputs() != 1)
    throw InvalidInput(what + ": expected a SISO model (1 input, 1 output), got " +
                       std::to_string(model.num_outputs()) + " x " +
                       std::to_string(model.num_inputs()));
  if (model.is_discrete())
    throw InvalidInput(what + ": expected a continuous model, got sample time " +
                       number_text(model.sample_time()));
}

// The closed-loop quantities of the nominal with the implemented controller on a grid.
struct NominalLoop {
  Vector w;
  ComplexVector G, K, S;
};

NominalLoop nominal_loop(const lti::StateSpace& nominal, const lti::StateSpace& discrete,
                         Index delay, const Vector& w) {
  NominalLoop loop{w, siso_response(nominal, w), implemented_response(discrete, w, delay), {}};
  loop.S = (ComplexVector::Ones(w.size()) + loop.G.cwiseProduct(loop.K)).cwiseInverse();
  return loop;
}

// The measured grid and a dense log grid from its first point to the Nyquist frequency.
Vector check_grid(const Vector& measured, double sample_time) {
  const double nyquist = std::numbers::pi / sample_time;
  const double low = measured(0);
  Vector dense = lti::log_frequency_grid(low, std::max(nyquist, measured(measured.size() - 1)),
                                         kDenseGridPoints);
  std::vector<double> all(measured.data(), measured.data() + measured.size());
  all.insert(all.end(), dense.data(), dense.data() + dense.size());
  std::sort(all.begin(), all.end());
  all.erase(std::unique(all.begin(), all.end()), all.end());
  return Eigen::Map<Vector>(all.data(), static_cast<Index>(all.size()));
}

double spectral_radius(const lti::StateSpace& sys) {
  if (sys.num_states() == 0) return 0.0;
  return lti::sorted_eigenvalues(sys.A()).cwiseAbs().maxCoeff();
}

json margins_json(double gain_db, double phase_deg, const lti::DiskMargin& disk) {
  return {{"gain_db", number_to_json(gain_db)},
          {"phase_deg", number_to_json(phase_deg)},
          {"disk",
           {{"alpha", number_to_json(disk.alpha)},
            {"gain_db", number_to_json(disk.gain_db)},
            {"phase_deg", number_to_json(disk.phase_deg)},
            {"frequency_hz", number_to_json(disk.frequency / kTwoPi)}}}};
}

// Smaller |GM| is worse; a NaN never wins.
bool worse_gain(double candidate, double current) {
  return std::abs(candidate) < std::abs(current);
}

std::string driver_source() {
  const std::string n = kModuleName;
  std::ostringstream s;
  s << "#include \"" << n << ".hpp\"\n#include <cstdio>\nusing namespace " << kModuleNamespace
    << ";\nint main() {\n"
    << "  std::FILE* in = std::fopen(\"inputs.bin\", \"rb\");\n"
    << "  std::FILE* out = std::fopen(\"outputs.bin\", \"wb\");\n"
    << "  if (!in || !out) return 3;\n"
    << "  " << n << "_state s{};\n  " << n << "_init(" << n << "_default_params, s);\n"
    << "  double e[1], u[1];\n"
    << "  while (std::fread(e, sizeof(double), 1, in) == 1) {\n"
    << "    const double row[2] = {double(int(" << n << "_step(" << n
    << "_default_params, s, e, u))), u[0]};\n"
    << "    std::fwrite(row, sizeof(double), 2, out);\n  }\n"
    << "  std::fclose(in);\n  std::fclose(out);\n  return 0;\n}\n";
  return s.str();
}

std::string quoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// A number of summary.json as number_to_json wrote it ("inf" included).
double value(const json& number) { return io::number_from_json(number, "summary"); }

// The DGKF controller's realization spans the scales of W1, Wp and the Pade poles (1e-1 to
// 1e5 rad/s here): balanced (Hankel; states of sigma <= 1e-12 sigma_1, numerically
// non-minimal, removed) when stable, else diagonally scaled, so that Tustin's I - A Ts / 2 is
// not numerically singular and the generated constants are O(1).
lti::StateSpace well_conditioned(const lti::StateSpace& controller) {
  if (lti::is_stable(controller)) {
    const lti::BalancedRealizationResult balanced =
        lti::balanced_realization(controller, kBalancedTruncation);
    if (balanced.ok()) return balanced.system;
  }
  return lti::balance(controller).system;
}

codegen::ModuleOptions module_options() {
  codegen::ModuleOptions options;
  options.name = kModuleName;
  options.name_space = kModuleNamespace;
  return options;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
LoopMeasurements read_loop_measurements(const LoopConfig& config) {
  std::vector<lti::FrequencyResponse> all;
  LoopMeasurements out;
  for (const fs::path& path : config.frf) {
    const std::vector<lti::FrequencyResponse> runs = weights::read_frf_file(path);
    for (std::size_t k = 0; k < runs.size(); ++k) {
      const std::string name =
          path.filename().string() + (runs.size() > 1 ? " #" + std::to_string(k + 1) : "");
      if (runs[k].num_inputs() != 1 || runs[k].num_outputs() != 1)
        throw InvalidInput(path.string() + ": expected a SISO FRF, got " +
                           std::to_string(runs[k].num_outputs()) + " x " +
                           std::to_string(runs[k].num_inputs()));
      all.push_back(without_dc(runs[k]));
      out.names.push_back(name);
    }
  }
  const weights::MeasurementSet set = weights::combine_measurements(all);
  out.runs = set.measurements;
  out.frequencies = set.frequencies;
  out.grid = set.message;
  const double top_hz = out.frequencies(out.frequencies.size() - 1) / kTwoPi;
  if (top_hz < kCoverageFactor * config.crossover_hz)
    throw InvalidInput("plant.frf: the runs cover up to " + number_text(top_hz) +
                       " Hz, expected at least " + number_text(kCoverageFactor) +
                       " x performance.crossover_hz = " +
                       number_text(kCoverageFactor * config.crossover_hz) + " Hz");
  if (out.frequencies(0) / kTwoPi > config.crossover_hz)
    throw InvalidInput("plant.frf: the runs start at " + number_text(out.frequencies(0) / kTwoPi) +
                       " Hz, above performance.crossover_hz = " + number_text(config.crossover_hz) +
                       " Hz");
  return out;
}

LoopNominal loop_nominal(const LoopConfig& config, const LoopMeasurements& measurements) {
  LoopNominal out;
  if (config.nominal) {
    out.model = io::read_model(*config.nominal).model;
    require_siso_continuous(out.model, config.nominal->string());
    return out;
  }
  weights::IdentificationOptions options;
  options.order = config.nominal_order;
  options.max_order = config.nominal_max_order;
  options.direct_term = weights::DirectTerm::kZero;  // a physical plant is strictly proper
  if (config.nominal_delay) {
    options.delay_mode =
        *config.nominal_delay > 0.0 ? weights::DelayMode::kFixed : weights::DelayMode::kNone;
    options.delay = *config.nominal_delay;
  } else {
    options.delay_mode = weights::DelayMode::kAuto;
  }
  weights::IdentificationResult result = weights::identify_model(measurements.runs, options);
  out.identified = true;
  out.delay = result.delay;
  out.model = result.model;
  if (result.delay > 0.0)
    out.model = lti::series(lti::pade_delay(result.delay, config.delay_pade_order), result.model);
  out.identification = std::move(result);
  return out;
}

LoopUncertainty fit_loop_uncertainty(const LoopConfig& config, const LoopMeasurements& measurements,
                                     const lti::StateSpace& nominal) {
  weights::UncertaintyOptions options;
  options.form = config.form;
  const weights::UncertaintyRadius radius =
      weights::uncertainty_radius(measurements.runs, nominal, options);
  if (radius.status != weights::UncertaintyStatus::kOk)
    throw InvalidInput("uncertainty: " + radius.message);
  LoopUncertainty out;
  out.radius = radius.radius.cwiseMax(kRadiusFloor * radius.radius.maxCoeff());
  weights::W1FitOptions fit;
  fit.order = config.uncertainty_order;
  fit.max_order = config.uncertainty_max_order;
  fit.target_excess_db = config.target_excess_db;
  fit.min_damping = config.min_damping;
  out.fit = weights::fit_uncertainty_weight(measurements.frequencies, out.radius, fit);
  if (!out.fit.certified) throw std::runtime_error("no certified W1: " + out.fit.message);
  return out;
}

LoopSynthesis synthesize_loop(const LoopConfig& config, const lti::StateSpace& nominal,
                              const lti::StateSpace& W1) {
  LoopSynthesis out;
  const double Ts = config.sample_time;
  out.performance = weights::makeweight(config.dc_gain, kTwoPi * config.crossover_hz, 1.0,
                                        config.hf_gain, config.performance_order);
  // The implementation delay the controller must live with: the ZOH's half sample and the
  // computation delay, as a Pade model in series with G.
  const double implementation_delay = (0.5 + config.computation_delay) * Ts;
  out.design_plant = lti::series(lti::pade_delay(implementation_delay, 2), nominal);
  std::optional<lti::StateSpace> W2, W3;
  const auto effort = [&] {
    return lti::StateSpace::gain(Matrix::Constant(1, 1, *config.effort_gain));
  };
  if (config.form == weights::UncertaintyForm::kAdditive) {
    W2 = config.effort_gain ? lti::vertcat(W1, effort()) : W1;
  } else {
    W2 = effort();
    W3 = W1;
  }
  const lti::AugmentedPlant P = lti::augw(out.design_plant, out.performance.model, W2, W3);
  lti::HinfSynthesisOptions options;
  options.suboptimality = config.suboptimality;
  out.hinf = lti::hinf_output_feedback(P.plant, P.nmeas, P.ncon, options);
  if (!out.hinf.ok())
    throw std::runtime_error(std::string("H-inf synthesis ") + lti::to_string(out.hinf.status) +
                             ": " + out.hinf.message);
  out.controller = well_conditioned(out.hinf.controller);
  out.discrete = lti::c2d(out.controller, Ts,
                          config.discretization == ControllerDiscretization::tustin
                              ? lti::DiscretizationMethod::kTustin
                              : lti::DiscretizationMethod::kZoh);
  return out;
}

LoopChecks check_loop_controller(const LoopMeasurements& measurements,
                                 const lti::StateSpace& nominal, const lti::StateSpace& W1,
                                 weights::UncertaintyForm form, const lti::StateSpace& discrete,
                                 Index computation_delay) {
  LoopChecks out;
  // Exact sampled loop on the nominal: stability (spectral radius) and margins.
  const lti::StateSpace sampled = lti::sampled_loop(nominal, discrete, computation_delay);
  out.nominal_margins = lti::loop_margins(sampled);
  out.sampled_radius = out.nominal_margins.closed_loop_stability_margin;
  out.sampled_stable = out.nominal_margins.closed_loop_stable;

  // Robust stability on the nominal: |W1 K S| or |W1 T| with the implemented controller.
  const Vector w = check_grid(measurements.frequencies, discrete.sample_time());
  const NominalLoop loop = nominal_loop(nominal, discrete, computation_delay, w);
  const ComplexVector W = siso_response(W1, w);
  out.robust_peak = -1.0;
  for (Index k = 0; k < w.size(); ++k) {
    const Complex S = loop.S(k);
    const double value = form == weights::UncertaintyForm::kAdditive
                             ? std::abs(W(k) * loop.K(k) * S)
                             : std::abs(W(k) * (1.0 - S));
    if (value > out.robust_peak) {
      out.robust_peak = value;
      out.robust_peak_hz = w(k) / kTwoPi;
    }
  }
  out.robust_ok = out.robust_peak < 1.0;

  // Bandwidth and peak sensitivity of the nominal.
  const double threshold = 1.0 / std::sqrt(2.0);
  out.bandwidth_hz = std::numeric_limits<double>::quiet_NaN();
  for (Index k = 0; k < w.size(); ++k) {
    const double s = std::abs(loop.S(k));
    if (s > out.peak_sensitivity) {
      out.peak_sensitivity = s;
      out.peak_sensitivity_hz = w(k) / kTwoPi;
    }
    if (std::isnan(out.bandwidth_hz) && s >= threshold) {
      if (k == 0) {
        out.bandwidth_hz = w(0) / kTwoPi;
      } else {  // interpolated in log w, log |S|
        const double s0 = std::abs(loop.S(k - 1));
        const double t = (std::log(threshold) - std::log(s0)) / (std::log(s) - std::log(s0));
        out.bandwidth_hz =
            std::exp(std::log(w(k - 1)) + t * (std::log(w(k)) - std::log(w(k - 1)))) / kTwoPi;
      }
    }
  }

  // Every measured run, independently: winding against the nominal, grid margins.
  out.runs_stable = true;
  out.gain_margin_db = std::numeric_limits<double>::infinity();
  out.phase_margin_deg = std::numeric_limits<double>::infinity();
  out.disk.alpha = std::numeric_limits<double>::infinity();
  for (std::size_t r = 0; r < measurements.runs.size(); ++r) {
    RunCheck check;
    check.name =
        r < measurements.names.size() ? measurements.names[r] : "run " + std::to_string(r + 1);
    check.margins = lti::measured_loop_margins(measurements.runs[r], nominal, discrete,
                                               computation_delay, out.sampled_stable);
    check.crossovers_on_grid = !check.margins.gain_crossover_may_lie_outside;
    check.stable = check.margins.closed_loop_stable.value_or(false) && check.crossovers_on_grid;
    out.runs_stable = out.runs_stable && check.stable;
    if (worse_gain(check.margins.worst.gain_margin_db, out.gain_margin_db))
      out.gain_margin_db = check.margins.worst.gain_margin_db;
    out.phase_margin_deg = std::min(out.phase_margin_deg, check.margins.worst.phase_margin_deg);
    if (check.margins.disk.alpha < out.disk.alpha) out.disk = check.margins.disk;
    out.runs.push_back(std::move(check));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
std::vector<double> record_loop_errors(const lti::StateSpace& nominal,
                                       const lti::StateSpace& discrete, Index computation_delay,
                                       int steps) {
  const lti::StateSpace plant = lti::c2d(nominal, discrete.sample_time());
  codegen::ReferenceModule<double> controller =
      codegen::make_reference_module<double>(discrete, module_options());
  Vector x = Vector::Zero(plant.num_states());
  std::vector<double> pending(static_cast<std::size_t>(computation_delay), 0.0);
  std::vector<double> errors;
  errors.reserve(static_cast<std::size_t>(steps));
  const double reference = 1.0;  // a unit step of the reference
  for (int k = 0; k < steps; ++k) {
    // With N >= 1 the plant sees u[k - N]; with N = 0 it sees u[k], which a strictly proper G
    // (D = 0) does not pass to y[k].
    const double delayed = pending.empty() ? 0.0 : pending.front();
    const double y = (plant.C() * x)(0) + plant.D()(0, 0) * delayed;
    double e = reference - y, u = 0.0;
    errors.push_back(e);
    codegen::reference_step(controller, &e, &u);
    double applied = u;
    if (!pending.empty()) {
      applied = delayed;
      pending.erase(pending.begin());
      pending.push_back(u);
    }
    x = plant.A() * x + plant.B().col(0) * applied;
  }
  return errors;
}

LoopReplay replay_loop_controller(const lti::StateSpace& discrete,
                                  const std::vector<double>& errors, const fs::path& dir,
                                  const std::string& cxx) {
  const codegen::GeneratedModule module =
      codegen::generate_state_space_module(discrete, module_options());
  fs::create_directories(dir);
  io::write_file_atomically(dir / module.header_name, module.header);
  io::write_file_atomically(dir / module.source_name, module.source);
  io::write_file_atomically(dir / "driver.cpp", driver_source());
  const std::string command =
      "cd " + quoted(dir.string()) + " && " + cxx +
      " -std=c++17 -O2 -ffp-contract=off -Wall -Wextra -Wpedantic -Werror -Wconversion "
      "-Wdouble-promotion -Wshadow -c " +
      quoted(module.source_name) + " -o module.o 2> build.log && " + cxx +
      " -std=c++17 -O2 -ffp-contract=off driver.cpp module.o -o driver 2>> build.log && nm -uC "
      "module.o > symbols.txt 2>> build.log";
  if (std::system(command.c_str()) != 0) {
    std::string log = fs::exists(dir / "build.log") ? io::read_file(dir / "build.log") : "";
    for (char& c : log)
      if (c == '\n') c = ' ';
    throw std::runtime_error("compiling the generated controller with " + cxx +
                             " failed: " + log.substr(0, 400));
  }
  io::write_file_atomically(
      dir / "inputs.bin",
      std::string(reinterpret_cast<const char*>(errors.data()), errors.size() * sizeof(double)));
  if (std::system(("cd " + quoted(dir.string()) + " && ./driver").c_str()) != 0)
    throw std::runtime_error("the replay driver failed in " + dir.string());
  const std::string raw = io::read_file(dir / "outputs.bin");
  std::vector<double> rows(raw.size() / sizeof(double));
  std::memcpy(rows.data(), raw.data(), rows.size() * sizeof(double));
  const std::string symbols = io::read_file(dir / "symbols.txt");

  LoopReplay result;
  result.steps = static_cast<int>(errors.size());
  for (const char* forbidden : {"malloc", "operator new", "printf", "__cxa_throw"})
    if (symbols.find(forbidden) != std::string::npos) result.forbidden_symbols = true;
  if (rows.size() != errors.size() * 2)
    throw std::runtime_error("the replay driver wrote " + std::to_string(rows.size() / 2) +
                             " steps, expected " + std::to_string(errors.size()));
  codegen::ReferenceModule<double> reference =
      codegen::make_reference_module<double>(discrete, module_options());
  for (int k = 0; k < result.steps; ++k) {
    double e = errors[static_cast<std::size_t>(k)], u = 0.0;
    const int status = codegen::reference_step(reference, &e, &u);
    const double* row = &rows[2 * static_cast<std::size_t>(k)];
    const bool same =
        row[0] == static_cast<double>(status) && std::memcmp(&row[1], &u, sizeof(double)) == 0;
    result.max_abs_difference = std::max(result.max_abs_difference, std::abs(row[1] - u));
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

// ---------------------------------------------------------------------------------------------
json run_loop_recipe(const LoopConfig& config, const LoopRunOptions& options, const fs::path& out,
                     std::ostream* progress) {
  const StageRunner stages(kStages, progress);
  const Index delay = config.computation_delay;
  json summary = {{"format", kLoopSummaryFormat},
                  {"version", 1},
                  {"recipe", "loop"},
                  {"config", options.config.filename().string()}};
  if (!config.description.empty()) summary["description"] = config.description;

  LoopMeasurements measurements;
  stages.run(1, "measurements (" + std::to_string(config.frf.size()) + " files)", [&] {
    measurements = read_loop_measurements(config);
    summary["measurements"] = {
        {"runs", measurements.names},
        {"points", measurements.frequencies.size()},
        {"grid", measurements.grid},
        {"min_hz", measurements.frequencies(0) / kTwoPi},
        {"max_hz", measurements.frequencies(measurements.frequencies.size() - 1) / kTwoPi}};
  });

  LoopNominal nominal;
  stages.run(2,
             config.nominal ? "nominal (" + config.nominal->filename().string() + ")"
                            : std::string("nominal (identified from the runs)"),
             [&] {
               nominal = loop_nominal(config, measurements);
               json entry = {{"identified", nominal.identified},
                             {"states", nominal.model.num_states()},
                             {"delay", nominal.delay}};
               if (nominal.identification) {
                 const weights::IdentificationResult& id = *nominal.identification;
                 entry["order"] = id.order;
                 entry["status"] = std::string(weights::to_string(id.status));
                 entry["rms_relative_error"] = number_to_json(id.fit.rms_relative_error);
                 entry["delay_pade_order"] = config.delay_pade_order;
                 json poles = json::array();
                 for (const auto& p : id.poles)
                   poles.push_back({{"frequency_hz", number_to_json(p.frequency_hz)},
                                    {"damping", number_to_json(p.damping)}});
                 entry["poles"] = poles;
               }
               json hints = json::array();
               for (std::size_t r = 0; r < measurements.runs.size(); ++r)
                 for (const std::string& hint : weights::frf_sanity_hints(
                          measurements.runs[r], nominal.model, measurements.names[r])) {
                   hints.push_back(hint);
                   if (progress != nullptr) *progress << "    note: " << hint << "\n";
                 }
               entry["hints"] = hints;
               summary["nominal"] = entry;
               io::write_model(out / "nominal.json", nominal.model);
             });

  LoopUncertainty uncertainty;
  stages.run(3, "uncertainty weight W1", [&] {
    uncertainty = fit_loop_uncertainty(config, measurements, nominal.model);
    const weights::W1FitResult& fit = uncertainty.fit;
    summary["uncertainty"] = {
        {"form",
         config.form == weights::UncertaintyForm::kAdditive ? "additive" : "multiplicative"},
        {"order", fit.order},
        {"status", std::string(weights::to_string(fit.status))},
        {"certified", fit.certified},
        {"min_margin_db", number_to_json(fit.min_margin_db)},
        {"max_excess_db", number_to_json(fit.max_excess_db)},
        {"excess_lower_bound_db", number_to_json(fit.excess_lower_bound_db)},
        {"message", fit.message}};
    io::write_model(out / "W1.json", fit.weight);
  });

  LoopSynthesis synthesis;
  stages.run(4, "weights and H-inf synthesis", [&] {
    synthesis = synthesize_loop(config, nominal.model, uncertainty.fit.weight);
    summary["performance"] = {
        {"dc_gain", config.dc_gain},
        {"crossover_hz", config.crossover_hz},
        {"hf_gain", config.hf_gain},
        {"order", config.performance_order},
        {"effort_gain", config.effort_gain ? json(*config.effort_gain) : json(nullptr)}};
    summary["synthesis"] = {{"gamma_opt", number_to_json(synthesis.hinf.gamma_opt)},
                            {"gamma", number_to_json(synthesis.hinf.gamma)},
                            {"design_plant_states", synthesis.design_plant.num_states()},
                            {"closed_loop_hinf", number_to_json(synthesis.hinf.closed_loop_hinf)},
                            {"message", synthesis.hinf.message}};
    io::write_model(out / "controller_continuous.json", synthesis.controller);
    io::write_model(out / "controller.json", synthesis.discrete);
  });

  LoopChecks checks;
  stages.run(5, "checks on the nominal and on every run", [&] {
    checks = check_loop_controller(measurements, nominal.model, uncertainty.fit.weight, config.form,
                                   synthesis.discrete, delay);
    json runs = json::array();
    for (const RunCheck& run : checks.runs)
      runs.push_back(
          {{"name", run.name},
           {"winding", run.margins.winding.value_or(0)},
           {"stable", run.stable},
           {"crossovers_on_grid", run.crossovers_on_grid},
           {"margins", margins_json(run.margins.worst.gain_margin_db,
                                    run.margins.worst.phase_margin_deg, run.margins.disk)},
           {"message", run.margins.message}});
    summary["robust_stability"] = {{"certified", checks.certified()},
                                   {"form", summary["uncertainty"]["form"]},
                                   {"peak", number_to_json(checks.robust_peak)},
                                   {"peak_hz", number_to_json(checks.robust_peak_hz)},
                                   {"peak_below_one", checks.robust_ok},
                                   {"runs_stable", checks.runs_stable},
                                   {"sampled_loop_stable", checks.sampled_stable},
                                   {"runs", runs}};
    json margins = margins_json(checks.gain_margin_db, checks.phase_margin_deg, checks.disk);
    margins["over"] = "measured runs (worst)";
    margins["nominal"] =
        margins_json(checks.nominal_margins.worst.gain_margin_db,
                     checks.nominal_margins.worst.phase_margin_deg, checks.nominal_margins.disk);
    margins["nominal"]["crossover_hz"] =
        number_to_json(checks.nominal_margins.worst.phase_margin_frequency / kTwoPi);
    summary["margins"] = margins;
    summary["bandwidth_hz"] = number_to_json(checks.bandwidth_hz);
    summary["peak_sensitivity"] = number_to_json(checks.peak_sensitivity);
    summary["peak_sensitivity_hz"] = number_to_json(checks.peak_sensitivity_hz);
    summary["controller"] = {
        {"model", "controller.json"},
        {"states", synthesis.discrete.num_states()},
        {"sample_time", config.sample_time},
        {"computation_delay", config.computation_delay},
        {"discretization",
         config.discretization == ControllerDiscretization::tustin ? "tustin" : "zoh"},
        {"discrete_radius", number_to_json(checks.sampled_radius)},
        {"controller_radius", number_to_json(spectral_radius(synthesis.discrete))}};
  });

  stages.run(6, "controller source (generate, compile, replay)", [&] {
    const codegen::GeneratedModule module =
        codegen::generate_state_space_module(synthesis.discrete, module_options());
    fs::create_directories(out / "controller");
    io::write_file_atomically(out / "controller" / module.header_name, module.header);
    io::write_file_atomically(out / "controller" / module.source_name, module.source);
    summary["controller"]["header"] = "controller/" + module.header_name;
    summary["controller"]["source"] = "controller/" + module.source_name;
    summary["controller"]["multiply_adds"] = module.multiply_adds;
    const std::string cxx = options.skip_compile ? "" : dualstage::find_cxx_compiler();
    if (cxx.empty()) {
      const std::string reason =
          options.skip_compile ? "--skip-compile" : "no C++ compiler ($CXX or c++)";
      summary["verification"] = {
          {"status", "skipped"}, {"replay_passed", false}, {"reason", reason}};
      if (progress != nullptr)
        *progress << "    skipped the compile and replay: " << reason << "\n";
      return;
    }
    const std::vector<double> errors =
        record_loop_errors(nominal.model, synthesis.discrete, delay, kGoldenSteps);
    const LoopReplay replay =
        replay_loop_controller(synthesis.discrete, errors, out / "controller" / "verify", cxx);
    summary["verification"] = {{"status", replay.passed() ? "passed" : "failed"},
                               {"replay_passed", replay.passed()},
                               {"steps", replay.steps},
                               {"mismatches", replay.mismatches},
                               {"max_abs_difference", replay.max_abs_difference},
                               {"message", replay.message}};
  });

  stages.run(7, "summary.json", [&] {
    // What the report plots, on the measured grid.
    const Vector& w = measurements.frequencies;
    const NominalLoop loop = nominal_loop(nominal.model, synthesis.discrete, delay, w);
    Vector nominal_mag = loop.G.cwiseAbs(), S = loop.S.cwiseAbs(),
           T = (ComplexVector::Ones(w.size()) - loop.S).cwiseAbs();
    json frequency = {
        {"freq_hz", vector_json(w / kTwoPi)},
        {"nominal", vector_json(nominal_mag)},
        {"radius", vector_json(uncertainty.radius)},
        {"W1", vector_json(siso_response(uncertainty.fit.weight, w).cwiseAbs())},
        {"sensitivity", vector_json(S)},
        {"complementary", vector_json(T)},
        {"inverse_Wp",
         vector_json(siso_response(synthesis.performance.model, w).cwiseAbs().cwiseInverse())},
        {"runs", json::array()}};
    for (const auto& run : measurements.runs) {
      Vector m(w.size());
      for (Index k = 0; k < w.size(); ++k) m(k) = std::abs(run.at(k)(0, 0));
      frequency["runs"].push_back(vector_json(m));
    }
    summary["frequency"] = frequency;
    const std::vector<std::string> failed = failed_checks(summary);
    summary["verdict"] = {{"certified", checks.certified()},
                          {"verified", summary["verification"]["replay_passed"]},
                          {"failed", failed}};
    io::write_file_atomically(out / "config.json", loop_config_to_json(config).dump(2) + "\n");
    io::write_file_atomically(out / "summary.json", summary.dump(1) + "\n");
  });

  stages.run(8, "report.html", [&] {
    const std::string gnuplot = find_gnuplot();
    if (gnuplot.empty())
      throw std::runtime_error("gnuplot is not on PATH (Debian: apt-get install gnuplot-nox)");
    write_design_report(io::parse_json(io::read_file(out / "summary.json")), out, gnuplot);
  });
  return summary;
}

std::vector<std::string> failed_checks(const json& summary) {
  std::vector<std::string> failed;
  const json& rs = summary["robust_stability"];
  if (!rs["sampled_loop_stable"].get<bool>())
    failed.push_back("sampled-loop stability: spectral radius " +
                     number_text(value(summary["controller"]["discrete_radius"]), 6) +
                     " >= 1 on the nominal");
  if (!rs["peak_below_one"].get<bool>()) {
    const std::string what = rs["form"] == "additive" ? "||W1 K S||" : "||W1 T||";
    failed.push_back("robust stability: " + what + " = " + number_text(value(rs["peak"])) +
                     " >= 1 at " + number_text(value(rs["peak_hz"])) + " Hz");
  }
  for (const json& run : rs["runs"]) {
    if (!run["crossovers_on_grid"].get<bool>())
      failed.push_back("winding: on measured run " + run["name"].get<std::string>() +
                       " a gain crossover may lie outside the measured grid (|L| >= 1 at its "
                       "top or <= 1 at its bottom), so the data cannot decide stability");
    else if (!run["stable"].get<bool>())
      failed.push_back("winding: the loop on measured run " + run["name"].get<std::string>() +
                       " is not stable (winding " + std::to_string(run["winding"].get<int>()) +
                       " about the nominal)");
  }
  const json& verification = summary["verification"];
  if (verification["status"] == "failed")
    failed.push_back("replay: the generated controller is not bit-exact (" +
                     verification["message"].get<std::string>() + ")");
  return failed;
}

std::string loop_summary_line(const json& summary) {
  std::ostringstream os;
  const json& m = summary["margins"];
  os << (summary["verdict"]["certified"].get<bool>() ? "certified" : "NOT certified")
     << ": bandwidth " << number_text(value(summary["bandwidth_hz"])) << " Hz, robust peak "
     << number_text(value(summary["robust_stability"]["peak"])) << ", worst over "
     << summary["robust_stability"]["runs"].size() << " runs GM "
     << number_text(value(m["gain_db"])) << " dB, PM " << number_text(value(m["phase_deg"]))
     << " deg, disk " << number_text(value(m["disk"]["gain_db"])) << " dB / "
     << number_text(value(m["disk"]["phase_deg"])) << " deg; controller "
     << summary["verification"]["status"].get<std::string>();
  return os.str();
}

}  // namespace kestrel::design
