#include "kestrel/design/loop_config.hpp"

#include <cmath>
#include <initializer_list>
#include <sstream>
#include <string_view>

#include "kestrel/io/json_fields.hpp"
#include "kestrel/io/structured_document.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::design {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The rule of thumb of sampled-data design: a sampling rate of at least ten times the
// crossover keeps the ZOH and computation-delay phase lag at the crossover below ~50 deg.
constexpr double kMinSamplesPerCrossover = 10.0;

std::string describe(const json& value) {
  std::string text = value.dump();
  return text.size() > 40 ? text.substr(0, 40) + "..." : text;
}

std::string number_text(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

// A misspelt key would silently keep a default: every key must be one this reader knows
// (near misses get a "did you mean").
void reject_unknown(const json& object, std::initializer_list<std::string_view> known,
                    const std::string& prefix) {
  io::reject_near_miss_fields(object, known, prefix);
  for (auto it = object.begin(); it != object.end(); ++it) {
    bool found = false;
    for (std::string_view key : known) found = found || it.key() == key;
    if (found) continue;
    std::string list;
    for (std::string_view key : known) list += (list.empty() ? "" : ", ") + std::string(key);
    throw InvalidInput(prefix + it.key() + ": unknown field (expected one of " + list + ")");
  }
}

const json& section(const json& document, const char* key, const std::string& prefix) {
  static const json empty = json::object();
  if (!document.contains(key)) return empty;
  const json& value = document.at(key);
  if (!value.is_object())
    throw InvalidInput(prefix + key + ": expected a mapping, got " + describe(value));
  return value;
}

double positive(const json& object, const char* key, const std::string& prefix,
                std::optional<double> fallback) {
  if (!object.contains(key)) {
    if (!fallback) throw InvalidInput(prefix + key + ": required (a positive number)");
    return *fallback;
  }
  const json& value = object.at(key);
  if (!value.is_number())
    throw InvalidInput(prefix + key + ": expected a positive number, got " + describe(value));
  const double x = value.get<double>();
  if (!(x > 0.0) || !std::isfinite(x))
    throw InvalidInput(prefix + key + ": expected a positive value, got " + number_text(x));
  return x;
}

int integer(const json& object, const char* key, const std::string& prefix, int fallback,
            int lowest, int highest) {
  if (!object.contains(key)) return fallback;
  const json& value = object.at(key);
  if (!value.is_number_integer())
    throw InvalidInput(prefix + key + ": expected an integer, got " + describe(value));
  const long long x = value.get<long long>();
  if (x < lowest || x > highest)
    throw InvalidInput(prefix + key + ": expected an integer in [" + std::to_string(lowest) + ", " +
                       std::to_string(highest) + "], got " + std::to_string(x));
  return static_cast<int>(x);
}

// "auto" (-1) or an integer in [lowest, highest].
int order(const json& object, const char* key, const std::string& prefix, int lowest, int highest) {
  if (object.contains(key) && object.at(key).is_string()) {
    if (object.at(key).get<std::string>() == "auto") return -1;
    throw InvalidInput(prefix + key + ": expected \"auto\" or an integer, got " +
                       describe(object.at(key)));
  }
  return integer(object, key, prefix, -1, lowest, highest);
}

std::string choice(const json& object, const char* key, const std::string& prefix,
                   std::initializer_list<const char*> allowed) {
  const std::string first = *allowed.begin();
  if (!object.contains(key)) return first;
  const json& value = object.at(key);
  std::string list;
  for (const char* a : allowed) list += (list.empty() ? "\"" : " | \"") + std::string(a) + "\"";
  if (value.is_string())
    for (const char* a : allowed)
      if (value.get<std::string>() == a) return a;
  throw InvalidInput(prefix + key + ": expected " + list + ", got " + describe(value));
}

fs::path existing_file(const json& value, const std::string& field, const fs::path& base) {
  if (!value.is_string() || value.get<std::string>().empty())
    throw InvalidInput(field + ": expected a file name, got " + describe(value));
  const fs::path given = value.get<std::string>();
  const fs::path path = (given.is_absolute() ? given : base / given).lexically_normal();
  if (!fs::is_regular_file(path))
    throw InvalidInput(field + ": cannot open '" + path.string() + "'");
  return path;
}

}  // namespace

Recipe config_recipe(const fs::path& path) {
  // A file that cannot be read or parsed goes to the default recipe, whose first stage reports
  // it as it always has.
  json document;
  try {
    document = io::read_document(path);
  } catch (const std::exception&) {
    return Recipe::dualstage;
  }
  if (!document.is_object() || !document.contains("recipe")) return Recipe::dualstage;
  const json& value = document.at("recipe");
  if (value == "dualstage") return Recipe::dualstage;
  if (value == "loop") return Recipe::loop;
  throw InvalidInput(path.string() + ": recipe: expected \"dualstage\" or \"loop\", got " +
                     describe(value));
}

LoopConfig loop_config_from_json(const json& document, const fs::path& base) {
  if (!document.is_object()) throw InvalidInput("configuration: expected a mapping");
  reject_unknown(document,
                 {"recipe", "description", "plant", "uncertainty", "performance", "effort",
                  "controller", "synthesis"},
                 "");
  LoopConfig config;
  if (document.contains("recipe") && document.at("recipe") != "loop")
    throw InvalidInput("recipe: expected \"loop\", got " + describe(document.at("recipe")));
  if (document.contains("description")) {
    if (!document.at("description").is_string())
      throw InvalidInput("description: expected a string, got " +
                         describe(document.at("description")));
    config.description = document.at("description").get<std::string>();
  }

  const json& plant = section(document, "plant", "");
  reject_unknown(
      plant, {"frf", "nominal", "nominal_order", "nominal_max_order", "delay", "delay_pade_order"},
      "plant.");
  if (!plant.contains("frf")) throw InvalidInput("plant.frf: required (a list of FRF files)");
  const json& frf = plant.at("frf");
  if (!frf.is_array() || frf.empty())
    throw InvalidInput("plant.frf: expected a non-empty list of file names, got " + describe(frf));
  for (std::size_t k = 0; k < frf.size(); ++k)
    config.frf.push_back(existing_file(frf[k], "plant.frf[" + std::to_string(k) + "]", base));
  if (plant.contains("nominal"))
    config.nominal = existing_file(plant.at("nominal"), "plant.nominal", base);
  config.nominal_order = order(plant, "nominal_order", "plant.", 1, 40);
  config.nominal_max_order = integer(plant, "nominal_max_order", "plant.", 12, 1, 40);
  if (plant.contains("delay")) {
    const json& delay = plant.at("delay");
    if (delay.is_string() && delay.get<std::string>() == "auto") {
      config.nominal_delay.reset();
    } else if (delay.is_number() && delay.get<double>() >= 0.0 &&
               std::isfinite(delay.get<double>())) {
      config.nominal_delay = delay.get<double>();
    } else {
      throw InvalidInput("plant.delay: expected \"auto\" or a delay >= 0 [s], got " +
                         describe(delay));
    }
  }
  config.delay_pade_order = integer(plant, "delay_pade_order", "plant.", 3, 1, 10);
  if (config.nominal && (plant.contains("nominal_order") || plant.contains("nominal_max_order") ||
                         plant.contains("delay")))
    throw InvalidInput(
        "plant.nominal: given with nominal_order/nominal_max_order/delay, which only apply "
        "when the nominal is identified from the FRFs (leave them out or drop plant.nominal)");

  const json& uncertainty = section(document, "uncertainty", "");
  reject_unknown(uncertainty, {"form", "order", "max_order", "target_excess_db", "min_damping"},
                 "uncertainty.");
  config.form =
      choice(uncertainty, "form", "uncertainty.", {"additive", "multiplicative"}) == "additive"
          ? weights::UncertaintyForm::kAdditive
          : weights::UncertaintyForm::kInputMultiplicative;
  config.uncertainty_order = order(uncertainty, "order", "uncertainty.", 0, 20);
  config.uncertainty_max_order = integer(uncertainty, "max_order", "uncertainty.", 4, 0, 20);
  if (config.uncertainty_order > config.uncertainty_max_order) {
    if (uncertainty.contains("max_order"))
      throw InvalidInput("uncertainty.order: expected at most uncertainty.max_order = " +
                         std::to_string(config.uncertainty_max_order) + ", got " +
                         std::to_string(config.uncertainty_order));
    config.uncertainty_max_order = config.uncertainty_order;  // a fixed order needs no search
  }
  config.target_excess_db = positive(uncertainty, "target_excess_db", "uncertainty.", 6.0);
  config.min_damping = positive(uncertainty, "min_damping", "uncertainty.", 0.05);
  if (config.min_damping >= 1.0)
    throw InvalidInput("uncertainty.min_damping: expected a value in (0, 1), got " +
                       number_text(config.min_damping));

  const json& performance = section(document, "performance", "");
  reject_unknown(performance, {"dc_gain", "crossover_hz", "hf_gain", "order"}, "performance.");
  config.dc_gain = positive(performance, "dc_gain", "performance.", 1000.0);
  config.crossover_hz = positive(performance, "crossover_hz", "performance.", std::nullopt);
  config.hf_gain = positive(performance, "hf_gain", "performance.", 0.5);
  config.performance_order = integer(performance, "order", "performance.", 1, 1, 20);
  if (!(config.dc_gain > 1.0 && config.hf_gain < 1.0))
    throw InvalidInput(
        "performance: expected dc_gain > 1 > hf_gain (|S| small at low "
        "frequency, peak |S| <= 1/hf_gain), got dc_gain " +
        number_text(config.dc_gain) + ", hf_gain " + number_text(config.hf_gain));

  const json& effort = section(document, "effort", "");
  reject_unknown(effort, {"gain"}, "effort.");
  if (effort.contains("gain")) config.effort_gain = positive(effort, "gain", "effort.", 0.0);
  if (config.form == weights::UncertaintyForm::kInputMultiplicative && !config.effort_gain)
    throw InvalidInput(
        "effort.gain: required with uncertainty.form multiplicative (the weight "
        "on K S is then the only term that makes the synthesis regular)");

  const json& controller = section(document, "controller", "");
  reject_unknown(controller, {"sample_time", "computation_delay", "discretization"}, "controller.");
  config.sample_time = positive(controller, "sample_time", "controller.", std::nullopt);
  config.computation_delay = integer(controller, "computation_delay", "controller.", 1, 0, 100);
  config.discretization =
      choice(controller, "discretization", "controller.", {"tustin", "zoh"}) == "tustin"
          ? ControllerDiscretization::tustin
          : ControllerDiscretization::zoh;
  if (1.0 / config.sample_time < kMinSamplesPerCrossover * config.crossover_hz)
    throw InvalidInput("controller.sample_time: expected a sampling rate of at least " +
                       number_text(kMinSamplesPerCrossover) + " x performance.crossover_hz = " +
                       number_text(kMinSamplesPerCrossover * config.crossover_hz) + " Hz, got 1/" +
                       number_text(config.sample_time) +
                       " s = " + number_text(1.0 / config.sample_time) + " Hz");

  const json& synthesis = section(document, "synthesis", "");
  reject_unknown(synthesis, {"suboptimality"}, "synthesis.");
  if (synthesis.contains("suboptimality")) {
    const json& value = synthesis.at("suboptimality");
    if (!value.is_number() || !(value.get<double>() >= 0.0) || value.get<double>() > 10.0)
      throw InvalidInput("synthesis.suboptimality: expected a number in [0, 10], got " +
                         describe(value));
    config.suboptimality = value.get<double>();
  }
  return config;
}

LoopConfig read_loop_config(const fs::path& path) {
  if (!fs::is_regular_file(path))
    throw InvalidInput(path.string() + ": cannot open the configuration file");
  const json document = io::read_document(path);  // its messages start with the path
  try {
    return loop_config_from_json(document, path.parent_path());
  } catch (const InvalidInput& error) {
    throw InvalidInput(path.string() + ": " + error.what());
  }
}

json loop_config_to_json(const LoopConfig& config) {
  json frf = json::array();
  for (const fs::path& path : config.frf) frf.push_back(path.string());
  json plant = {{"frf", frf}};
  if (config.nominal) {
    plant["nominal"] = config.nominal->string();
  } else {
    plant["nominal_order"] = config.nominal_order < 0 ? json("auto") : json(config.nominal_order);
    plant["nominal_max_order"] = config.nominal_max_order;
    plant["delay"] = config.nominal_delay ? json(*config.nominal_delay) : json("auto");
  }
  plant["delay_pade_order"] = config.delay_pade_order;
  json out = {
      {"recipe", "loop"},
      {"plant", plant},
      {"uncertainty",
       {{"form",
         config.form == weights::UncertaintyForm::kAdditive ? "additive" : "multiplicative"},
        {"order", config.uncertainty_order < 0 ? json("auto") : json(config.uncertainty_order)},
        {"max_order", config.uncertainty_max_order},
        {"target_excess_db", config.target_excess_db},
        {"min_damping", config.min_damping}}},
      {"performance",
       {{"dc_gain", config.dc_gain},
        {"crossover_hz", config.crossover_hz},
        {"hf_gain", config.hf_gain},
        {"order", config.performance_order}}},
      {"controller",
       {{"sample_time", config.sample_time},
        {"computation_delay", config.computation_delay},
        {"discretization",
         config.discretization == ControllerDiscretization::tustin ? "tustin" : "zoh"}}},
      {"synthesis", {{"suboptimality", config.suboptimality}}}};
  if (!config.description.empty()) out["description"] = config.description;
  if (config.effort_gain) out["effort"] = {{"gain", *config.effort_gain}};
  return out;
}

}  // namespace kestrel::design
