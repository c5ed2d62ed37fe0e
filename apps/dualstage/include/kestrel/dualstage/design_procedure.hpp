// The dual-stage H-inf design (docs/dualstage-model.md section 5, decisions in docs/dualstage.md):
// weights, augmented plant (21), gamma-iteration, gain, and the linear validation of the loop
// (bandwidths, sensitivity, stability on the measured plant, discrete-time check at the control
// rate, FRF winding-number check against the measured data).
//
// Linear analyses use the "feedback only" loop: the nominal (linear) compensation cancels the
// nominal linear plant terms, so each stage is a double integrator in the virtual input,
// theta'' = vy and (Ag eta)'' = vf; no yd'' feed-forward; the gimbal-to-lens coupling -L w' is
// left out (it is a disturbance of order 1e-8 m here, section 3).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/design.hpp"
#include "kestrel/lti/frequency_response_data.hpp"
#include "kestrel/lti/state_space.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "kestrel/weights/w1_fit.hpp"

namespace kestrel::dualstage {

// Nominal stage models in volts: gimbal umy -> [theta; omega], lens uf -> [Ag eta; Ag eta'].
lti::StateSpace gimbal_nominal_model(const GimbalParameters& gimbal);
lti::StateSpace lens_nominal_model(const LensParameters& lens);
// The same with the unmodeled dynamics of section 4 (resonance pairs, coil pole, Pade delay).
lti::StateSpace gimbal_measured_model(const GimbalParameters& gimbal, const UnmodeledDynamics& u);
lti::StateSpace lens_measured_model(const LensParameters& lens, const UnmodeledDynamics& u);

// The error dynamics x' = A x - D v + D w of equation (13) around a compensation, in the error
// coordinates x = [ec, ec', e, e'] with the virtual inputs vy = theta_yu umy, vf = Ag theta_fu uf:
// adaptive and nominal_linear cancel the nominal linear terms (two double integrators); none
// keeps them (ec'' = -vy - theta_y1 ec', phi'' = vf - theta_f1 phi - theta_f2 phi', phi = ec - e).
Matrix error_dynamics(const PlantParameters& nominal, Compensation compensation);

// Equation (21) with W1 (2 x 2 on v) and W2 (2 x 2 on [e; ec]): inputs [w (2); v (2)], outputs
// [z1 (2); z2 (2)], states [x (4); xW1; xW2]. A: the 4 x 4 error dynamics (error_dynamics);
// empty: the double integrators.
lti::StateSpace augmented_plant(const lti::StateSpace& W1, const lti::StateSpace& W2,
                                const Matrix& A = Matrix());

// The linear part of the runtime controller (nominal_linear compensation by default, or none;
// yd = 0) as a model from the measurements m = [theta, omega, Ag eta, Ag eta'] to [umy, uf];
// states [xW1; xW2].
lti::StateSpace feedback_controller(const Design& design,
                                    Compensation compensation = Compensation::nominal_linear);

// The loop of the nominal stages with inputs [yd, yd'] and outputs [theta, yT, e]; its responses
// to yd alone are T(jw) [1; jw]. nominal_linear: the stages are double integrators in v; none:
// the nominal linear plant terms stay (the loop H-raw and the conventional controller run).
lti::StateSpace reference_loop(const Design& design,
                               Compensation compensation = Compensation::nominal_linear);

struct ClosedLoopAnalysis {
  Vector frequencies_hz;
  Vector coarse;                     // |theta / yd|
  Vector overall;                    // |yT / yd|
  Vector sensitivity;                // |e / yd|
  double coarse_bandwidth_hz = 0.0;  // first -3 dB crossing (log-interpolated)
  double overall_bandwidth_hz = 0.0;
  double peak_sensitivity = 0.0;
  double peak_complementary = 0.0;  // max |yT / yd|
  double max_real_pole = 0.0;       // nominal continuous closed loop
  double fastest_pole = 0.0;        // max |lambda|
};
ClosedLoopAnalysis analyze_closed_loop(const Design& design, const Vector& frequencies_hz,
                                       Compensation compensation = Compensation::nominal_linear);

struct RobustnessCheck {
  double nominal_max_real_pole = 0.0;   // continuous, nominal plant + controller
  double measured_max_real_pole = 0.0;  // continuous, measured model (Pade delay)
  bool stable_on_measured = false;
  double nominal_discrete_radius = 0.0;   // max |lambda| at the control rate (ZOH, nominal)
  double measured_discrete_radius = 0.0;  // the same on the measured model
  // Winding number of det(I - C G_meas) / det(I - C G_nom) over the measured grid, per run (0
  // means the measured loop has as many unstable poles as the nominal one, i.e. none); and
  // min |det(I - C G_meas)| / |det(I - C G_nom)| over the grid.
  std::vector<int> frf_winding;
  double frf_min_ratio = 0.0;
  bool frf_check_passed = false;
  std::string message;
};
RobustnessCheck check_robustness(const Design& design, const DesignConfig& config,
                                 const std::vector<lti::FrequencyResponse>& gimbal_frf,
                                 const std::vector<lti::FrequencyResponse>& lens_frf);

// Max Re of the continuous loop of the design's controller (nominal compensation) around the
// measured stage models built from plant and unmodeled (>= 0: unstable).
double loop_max_real_pole(const Design& design, const PlantParameters& plant,
                          const UnmodeledDynamics& unmodeled);

// A weight of one stage in v units (before rho) with its provenance.
struct StageWeight {
  lti::StateSpace weight = lti::StateSpace::gain(Matrix::Ones(1, 1));
  std::optional<weights::W1FitResult> fit;  // measured_frf source
  Vector frequencies;                       // rad/s: the measured grid (empty for biquads)
  Vector radius;      // |G_i - G_nom| / (input gain), v units, held flat outside the fit band
  Vector fit_target;  // the curve W is fitted to and certified against (>= radius)
  double fit_min_hz = 0.0, fit_max_hz = 0.0;  // the measured points actually in the fit band
  int capped_zeros = 0;                       // fitted zeros moved down to weights.max_zero_hz
};

struct DesignReport {
  Design design;
  StageWeight gimbal_weight, lens_weight;
  double rho_gimbal = 0.0, rho_lens = 0.0;
  std::vector<std::string> rho_log;  // the auto-rho iterations
  lti::StateFeedbackResult synthesis;
  ClosedLoopAnalysis closed_loop;
  RobustnessCheck robustness;
};

// The whole design. Throws InvalidInput (bad configuration or data) or std::runtime_error
// naming the step that failed (no achievable gamma, loop unstable at the control rate ...).
DesignReport design_dualstage(const DesignConfig& config);

// The measured runs of one stage, each file read by its format (weights::read_frf_file: CSV
// with the configuration's column mapping, UFF, .mat), brought to one grid.
std::vector<lti::FrequencyResponse> read_measured_runs(
    const std::vector<std::filesystem::path>& paths, const weights::FrfCsvOptions& csv);

// The gain and gamma for given weights (one gamma-iteration); throws std::runtime_error when
// the synthesis fails.
// A: the error dynamics of the synthesis (error_dynamics; empty: the double integrators).
Design design_with_weights(const DesignConfig& config, const lti::StateSpace& W1,
                           const lti::StateSpace& W2, lti::StateFeedbackResult* synthesis = nullptr,
                           const Matrix& A = Matrix());

}  // namespace kestrel::dualstage
