// Time-domain simulation of the discrete controller on the truth plant, and the scenarios of
// docs/dualstage-model.md section 8.
//
// The plant is integrated with classical RK4 at h = Ts / n (n = ceil(Ts / max_step), 10 us by
// default), the controller runs once per Ts on the state at t = k Ts and its output is held
// (ZOH). The lens delay of the unmodeled dynamics is a delay line on the held input, rounded
// to a whole number of integration steps (exact for 0.3 ms at 10 us). The controller reads the
// truth state through the scenario's measurement channel (sensing.hpp: sensors, computation
// delay, DAC; ideal by default).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "kestrel/dualstage/controller.hpp"
#include "kestrel/dualstage/plant.hpp"
#include "kestrel/dualstage/sensing.hpp"

namespace kestrel::dualstage {

// yd = a sin(2 pi f t) with analytic derivatives.
struct SineReference {
  double amplitude = 0.0;  // [rad]
  double frequency = 0.0;  // [Hz]

  Reference at(double t) const;
};

struct Scenario {
  std::string name;
  double duration = 1.0;       // [s]
  SineReference reference;     // LOS reference
  BaseMotion base;             // carrier motion
  TruthPlantSettings truth;    // the plant simulated
  double metric_start = 0.5;   // max/RMS errors over t >= metric_start [s]
  double period = 0.0;         // > 0: first/last-period errors over this period [s]
  double max_step = 1e-5;      // RK4 step bound [s]
  double log_interval = 1e-3;  // time-series row every (rounded to control periods) [s]; 0 = no log
  double divergence_limit = 0.1;     // |e| beyond this [rad] ends the run as diverged
  double estimate_check_time = 0.0;  // > 0: record the Coulomb estimate error at this time [s]
  // What the controller reads and how its output reaches the amplifiers (sensing.hpp). The
  // library default is ideal (the exact state, no delay); `kestrel design` simulates the
  // configuration's sensors (realistic by default) and the ideal channel beside them.
  SensorSettings sensors = ideal_sensors();
};

enum class CaseId { case1, case2, case3, experiment };
const char* to_string(CaseId id);
// "1", "2", "3", "experiment" (also "case1" ...); throws InvalidInput otherwise.
CaseId case_from_string(const std::string& name);

// The scenarios of section 8 for the given nominal plant (the truth of section 7 around it):
//   case1  yd = 5 deg sin(2 pi 0.3 t), base fixed, 10 s
//   case2  yd = 0, theta_b = 2 deg sin(2 pi 2 t), 5 s
//   case3  case2 with the true Coulomb coefficient 1.1 Afy0 and no Stribeck term, 6 s
//   experiment  case2 on the truth with the unmodeled dynamics of section 4, 5 s
// duration <= 0 keeps the default.
Scenario make_scenario(CaseId id, const PlantParameters& nominal, double duration = 0.0);

struct SimulationMetrics {
  bool diverged = false;
  double diverged_at = 0.0;    // [s]
  double max_error_deg = 0.0;  // max |e| = |yd - yT| over t >= metric_start
  double rms_error_deg = 0.0;
  double max_coarse_error_deg = 0.0;        // max |ec| = |yd - theta| over t >= metric_start
  double first_period_max_error_deg = 0.0;  // when scenario.period > 0
  double last_period_max_error_deg = 0.0;
  double max_umy = 0.0, max_uf = 0.0;   // peak |voltage| commanded (after the clip) [V]
  double umy_saturated_fraction = 0.0;  // fraction of control steps at the limit
  double uf_saturated_fraction = 0.0;
  double max_eta = 0.0;       // peak |eta| [m]
  double stroke_usage = 0.0;  // max_eta / stroke
  bool stroke_exceeded = false;
  ParameterVector final_estimates{};
  double coulomb_error_at_check = 0.0;  // relative, at scenario.estimate_check_time
  double coulomb_error_final = 0.0;     // relative, at the end
};

struct SimulationResult {
  SimulationMetrics metrics;
  std::vector<std::string> header;  // time-series columns (empty without logging)
  Matrix series;                    // rows x header.size()
};

// Validates the scenario (duration, steps, truth settings, sensors); throws InvalidInput.
SimulationResult simulate(const ControllerModel& controller, const Scenario& scenario);

// |theta_hat_y2 - theta_y2,true| / theta_y2,true: the relative Coulomb estimate error.
double coulomb_estimate_error(const ParameterVector& estimates, const TruthPlantSettings& truth);

}  // namespace kestrel::dualstage
