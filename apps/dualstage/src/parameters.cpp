#include "kestrel/dualstage/parameters.hpp"

#include "kestrel/dualstage/design.hpp"

namespace kestrel::dualstage {

ParameterVector nominal_parameter_vector(const PlantParameters& plant) {
  ParameterVector theta{};
  theta[kThetaYu] = plant.gimbal.theta_yu();
  theta[kThetaY1] = plant.gimbal.theta_y1();
  theta[kThetaY2] = plant.gimbal.theta_y2();
  theta[kThetaY3] = plant.gimbal.theta_y3();
  theta[kThetaFu] = plant.lens.theta_fu();
  theta[kThetaF1] = plant.lens.theta_f1();
  theta[kThetaF2] = plant.lens.theta_f2();
  theta[kThetaF3] = plant.lens.theta_f3();
  return theta;
}

// docs/dualstage-model.md section 6: start at the nominal values; only the Coulomb term adapts.
AdaptationSettings default_adaptation(const PlantParameters& nominal) {
  AdaptationSettings settings;
  const ParameterVector theta = nominal_parameter_vector(nominal);
  settings.initial = theta;
  for (std::size_t i = 0; i < kNumAdaptedParameters; ++i) {
    settings.lower[i] = 0.5 * theta[i];
    settings.upper[i] = 2.0 * theta[i];
  }
  settings.lower[kThetaY1] = 0.3 * theta[kThetaY1];
  settings.upper[kThetaY1] = 3.0 * theta[kThetaY1];
  settings.lower[kThetaY2] = 0.0;
  settings.upper[kThetaY2] = 3.0 * theta[kThetaY2] + 1.0;
  settings.lower[kThetaY3] = -5.0;
  settings.upper[kThetaY3] = 5.0;
  settings.lower[kThetaF3] = -1e3;
  settings.upper[kThetaF3] = 1e3;
  settings.gains.fill(0.0);
  settings.gains[kThetaY2] = 1e7;
  settings.sign_regularization = 1e-3;
  return settings;
}

}  // namespace kestrel::dualstage
