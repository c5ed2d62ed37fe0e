#include "kestrel/dualstage/config.hpp"

#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>

#include "kestrel/io/model_json.hpp"
#include "kestrel/io/structured_document.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::dualstage {
namespace {

using nlohmann::json;

constexpr std::array<const char*, kNumAdaptedParameters> kParameterNames = {
    "theta_yu", "theta_y1", "theta_y2", "theta_y3", "theta_fu", "theta_f1", "theta_f2", "theta_f3"};

std::string describe(const json& value) {
  std::string text = value.dump();
  return text.size() > 40 ? text.substr(0, 40) + "..." : text;
}

// Reads document[key] into target when present; the error names the dotted field.
void read(const json& document, const char* key, double& target, const std::string& prefix) {
  if (!document.contains(key)) return;
  const json& value = document.at(key);
  if (!value.is_number())
    throw InvalidInput(prefix + key + ": expected a number, got " + describe(value));
  target = value.get<double>();
}

void read(const json& document, const char* key, int& target, const std::string& prefix) {
  if (!document.contains(key)) return;
  const json& value = document.at(key);
  if (!value.is_number_integer())
    throw InvalidInput(prefix + key + ": expected an integer, got " + describe(value));
  target = value.get<int>();
}

const json& section(const json& document, const char* key, const std::string& prefix) {
  static const json empty = json::object();
  if (!document.contains(key)) return empty;
  const json& value = document.at(key);
  if (!value.is_object())
    throw InvalidInput(prefix + key + ": expected an object, got " + describe(value));
  return value;
}

std::vector<std::filesystem::path> read_paths(const json& document, const char* key,
                                              const std::filesystem::path& base,
                                              const std::string& prefix) {
  const json& value = document.at(key);
  if (!value.is_array() || value.empty())
    throw InvalidInput(prefix + key + ": expected a non-empty array of file names, got " +
                       describe(value));
  std::vector<std::filesystem::path> paths;
  for (const json& entry : value) {
    if (!entry.is_string())
      throw InvalidInput(prefix + key + ": expected file names (strings), got " + describe(entry));
    const std::filesystem::path path = entry.get<std::string>();
    paths.push_back((path.is_absolute() ? path : base / path).lexically_normal());
  }
  return paths;
}

// A misspelt key would silently keep a default: every key must be one this reader knows.
void reject_unknown(const json& object, std::initializer_list<const char*> known,
                    const std::string& prefix) {
  if (!object.is_object()) return;
  for (auto it = object.begin(); it != object.end(); ++it) {
    bool found = false;
    for (const char* key : known) found = found || it.key() == key;
    if (!found) {
      std::string list;
      for (const char* key : known) list += (list.empty() ? "" : ", ") + std::string(key);
      throw InvalidInput(prefix + it.key() + ": unknown field (expected one of " + list + ")");
    }
  }
}

// weights.frf_columns: the explicit CSV mapping (as kestrel's --freq-col ... options).
weights::FrfCsvOptions read_frf_columns(const json& columns, const std::string& prefix) {
  reject_unknown(columns,
                 {"frequency", "frequency_unit", "magnitude", "magnitude_unit", "phase",
                  "phase_unit", "real", "imaginary"},
                 prefix);
  weights::FrfCsvOptions csv;
  auto text = [&](const char* key) -> std::string {
    if (!columns.contains(key)) return "";
    const json& value = columns.at(key);
    if (!value.is_string() || value.get<std::string>().empty())
      throw InvalidInput(prefix + key + ": expected a column name, got " + describe(value));
    return value.get<std::string>();
  };
  auto choice = [&](const char* key, const char* first, const char* second) -> int {
    const std::string value = text(key);
    if (value.empty()) return -1;
    std::string lowered = value;
    for (char& c : lowered) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (lowered == first) return 0;
    if (lowered == second) return 1;
    throw InvalidInput(prefix + key + ": expected \"" + first + "\" or \"" + second +
                       "\", got \"" + value + "\"");
  };
  csv.frequency_column = text("frequency");
  csv.magnitude_column = text("magnitude");
  csv.phase_column = text("phase");
  csv.real_column = text("real");
  csv.imaginary_column = text("imaginary");
  if (const int u = choice("frequency_unit", "hz", "rad/s"); u >= 0)
    csv.frequency_unit = u == 0 ? weights::FrequencyUnit::kHertz : weights::FrequencyUnit::kRadPerSecond;
  if (const int u = choice("magnitude_unit", "db", "linear"); u >= 0)
    csv.magnitude_unit = u == 0 ? weights::MagnitudeUnit::kDecibel : weights::MagnitudeUnit::kLinear;
  if (const int u = choice("phase_unit", "deg", "rad"); u >= 0)
    csv.phase_unit = u == 0 ? weights::PhaseUnit::kDegrees : weights::PhaseUnit::kRadians;
  const bool polar = !csv.magnitude_column.empty() || !csv.phase_column.empty();
  const bool cartesian = !csv.real_column.empty() || !csv.imaginary_column.empty();
  if (polar && cartesian)
    throw InvalidInput(prefix + "magnitude/phase: expected either magnitude and phase or real "
                                "and imaginary columns, got both");
  if (polar) csv.layout = weights::ResponseLayout::kMagnitudePhase;
  if (cartesian) csv.layout = weights::ResponseLayout::kRealImaginary;
  return csv;
}

json frf_columns_to_json(const weights::FrfCsvOptions& csv) {
  json out = json::object();
  auto put = [&](const char* key, const std::string& value) {
    if (!value.empty()) out[key] = value;
  };
  put("frequency", csv.frequency_column);
  put("magnitude", csv.magnitude_column);
  put("phase", csv.phase_column);
  put("real", csv.real_column);
  put("imaginary", csv.imaginary_column);
  if (csv.frequency_unit)
    out["frequency_unit"] = *csv.frequency_unit == weights::FrequencyUnit::kHertz ? "hz" : "rad/s";
  if (csv.magnitude_unit)
    out["magnitude_unit"] = *csv.magnitude_unit == weights::MagnitudeUnit::kDecibel ? "dB" : "linear";
  if (csv.phase_unit)
    out["phase_unit"] = *csv.phase_unit == weights::PhaseUnit::kDegrees ? "deg" : "rad";
  return out;
}

void read_parameter_vector(const json& document, const char* key, ParameterVector& target,
                           const std::string& prefix) {
  const json& values = section(document, key, prefix);
  for (auto it = values.begin(); it != values.end(); ++it) {
    std::size_t index = kNumAdaptedParameters;
    for (std::size_t i = 0; i < kNumAdaptedParameters; ++i)
      if (it.key() == kParameterNames[i]) index = i;
    if (index == kNumAdaptedParameters)
      throw InvalidInput(prefix + key + "." + it.key() +
                         ": unknown parameter (expected theta_yu, theta_y1..3, theta_fu, "
                         "theta_f1..3)");
    read(values, it.key().c_str(), target[index], prefix + key + ".");
  }
}

json parameter_vector_to_json(const ParameterVector& values) {
  json out = json::object();
  for (std::size_t i = 0; i < kNumAdaptedParameters; ++i) out[kParameterNames[i]] = values[i];
  return out;
}

void require_positive(double value, const std::string& field, const char* unit) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    std::ostringstream message;
    message << field << ": expected a positive value [" << unit << "], got " << value;
    throw InvalidInput(message.str());
  }
}

void require_nonnegative(double value, const std::string& field) {
  if (!(value >= 0.0) || !std::isfinite(value)) {
    std::ostringstream message;
    message << field << ": expected a value >= 0, got " << value;
    throw InvalidInput(message.str());
  }
}

}  // namespace

void read_plant_parameters(const json& plant, PlantParameters& target, const std::string& prefix) {
  reject_unknown(plant, {"gimbal", "lens"}, prefix);
  const json& gimbal = section(plant, "gimbal", prefix);
  reject_unknown(gimbal,
                 {"inertia", "torque_constant", "back_emf_constant", "resistance", "viscous",
                  "coulomb", "load_offset", "voltage_limit"},
                 prefix + "gimbal.");
  GimbalParameters& g = target.gimbal;
  const std::string gp = prefix + "gimbal.";
  read(gimbal, "inertia", g.inertia, gp);
  read(gimbal, "torque_constant", g.torque_constant, gp);
  read(gimbal, "back_emf_constant", g.back_emf_constant, gp);
  read(gimbal, "resistance", g.resistance, gp);
  read(gimbal, "viscous", g.viscous, gp);
  read(gimbal, "coulomb", g.coulomb, gp);
  read(gimbal, "load_offset", g.load_offset, gp);
  read(gimbal, "voltage_limit", g.voltage_limit, gp);
  const json& lens = section(plant, "lens", prefix);
  reject_unknown(lens,
                 {"natural_frequency", "damping", "input_gain", "voltage_limit", "stroke",
                  "los_gain", "lever_arm", "load_offset"},
                 prefix + "lens.");
  LensParameters& l = target.lens;
  const std::string lp = prefix + "lens.";
  read(lens, "natural_frequency", l.natural_frequency, lp);
  read(lens, "damping", l.damping, lp);
  read(lens, "input_gain", l.input_gain, lp);
  read(lens, "voltage_limit", l.voltage_limit, lp);
  read(lens, "stroke", l.stroke, lp);
  read(lens, "los_gain", l.los_gain, lp);
  read(lens, "lever_arm", l.lever_arm, lp);
  read(lens, "load_offset", l.load_offset, lp);
}

json plant_parameters_to_json(const PlantParameters& plant) {
  const GimbalParameters& g = plant.gimbal;
  const LensParameters& l = plant.lens;
  json out;
  out["gimbal"] = {{"inertia", g.inertia},
                   {"torque_constant", g.torque_constant},
                   {"back_emf_constant", g.back_emf_constant},
                   {"resistance", g.resistance},
                   {"viscous", g.viscous},
                   {"coulomb", g.coulomb},
                   {"load_offset", g.load_offset},
                   {"voltage_limit", g.voltage_limit}};
  out["lens"] = {{"natural_frequency", l.natural_frequency},
                 {"damping", l.damping},
                 {"input_gain", l.input_gain},
                 {"voltage_limit", l.voltage_limit},
                 {"stroke", l.stroke},
                 {"los_gain", l.los_gain},
                 {"lever_arm", l.lever_arm},
                 {"load_offset", l.load_offset}};
  return out;
}

void read_adaptation_settings(const json& adaptation, AdaptationSettings& target,
                              const std::string& prefix) {
  reject_unknown(adaptation, {"initial", "lower", "upper", "gains", "sign_regularization"}, prefix);
  read_parameter_vector(adaptation, "initial", target.initial, prefix);
  read_parameter_vector(adaptation, "lower", target.lower, prefix);
  read_parameter_vector(adaptation, "upper", target.upper, prefix);
  read_parameter_vector(adaptation, "gains", target.gains, prefix);
  read(adaptation, "sign_regularization", target.sign_regularization, prefix);
}

json adaptation_settings_to_json(const AdaptationSettings& adaptation) {
  return {{"initial", parameter_vector_to_json(adaptation.initial)},
          {"lower", parameter_vector_to_json(adaptation.lower)},
          {"upper", parameter_vector_to_json(adaptation.upper)},
          {"gains", parameter_vector_to_json(adaptation.gains)},
          {"sign_regularization", adaptation.sign_regularization}};
}

DesignConfig default_config(const std::filesystem::path& source_dir) {
  DesignConfig config;
  for (int run = 1; run <= 4; ++run) {
    config.weights.gimbal_frf.push_back(source_dir / "data" / "frf" /
                                        ("gimbal_run" + std::to_string(run) + ".csv"));
    config.weights.lens_frf.push_back(source_dir / "data" / "frf" /
                                      ("msl_run" + std::to_string(run) + ".csv"));
  }
  config.adaptation = default_adaptation(config.nominal);
  return config;
}

void validate(const PlantParameters& plant) {
  const GimbalParameters& g = plant.gimbal;
  require_positive(g.inertia, "plant.gimbal.inertia", "kg m^2");
  require_positive(g.torque_constant, "plant.gimbal.torque_constant", "N m/A");
  require_nonnegative(g.back_emf_constant, "plant.gimbal.back_emf_constant");
  require_positive(g.resistance, "plant.gimbal.resistance", "ohm");
  require_nonnegative(g.viscous, "plant.gimbal.viscous");
  require_nonnegative(g.coulomb, "plant.gimbal.coulomb");
  require_positive(g.voltage_limit, "plant.gimbal.voltage_limit", "V");
  const LensParameters& l = plant.lens;
  require_positive(l.natural_frequency, "plant.lens.natural_frequency", "rad/s");
  require_positive(l.damping, "plant.lens.damping", "-");
  require_positive(l.input_gain, "plant.lens.input_gain", "m/(V s^2)");
  require_positive(l.voltage_limit, "plant.lens.voltage_limit", "V");
  require_positive(l.stroke, "plant.lens.stroke", "m");
  require_positive(l.los_gain, "plant.lens.los_gain", "rad/m");
  require_nonnegative(l.lever_arm, "plant.lens.lever_arm");
}

void validate(const AdaptationSettings& a) {
  for (std::size_t i = 0; i < kNumAdaptedParameters; ++i) {
    const std::string name = std::string("adaptation.") + kParameterNames[i];
    if (!(a.lower[i] <= a.upper[i]))
      throw InvalidInput(name + ": inverted bounds, lower " + std::to_string(a.lower[i]) +
                         " > upper " + std::to_string(a.upper[i]));
    if (!(a.initial[i] >= a.lower[i] && a.initial[i] <= a.upper[i]))
      throw InvalidInput(name + ": initial estimate " + std::to_string(a.initial[i]) +
                         " outside its bounds [" + std::to_string(a.lower[i]) + ", " +
                         std::to_string(a.upper[i]) + "]");
    require_nonnegative(a.gains[i], std::string("adaptation.gains.") + kParameterNames[i]);
  }
  for (std::size_t i : {std::size_t{kThetaYu}, std::size_t{kThetaFu}})
    if (!(a.lower[i] > 0.0))
      throw InvalidInput(std::string("adaptation.lower.") + kParameterNames[i] +
                         ": must be > 0 (the compensation divides by this estimate)");
  require_positive(a.sign_regularization, "adaptation.sign_regularization", "rad/s");
}

namespace {

// One stage's resolved fit settings; a message names the key that set the value (the stage's
// override, or the shared weights.<key>).
void validate_stage_fit(const WeightConfig& w, const StageFitOverrides& stage, const char* name) {
  const StageFitSettings s = stage_fit_settings(w, stage);
  const auto key = [&](bool overridden, const char* field) {
    return (overridden ? std::string("weights.") + name + "_fit." : std::string("weights.")) +
           field;
  };
  if (s.max_order < 0 || s.max_order > 20)
    throw InvalidInput(key(stage.max_order.has_value(), "max_order") + ": expected 0..20, got " +
                       std::to_string(s.max_order));
  require_positive(s.target_excess_db, key(stage.target_excess_db.has_value(), "target_excess_db"),
                   "dB");
  require_positive(s.fit_min_hz, key(stage.fit_min_hz.has_value(), "fit_min_hz"), "Hz");
  require_positive(s.max_zero_hz, key(stage.max_zero_hz.has_value(), "max_zero_hz"), "Hz");
  if (!(s.fit_max_hz > s.fit_min_hz))
    throw InvalidInput(key(stage.fit_max_hz.has_value() || stage.fit_min_hz.has_value(),
                           "fit_max_hz") +
                       ": expected above fit_min_hz = " + std::to_string(s.fit_min_hz) +
                       " Hz, got " + std::to_string(s.fit_max_hz));
}

}  // namespace

void validate(const DesignConfig& config) {
  validate(config.nominal);
  const WeightConfig& w = config.weights;
  if (w.source == WeightSource::measured_frf) {
    if (w.gimbal_frf.empty() || w.lens_frf.empty())
      throw InvalidInput("weights: measured_frf needs gimbal_frf and lens_frf file lists");
    validate_stage_fit(w, w.gimbal_fit, "gimbal");
    validate_stage_fit(w, w.lens_fit, "lens");
  } else {
    for (const auto& [name, b] : {std::pair{"weights.gimbal_biquad", w.gimbal_biquad},
                                  std::pair{"weights.lens_biquad", w.lens_biquad}}) {
      require_positive(b.gain, std::string(name) + ".gain", "-");
      require_positive(b.f1_hz, std::string(name) + ".f1_hz", "Hz");
      require_positive(b.f2_hz, std::string(name) + ".f2_hz", "Hz");
      require_positive(b.zeta1, std::string(name) + ".zeta1", "-");
      require_positive(b.zeta2, std::string(name) + ".zeta2", "-");
    }
  }
  require_positive(w.rho_gimbal, "weights.rho_gimbal", "-");
  require_positive(w.rho_lens, "weights.rho_lens", "-");
  require_positive(w.coarse_bandwidth_hz, "weights.coarse_bandwidth_hz", "Hz");
  require_positive(w.overall_bandwidth_hz, "weights.overall_bandwidth_hz", "Hz");
  if (w.auto_rho && !(w.overall_bandwidth_hz > w.coarse_bandwidth_hz))
    throw InvalidInput(
        "weights: overall_bandwidth_hz must exceed coarse_bandwidth_hz (the fine "
        "stage extends the coarse loop)");

  const PerformanceConfig& p = config.performance;
  if (!(p.peak_sensitivity > 1.0))
    throw InvalidInput("performance.peak_sensitivity: expected Ms > 1, got " +
                       std::to_string(p.peak_sensitivity));
  require_positive(p.bandwidth, "performance.bandwidth", "rad/s");
  if (!(p.dc_sensitivity > 0.0 && p.dc_sensitivity < 1.0))
    throw InvalidInput("performance.dc_sensitivity: expected 0 < A < 1, got " +
                       std::to_string(p.dc_sensitivity));

  require_positive(config.suboptimality, "synthesis.suboptimality",
                   "- (gamma = (1 + delta) gamma_opt; delta = 0 blows the gains up)");
  if (!(config.relative_tolerance >= 1e-12 && config.relative_tolerance <= 0.1))
    throw InvalidInput("synthesis.relative_tolerance: expected 1e-12 .. 0.1, got " +
                       std::to_string(config.relative_tolerance));
  require_positive(config.control_period, "controller.sample_time", "s");
  validate(config.adaptation);
  // Without the Nyquist bounds: a sample time too slow for the loop is named by the design
  // (controller.sample_time) before the sensors' bandwidths are checked against it.
  config.sensors.validate(0.0);
}

void read_sensor_settings(const json& sensors, SensorSettings& target, const std::string& prefix) {
  reject_unknown(sensors,
                 {"ideal", "seed", "encoder_bits", "gyro_noise_density", "gyro_bandwidth_hz",
                  "relative_rate_cutoff_hz", "lens_noise_rms", "lens_resolution",
                  "lens_rate_cutoff_hz", "computation_delay", "dac_bits"},
                 prefix);
  if (sensors.contains("ideal")) {
    const json& value = sensors.at("ideal");
    if (!value.is_boolean())
      throw InvalidInput(prefix + "ideal: expected true or false, got " + describe(value));
    target.ideal = value.get<bool>();
  }
  if (sensors.contains("seed")) {
    const json& value = sensors.at("seed");
    if (!value.is_number_integer() || (!value.is_number_unsigned() && value.get<long long>() < 0))
      throw InvalidInput(prefix + "seed: expected an integer >= 0, got " + describe(value));
    target.seed = value.get<std::uint64_t>();
  }
  read(sensors, "encoder_bits", target.encoder_bits, prefix);
  read(sensors, "gyro_noise_density", target.gyro_noise_density, prefix);
  read(sensors, "gyro_bandwidth_hz", target.gyro_bandwidth_hz, prefix);
  read(sensors, "relative_rate_cutoff_hz", target.relative_rate_cutoff_hz, prefix);
  read(sensors, "lens_noise_rms", target.lens_noise_rms, prefix);
  read(sensors, "lens_resolution", target.lens_resolution, prefix);
  read(sensors, "lens_rate_cutoff_hz", target.lens_rate_cutoff_hz, prefix);
  read(sensors, "computation_delay", target.computation_delay, prefix);
  read(sensors, "dac_bits", target.dac_bits, prefix);
}

json sensor_settings_to_json(const SensorSettings& s) {
  return {{"ideal", s.ideal},
          {"seed", s.seed},
          {"encoder_bits", s.encoder_bits},
          {"gyro_noise_density", s.gyro_noise_density},
          {"gyro_bandwidth_hz", s.gyro_bandwidth_hz},
          {"relative_rate_cutoff_hz", s.relative_rate_cutoff_hz},
          {"lens_noise_rms", s.lens_noise_rms},
          {"lens_resolution", s.lens_resolution},
          {"lens_rate_cutoff_hz", s.lens_rate_cutoff_hz},
          {"computation_delay", s.computation_delay},
          {"dac_bits", s.dac_bits}};
}

DesignConfig config_from_json(const json& document, const std::filesystem::path& base) {
  if (!document.is_object()) throw InvalidInput("configuration: expected a JSON object");
  DesignConfig config;  // FRF file lists stay empty unless given
  reject_unknown(document,
                 {"recipe", "description", "plant", "measured", "weights", "performance",
                  "synthesis", "controller", "adaptation", "sensors"},
                 "");
  // `kestrel design` dispatches on recipe (kestrel/design/loop_config.hpp); this is its default.
  if (document.contains("recipe") && document.at("recipe") != "dualstage")
    throw InvalidInput("recipe: expected \"dualstage\" here, got " +
                       describe(document.at("recipe")));

  read_plant_parameters(section(document, "plant", ""), config.nominal, "plant.");

  const json& measured = section(document, "measured", "");
  reject_unknown(measured,
                 {"gimbal_resonance", "lens_resonance", "coil_pole_hz", "delay", "pade_order"},
                 "measured.");
  UnmodeledDynamics& u = config.measured;
  for (const auto& [key, pair] :
       {std::pair{"gimbal_resonance", &u.gimbal}, std::pair{"lens_resonance", &u.lens}}) {
    const json& r = section(measured, key, "measured.");
    const std::string rp = std::string("measured.") + key + ".";
    reject_unknown(r, {"zero_hz", "pole_hz", "damping"}, rp);
    read(r, "zero_hz", pair->zero_hz, rp);
    read(r, "pole_hz", pair->pole_hz, rp);
    read(r, "damping", pair->damping, rp);
  }
  read(measured, "coil_pole_hz", u.coil_pole_hz, "measured.");
  read(measured, "delay", u.delay, "measured.");
  read(measured, "pade_order", u.pade_order, "measured.");

  const json& weights = section(document, "weights", "");
  reject_unknown(weights,
                 {"source", "gimbal_frf", "lens_frf", "fit_min_hz", "fit_max_hz", "max_order",
                  "max_zero_hz", "target_excess_db", "fit_target", "gimbal_fit", "lens_fit",
                  "gimbal_biquad", "lens_biquad", "rho_gimbal", "rho_lens", "coarse_bandwidth_hz",
                  "overall_bandwidth_hz", "frf_columns"},
                 "weights.");
  WeightConfig& w = config.weights;
  if (weights.contains("source")) {
    const json& source = weights.at("source");
    if (source == "measured_frf") {
      w.source = WeightSource::measured_frf;
    } else if (source == "biquad") {
      w.source = WeightSource::biquad;
    } else {
      throw InvalidInput("weights.source: expected \"measured_frf\" or \"biquad\", got " +
                         describe(source));
    }
  }
  if (weights.contains("gimbal_frf"))
    w.gimbal_frf = read_paths(weights, "gimbal_frf", base, "weights.");
  if (weights.contains("lens_frf")) w.lens_frf = read_paths(weights, "lens_frf", base, "weights.");
  if (weights.contains("frf_columns"))
    w.frf_csv = read_frf_columns(section(weights, "frf_columns", "weights."), "weights.frf_columns.");
  read(weights, "fit_min_hz", w.fit_min_hz, "weights.");
  read(weights, "fit_max_hz", w.fit_max_hz, "weights.");
  read(weights, "max_order", w.max_order, "weights.");
  read(weights, "max_zero_hz", w.max_zero_hz, "weights.");
  read(weights, "target_excess_db", w.target_excess_db, "weights.");
  if (weights.contains("fit_target")) {
    const json& target = weights.at("fit_target");
    if (target == "running_max") {
      w.fit_target = FitTarget::running_max;
    } else if (target == "radius") {
      w.fit_target = FitTarget::radius;
    } else {
      throw InvalidInput("weights.fit_target: expected \"running_max\" or \"radius\", got " +
                         describe(target));
    }
  }
  for (const auto& [key, stage] :
       {std::pair{"gimbal_fit", &w.gimbal_fit}, std::pair{"lens_fit", &w.lens_fit}}) {
    const json& f = section(weights, key, "weights.");
    const std::string fp = std::string("weights.") + key + ".";
    reject_unknown(f, {"fit_min_hz", "fit_max_hz", "max_order", "max_zero_hz", "target_excess_db"},
                   fp);
    const auto read_optional = [&](const char* field, auto& target) {
      if (!f.contains(field)) return;
      typename std::remove_reference_t<decltype(target)>::value_type value{};
      read(f, field, value, fp);
      target = value;
    };
    read_optional("fit_min_hz", stage->fit_min_hz);
    read_optional("fit_max_hz", stage->fit_max_hz);
    read_optional("max_order", stage->max_order);
    read_optional("max_zero_hz", stage->max_zero_hz);
    read_optional("target_excess_db", stage->target_excess_db);
  }
  for (const auto& [key, biquad] :
       {std::pair{"gimbal_biquad", &w.gimbal_biquad}, std::pair{"lens_biquad", &w.lens_biquad}}) {
    const json& b = section(weights, key, "weights.");
    const std::string bp = std::string("weights.") + key + ".";
    reject_unknown(b, {"gain", "f1_hz", "zeta1", "f2_hz", "zeta2"}, bp);
    read(b, "gain", biquad->gain, bp);
    read(b, "f1_hz", biquad->f1_hz, bp);
    read(b, "zeta1", biquad->zeta1, bp);
    read(b, "f2_hz", biquad->f2_hz, bp);
    read(b, "zeta2", biquad->zeta2, bp);
  }
  for (const auto& [key, rho] :
       {std::pair{"rho_gimbal", &w.rho_gimbal}, std::pair{"rho_lens", &w.rho_lens}}) {
    if (!weights.contains(key)) continue;
    const json& value = weights.at(key);
    if (value == "auto") {
      w.auto_rho = true;
    } else if (value.is_number()) {
      *rho = value.get<double>();
      w.auto_rho = false;
    } else {
      throw InvalidInput(std::string("weights.") + key + ": expected a number or \"auto\", got " +
                         describe(value));
    }
  }
  read(weights, "coarse_bandwidth_hz", w.coarse_bandwidth_hz, "weights.");
  read(weights, "overall_bandwidth_hz", w.overall_bandwidth_hz, "weights.");

  const json& performance = section(document, "performance", "");
  reject_unknown(performance, {"peak_sensitivity", "bandwidth", "dc_sensitivity"}, "performance.");
  read(performance, "peak_sensitivity", config.performance.peak_sensitivity, "performance.");
  read(performance, "bandwidth", config.performance.bandwidth, "performance.");
  read(performance, "dc_sensitivity", config.performance.dc_sensitivity, "performance.");

  const json& synthesis = section(document, "synthesis", "");
  reject_unknown(synthesis, {"suboptimality", "relative_tolerance"}, "synthesis.");
  read(synthesis, "suboptimality", config.suboptimality, "synthesis.");
  read(synthesis, "relative_tolerance", config.relative_tolerance, "synthesis.");
  const json& controller = section(document, "controller", "");
  reject_unknown(controller, {"sample_time"}, "controller.");
  read(controller, "sample_time", config.control_period, "controller.");

  config.adaptation = default_adaptation(config.nominal);
  read_adaptation_settings(section(document, "adaptation", ""), config.adaptation, "adaptation.");
  read_sensor_settings(section(document, "sensors", ""), config.sensors, "sensors.");
  validate(config);
  return config;
}

DesignConfig read_config(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path))
    throw InvalidInput(path.string() + ": cannot open the configuration file");
  const json document = io::read_document(path);  // its messages start with the path
  try {
    return config_from_json(document, path.parent_path());
  } catch (const InvalidInput& error) {
    throw InvalidInput(path.string() + ": " + error.what());
  }
}

StageFitSettings stage_fit_settings(const WeightConfig& weights, const StageFitOverrides& stage) {
  StageFitSettings s;
  s.fit_min_hz = stage.fit_min_hz.value_or(weights.fit_min_hz);
  s.fit_max_hz = stage.fit_max_hz.value_or(weights.fit_max_hz);
  s.max_order = stage.max_order.value_or(weights.max_order);
  s.max_zero_hz = stage.max_zero_hz.value_or(weights.max_zero_hz);
  s.target_excess_db = stage.target_excess_db.value_or(weights.target_excess_db);
  return s;
}

json config_to_json(const DesignConfig& config) {
  const WeightConfig& w = config.weights;
  auto paths = [](const std::vector<std::filesystem::path>& list) {
    json out = json::array();
    for (const auto& p : list) out.push_back(p.string());
    return out;
  };
  auto biquad = [](const BiquadWeight& b) {
    return json{{"gain", b.gain},
                {"f1_hz", b.f1_hz},
                {"zeta1", b.zeta1},
                {"f2_hz", b.f2_hz},
                {"zeta2", b.zeta2}};
  };
  auto resonance = [](const ResonancePair& r) {
    return json{{"zero_hz", r.zero_hz}, {"pole_hz", r.pole_hz}, {"damping", r.damping}};
  };
  json out;
  out["plant"] = plant_parameters_to_json(config.nominal);
  out["measured"] = {{"gimbal_resonance", resonance(config.measured.gimbal)},
                     {"lens_resonance", resonance(config.measured.lens)},
                     {"coil_pole_hz", config.measured.coil_pole_hz},
                     {"delay", config.measured.delay},
                     {"pade_order", config.measured.pade_order}};
  out["weights"] = {
      {"source", w.source == WeightSource::measured_frf ? "measured_frf" : "biquad"},
      {"gimbal_frf", paths(w.gimbal_frf)},
      {"lens_frf", paths(w.lens_frf)},
      {"fit_min_hz", w.fit_min_hz},
      {"fit_max_hz", w.fit_max_hz},
      {"max_order", w.max_order},
      {"max_zero_hz", w.max_zero_hz},
      {"target_excess_db", w.target_excess_db},
      {"fit_target", w.fit_target == FitTarget::running_max ? "running_max" : "radius"},
      {"gimbal_biquad", biquad(w.gimbal_biquad)},
      {"lens_biquad", biquad(w.lens_biquad)},
      {"rho_gimbal", w.auto_rho ? json("auto") : json(w.rho_gimbal)},
      {"rho_lens", w.auto_rho ? json("auto") : json(w.rho_lens)},
      {"coarse_bandwidth_hz", w.coarse_bandwidth_hz},
      {"overall_bandwidth_hz", w.overall_bandwidth_hz}};
  // Only when set: the configuration of the bundled run stays as it was.
  if (const json columns = frf_columns_to_json(w.frf_csv); !columns.empty())
    out["weights"]["frf_columns"] = columns;
  // Per-stage fit settings only where given (a configuration without them prints as before).
  auto overrides = [](const StageFitOverrides& o) {
    json out = json::object();
    if (o.fit_min_hz) out["fit_min_hz"] = *o.fit_min_hz;
    if (o.fit_max_hz) out["fit_max_hz"] = *o.fit_max_hz;
    if (o.max_order) out["max_order"] = *o.max_order;
    if (o.max_zero_hz) out["max_zero_hz"] = *o.max_zero_hz;
    if (o.target_excess_db) out["target_excess_db"] = *o.target_excess_db;
    return out;
  };
  if (!w.gimbal_fit.empty()) out["weights"]["gimbal_fit"] = overrides(w.gimbal_fit);
  if (!w.lens_fit.empty()) out["weights"]["lens_fit"] = overrides(w.lens_fit);
  out["performance"] = {{"peak_sensitivity", config.performance.peak_sensitivity},
                        {"bandwidth", config.performance.bandwidth},
                        {"dc_sensitivity", config.performance.dc_sensitivity}};
  out["synthesis"] = {{"suboptimality", config.suboptimality},
                      {"relative_tolerance", config.relative_tolerance}};
  out["controller"] = {{"sample_time", config.control_period}};
  out["adaptation"] = adaptation_settings_to_json(config.adaptation);
  out["sensors"] = sensor_settings_to_json(config.sensors);
  return out;
}

}  // namespace kestrel::dualstage
