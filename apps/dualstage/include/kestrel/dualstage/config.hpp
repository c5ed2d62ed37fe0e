// The dual-stage design configuration: everything `kestrel dualstage design` needs, with the
// defaults of docs/dualstage-model.md (decisions in docs/dualstage.md).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "kestrel/dualstage/design.hpp"
#include "kestrel/dualstage/parameters.hpp"
#include "kestrel/dualstage/sensing.hpp"
#include "kestrel/dualstage/unmodeled_dynamics.hpp"
#include "kestrel/weights/frf_readers.hpp"

namespace kestrel::dualstage {

// How W1 = diag(rho_G W_G, rho_M W_M) is obtained.
enum class WeightSource {
  measured_frf,  // certified fit to the additive radius of measured FRFs (weights floor)
  biquad,        // the fixed biquads of section 4 (k, f1, zeta1, f2, zeta2 below)
};

// The curve a measured_frf weight is fitted to (and certified against), both >= the radius.
enum class FitTarget {
  // max of the radius over [fit_min_hz, w]: W1 never drops below the uncertainty seen at lower
  // frequencies. In this state-feedback set-up W1 is the only control-effort penalty and gamma
  // is pinned by |W1| at low frequency (v must cancel w there), so a W1 that dips between the
  // low-frequency deviation and the resonances leaves the crossover band unpenalized: the coarse
  // loop then ignores rho (docs/dualstage.md, "Fit target").
  running_max,
  radius,  // the radius itself (tightest overbound; the loop bandwidths then follow its shape)
};

// W(s) = k (w2/w1)^2 (s^2 + 2 zeta1 w1 s + w1^2)/(s^2 + 2 zeta2 w2 s + w2^2): DC gain k, in the
// virtual-input units of v (section 4).
struct BiquadWeight {
  double gain = 0.0;
  double f1_hz = 0.0, zeta1 = 0.0, f2_hz = 0.0, zeta2 = 0.0;
};

// Per-stage W1 fit settings (weights.gimbal_fit / weights.lens_fit): each key given replaces the
// shared weights.<key> for that stage only; a key not given keeps the shared value.
struct StageFitOverrides {
  std::optional<double> fit_min_hz, fit_max_hz, max_zero_hz, target_excess_db;
  std::optional<int> max_order;
  bool empty() const {
    return !fit_min_hz && !fit_max_hz && !max_zero_hz && !target_excess_db && !max_order;
  }
};

// The W1 fit settings one stage uses (stage_fit_settings).
struct StageFitSettings {
  double fit_min_hz = 0.0, fit_max_hz = 0.0;
  int max_order = 0;
  double max_zero_hz = 0.0, target_excess_db = 0.0;
};

struct WeightConfig {
  WeightSource source = WeightSource::measured_frf;
  std::vector<std::filesystem::path> gimbal_frf;  // theta/umy [rad/V] runs
  std::vector<std::filesystem::path> lens_frf;    // LOS theta_f/uf [rad/V] runs
  // "frf_columns": the CSV column mapping of those files where their headers are not recognised
  // (frequency, frequency_unit hz|rad/s, magnitude, magnitude_unit dB|linear, phase,
  // phase_unit deg|rad, real, imaginary); empty: found from the header.
  weights::FrfCsvOptions frf_csv;
  // The band the weights are fitted (and certified) on. Below a few Hz the additive deviation of
  // an integrating plant's H1 estimate is its random error (about 1 percent of |G| ~ 1/w^2),
  // which is measurement noise, not plant uncertainty (docs/dualstage.md).
  double fit_min_hz = 3.0;
  double fit_max_hz = 5000.0;
  int max_order = 6;
  // The closed loop has poles at the zeros of W1; fitted zeros above this frequency (where no
  // data constrains them) are moved down to it, which only raises |W1| (docs/dualstage.md).
  // 1350 Hz = 8482 rad/s: Ts |lambda| = 0.85 at 10 kHz, the section 4 lens biquad's zero.
  double max_zero_hz = 1350.0;
  double target_excess_db = 6.0;
  FitTarget fit_target = FitTarget::running_max;
  StageFitOverrides gimbal_fit, lens_fit;  // per-stage fit settings over the shared ones above
  BiquadWeight gimbal_biquad{5.12e-5, 270.0, 0.2, 108.0, 0.3};
  BiquadWeight lens_biquad{2.66e-7, 1350.0, 1.0, 540.0, 0.3};
  // rho >= 1 scales each weight (section 4 "design knobs"); auto_rho picks them so that the
  // closed loop lands on the bandwidth targets.
  double rho_gimbal = 8.0;
  double rho_lens = 22.0;
  bool auto_rho = true;
  double coarse_bandwidth_hz = 25.0;    // target of |theta/yd| (feedback only)
  double overall_bandwidth_hz = 103.0;  // target of |yT/yd|
};

// The fit settings of one stage: the shared weights.<key> values with the stage's overrides.
StageFitSettings stage_fit_settings(const WeightConfig& weights, const StageFitOverrides& stage);

// W2 of equation (23), used on both e and ec.
struct PerformanceConfig {
  double peak_sensitivity = 1.5;  // Ms
  double bandwidth = 50.24;       // wb [rad/s]
  double dc_sensitivity = 0.01;   // A
};

struct DesignConfig {
  PlantParameters nominal;
  UnmodeledDynamics measured;  // the "measured" plant of the robust-stability checks
  WeightConfig weights;
  PerformanceConfig performance;
  double suboptimality = 1.0;        // gamma = (1 + delta) gamma_opt (section 5: 2 gamma_min)
  double relative_tolerance = 1e-6;  // bisection on gamma
  double control_period = 1e-4;      // [s]
  AdaptationSettings adaptation;     // default_adaptation(nominal) unless configured
  // The measurement channel the time-domain runs of `kestrel design` simulate (section
  // "sensors"; realistic by default, docs/user-guide.md); the ideal channel is run beside it.
  SensorSettings sensors;
};

// The bundled default: section 3 parameters, weights fitted from data/frf/ of source_dir.
DesignConfig default_config(const std::filesystem::path& source_dir);

// Reads a JSON, YAML or TOML configuration (by extension: io::read_document); missing fields keep the defaults of DesignConfig, except that the
// FRF file lists are empty unless given (relative paths resolve against base, the directory of
// the file). Throws
// InvalidInput naming the field: negative inertia, inverted bounds, a sample time too slow ...
DesignConfig read_config(const std::filesystem::path& path);
DesignConfig config_from_json(const nlohmann::json& document, const std::filesystem::path& base);
nlohmann::json config_to_json(const DesignConfig& config);

// Throws InvalidInput unless every parameter is physically meaningful.
void validate(const DesignConfig& config);
void validate(const PlantParameters& plant);          // fields named "plant.gimbal.inertia" ...
void validate(const AdaptationSettings& adaptation);  // "adaptation.theta_y2: inverted bounds" ...

// The "plant" and "adaptation" sections, shared by configuration and design files. Readers
// keep the target's values for missing fields and name fields as prefix + key.
void read_plant_parameters(const nlohmann::json& plant, PlantParameters& target,
                           const std::string& prefix);
nlohmann::json plant_parameters_to_json(const PlantParameters& plant);
void read_adaptation_settings(const nlohmann::json& adaptation, AdaptationSettings& target,
                              const std::string& prefix);
nlohmann::json adaptation_settings_to_json(const AdaptationSettings& adaptation);
// The "sensors" section (sensing.hpp), read the same way.
void read_sensor_settings(const nlohmann::json& sensors, SensorSettings& target,
                          const std::string& prefix);
nlohmann::json sensor_settings_to_json(const SensorSettings& sensors);

}  // namespace kestrel::dualstage
