#include "kestrel/dualstage/design_io.hpp"

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>

#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/model_json.hpp"
#include "kestrel/io/synthesis_json.hpp"

namespace kestrel::dualstage {
namespace {

using nlohmann::json;

const json& field(const json& document, const char* key) {
  if (!document.contains(key)) throw InvalidInput(std::string(key) + ": missing");
  return document.at(key);
}

double number(const json& document, const char* key) {
  const json& value = field(document, key);
  if (!value.is_number() || !std::isfinite(value.get<double>()))
    throw InvalidInput(std::string(key) + ": expected a finite number, got " + value.dump());
  return value.get<double>();
}

lti::StateSpace weight(const json& document, const char* key) {
  lti::StateSpace model = [&] {
    try {
      return io::model_from_json(field(document, key)).model;
    } catch (const InvalidInput& error) {
      throw InvalidInput(std::string(key) + ": " + error.what());
    }
  }();
  if (model.num_inputs() != 2 || model.num_outputs() != 2)
    throw InvalidInput(std::string(key) + ": expected a 2 x 2 weight, got " +
                       std::to_string(model.num_outputs()) + " x " +
                       std::to_string(model.num_inputs()));
  if (model.is_discrete()) throw InvalidInput(std::string(key) + ": expected a continuous model");
  return model;
}

}  // namespace

json design_to_json(const Design& design, const json& summary) {
  json out;
  out["format"] = kDesignFormat;
  out["version"] = kDesignFormatVersion;
  out["plant"] = plant_parameters_to_json(design.nominal);
  out["W1"] = io::model_to_json(design.W1);
  out["W2"] = io::model_to_json(design.W2);
  out["augmented"] = io::model_to_json(design.augmented, io::PlantPartition{2, 0});
  out["K"] = io::matrix_to_json(design.K);
  out["P"] = io::matrix_to_json(design.P);
  out["gamma_opt"] = design.gamma_opt;
  out["gamma"] = design.gamma;
  out["gamma_log"] = io::gamma_log_to_json(design.gamma_log);
  out["control_period"] = design.control_period;
  out["adaptation"] = adaptation_settings_to_json(design.adaptation);
  if (!summary.is_null()) out["summary"] = summary;
  return out;
}

Design design_from_json(const json& document) {
  if (!document.is_object()) throw InvalidInput("design: expected a JSON object");
  if (!document.contains("format") || document.at("format") != kDesignFormat)
    throw InvalidInput(std::string("format: expected \"") + kDesignFormat + "\"");
  if (!document.contains("version") || document.at("version") != kDesignFormatVersion)
    throw InvalidInput("version: expected " + std::to_string(kDesignFormatVersion));
  Design design;
  read_plant_parameters(field(document, "plant"), design.nominal, "plant.");
  validate(design.nominal);
  design.W1 = weight(document, "W1");
  design.W2 = weight(document, "W2");
  const lti::StateSpace expected = augmented_plant(design.W1, design.W2);
  const Index ne = expected.num_states();
  design.augmented = io::model_from_json(field(document, "augmented")).model;
  const auto& a = design.augmented;
  if (a.num_states() != ne || a.num_inputs() != 4 || a.num_outputs() != 4)
    throw InvalidInput("augmented: expected " + std::to_string(ne) +
                       " states and 4 inputs / 4 outputs for these W1 and W2");
  const double scale = 1.0 + expected.A().norm() + expected.B().norm() + expected.C().norm();
  const double defect = (a.A() - expected.A()).norm() + (a.B() - expected.B()).norm() +
                        (a.C() - expected.C()).norm() + (a.D() - expected.D()).norm();
  if (!(defect <= 1e-12 * scale))
    throw InvalidInput("augmented: not equation (21) of W1 and W2 (relative defect " +
                       std::to_string(defect / scale) + "); the gain belongs to other weights");
  design.K = io::matrix_from_json(field(document, "K"), "K", 2, ne);
  design.P = io::matrix_from_json(field(document, "P"), "P", ne, ne);
  if (!design.K.allFinite()) throw InvalidInput("K: not finite");
  if (!design.P.allFinite()) throw InvalidInput("P: not finite");
  if ((design.P - design.P.transpose()).norm() > 1e-10 * (1.0 + design.P.norm()))
    throw InvalidInput("P: not symmetric");
  design.gamma_opt = number(document, "gamma_opt");
  design.gamma = number(document, "gamma");
  if (!(design.gamma_opt > 0.0 && design.gamma >= design.gamma_opt))
    throw InvalidInput("gamma: expected 0 < gamma_opt <= gamma, got gamma_opt = " +
                       std::to_string(design.gamma_opt) +
                       ", gamma = " + std::to_string(design.gamma));
  if (document.contains("gamma_log"))
    design.gamma_log = io::gamma_log_from_json(document.at("gamma_log"), "gamma_log");
  design.control_period = number(document, "control_period");
  if (!(design.control_period > 0.0))
    throw InvalidInput("control_period: expected > 0 [s], got " +
                       std::to_string(design.control_period));
  design.adaptation = default_adaptation(design.nominal);
  if (document.contains("adaptation"))
    read_adaptation_settings(document.at("adaptation"), design.adaptation, "adaptation.");
  validate(design.adaptation);
  return design;
}

void write_design(const std::filesystem::path& path, const Design& design, const json& summary) {
  io::write_file_atomically(path, design_to_json(design, summary).dump(2) + "\n");
}

Design read_design(const std::filesystem::path& path) {
  try {
    return design_from_json(io::parse_json(io::read_file(path)));
  } catch (const InvalidInput& error) {
    throw InvalidInput(path.string() + ": " + error.what());
  } catch (const std::runtime_error& error) {
    throw InvalidInput(path.string() + ": " + error.what());
  }
}

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

json weight_summary(const StageWeight& stage, double rho) {
  json out = {{"order", stage.weight.num_states()}, {"rho", rho}};
  if (stage.fit) {
    const weights::W1FitResult& fit = *stage.fit;
    out["source"] = "measured_frf";
    out["certified"] = fit.certified;
    out["capped_zeros"] = stage.capped_zeros;
    out["min_margin_db"] = fit.min_margin_db;
    out["max_excess_db"] = fit.max_excess_db;
    out["mean_excess_db"] = fit.mean_excess_db;
    out["tightest_frequency_hz"] = fit.tightest_frequency / (kTwoPi);
    out["fit_band_hz"] = {stage.fit_min_hz, stage.fit_max_hz};
    out["message"] = fit.message;
  } else {
    out["source"] = "biquad";
  }
  return out;
}

}  // namespace

json design_summary(const DesignReport& report) {
  const ClosedLoopAnalysis& loop = report.closed_loop;
  const RobustnessCheck& robust = report.robustness;
  json out;
  out["gamma_opt"] = report.design.gamma_opt;
  out["gamma"] = report.design.gamma;
  out["gamma_iterations"] = report.design.gamma_log.size();
  out["augmented_states"] = report.design.num_augmented_states();
  out["weights"] = {{"gimbal", weight_summary(report.gimbal_weight, report.rho_gimbal)},
                    {"lens", weight_summary(report.lens_weight, report.rho_lens)}};
  out["rho_log"] = report.rho_log;
  // The keys shared with metrics.json and the pipeline summary (docs/formats.md).
  out["bandwidth_hz"] = {{"coarse", loop.coarse_bandwidth_hz},
                         {"overall", loop.overall_bandwidth_hz}};
  out["robust_stability"] = {{"stable_on_measured", robust.stable_on_measured},
                             {"max_real_pole", robust.measured_max_real_pole}};
  out["closed_loop"] = {
      {"coarse_bandwidth_hz", loop.coarse_bandwidth_hz},
      {"overall_bandwidth_hz", loop.overall_bandwidth_hz},
      {"peak_sensitivity", loop.peak_sensitivity},
      {"peak_complementary", loop.peak_complementary},
      {"max_real_pole", loop.max_real_pole},
      {"fastest_pole", loop.fastest_pole},
      {"control_period", report.design.control_period},
      {"ts_times_fastest_pole", report.design.control_period * loop.fastest_pole}};
  out["robustness"] = {{"nominal_max_real_pole", robust.nominal_max_real_pole},
                       {"measured_max_real_pole", robust.measured_max_real_pole},
                       {"stable_on_measured", robust.stable_on_measured},
                       {"nominal_discrete_radius", robust.nominal_discrete_radius},
                       {"measured_discrete_radius", robust.measured_discrete_radius},
                       {"frf_winding", robust.frf_winding},
                       {"frf_min_ratio", robust.frf_min_ratio},
                       {"frf_check_passed", robust.frf_check_passed},
                       {"message", robust.message}};
  out["K_error_state"] = io::matrix_to_json(report.design.K.leftCols(4));
  return out;
}

std::string closed_loop_csv(const ClosedLoopAnalysis& analysis) {
  std::ostringstream out;
  out.precision(10);
  out << "freq_hz,coarse,overall,sensitivity\n";
  for (Index k = 0; k < analysis.frequencies_hz.size(); ++k)
    out << analysis.frequencies_hz(k) << ',' << analysis.coarse(k) << ',' << analysis.overall(k)
        << ',' << analysis.sensitivity(k) << '\n';
  return out.str();
}

void write_design_directory(const std::filesystem::path& dir, const DesignReport& report,
                            const nlohmann::json& summary) {
  std::filesystem::create_directories(dir);
  write_design(dir / "design.json", report.design, summary);
  io::write_model(dir / "W1.json", report.design.W1);
  io::write_model(dir / "W2.json", report.design.W2);
  io::write_model(dir / "augmented.json", report.design.augmented, io::PlantPartition{2, 0});
  io::write_file_atomically(dir / "closed_loop.csv", closed_loop_csv(report.closed_loop));
  io::write_file_atomically(dir / "summary.json", summary.dump(2) + "\n");
}

}  // namespace kestrel::dualstage
