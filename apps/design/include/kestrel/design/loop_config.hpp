// The configuration of `kestrel design` with `recipe: loop`: a single-loop output-feedback
// H-inf design for the user's own plant from measured FRFs (docs/user-guide.md, "Design for
// your own plant", lists every key with its default). Read from JSON, YAML or TOML
// (io::read_document: duplicate keys rejected); an unknown key, a wrong type or a value out of
// range is one InvalidInput naming the dotted field, e.g. "my.yaml: effort.gain: expected a
// positive value, got -1".
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "kestrel/weights/uncertainty.hpp"

namespace kestrel::design {

enum class Recipe { dualstage, loop };

// The `recipe` key of a configuration file (absent: dualstage, the seed's method; an
// unreadable or malformed file also gives dualstage, whose first stage reports it). Throws
// InvalidInput naming the file for a recipe other than "dualstage" or "loop".
Recipe config_recipe(const std::filesystem::path& path);

enum class ControllerDiscretization { tustin, zoh };

struct LoopConfig {
  std::string description;
  // plant
  std::vector<std::filesystem::path> frf;        // >= 1 measured runs (weights::read_frf_file)
  std::optional<std::filesystem::path> nominal;  // model file; absent: identified from frf
  int nominal_order = -1;                        // identification order; -1 = automatic
  int nominal_max_order = 12;                    // automatic identification: highest order tried
  std::optional<double> nominal_delay;           // s; absent: estimated (identification only)
  int delay_pade_order = 3;                      // Pade order of the identified delay in the model
  // uncertainty
  weights::UncertaintyForm form = weights::UncertaintyForm::kAdditive;  // or input multiplicative
  int uncertainty_order = -1;  // W1 order; -1 = automatic up to max_order
  int uncertainty_max_order = 4;
  double target_excess_db = 6.0;
  // Least damping of W1's sections. The controller inverts W1 on the K S channel (K ~ 1/W1 at
  // high frequency), so a lightly damped W1 zero pair (a sharp dip between two modes) becomes
  // a lightly damped controller pole pair that the discretization shifts off the dip.
  double min_damping = 0.05;
  // performance: makeweight(dc_gain, [crossover, 1], hf_gain, order) on S
  double dc_gain = 1000.0;
  double crossover_hz = 0.0;  // required
  double hf_gain = 0.5;
  int performance_order = 1;
  // effort: constant weight on K S (optional with the additive form, required with the
  // multiplicative form, where it is the only term that makes D12 full rank)
  std::optional<double> effort_gain;
  // controller
  double sample_time = 0.0;   // s, required
  int computation_delay = 1;  // samples between reading e[k] and applying u[k]
  ControllerDiscretization discretization = ControllerDiscretization::tustin;
  // synthesis
  double suboptimality = 0.05;  // the controller at (1 + delta) gamma_opt
};

// Throws InvalidInput "<path>: <field>: ..." (missing files included: "plant.frf[2]: cannot
// open 'x.csv'"). Relative file names are relative to the configuration's directory.
LoopConfig read_loop_config(const std::filesystem::path& path);
LoopConfig loop_config_from_json(const nlohmann::json& document, const std::filesystem::path& base);

// The configuration as read, defaults filled in (DIR/config.json).
nlohmann::json loop_config_to_json(const LoopConfig& config);

}  // namespace kestrel::design
