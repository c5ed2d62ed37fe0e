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

AdaptationSettings default_adaptation(const PlantParameters& nominal) {
  // docs/dualstage-model.md section 6: the bounds, and only the Coulomb term adapted.
  AdaptationSettings settings;
  settings.initial = nominal_parameter_vector(nominal);
  const ParameterVector& theta = settings.initial;
  auto scaled = [&](std::size_t i, double low, double high) {
    settings.lower[i] = low * theta[i];
    settings.upper[i] = high * theta[i];
  };
  scaled(kThetaYu, 0.5, 2.0);
  scaled(kThetaY1, 0.3, 3.0);
  settings.lower[kThetaY2] = 0.0;
  settings.upper[kThetaY2] = 3.0 * theta[kThetaY2] + 1.0;
  settings.lower[kThetaY3] = -5.0;
  settings.upper[kThetaY3] = 5.0;
  scaled(kThetaFu, 0.5, 2.0);
  scaled(kThetaF1, 0.5, 2.0);
  scaled(kThetaF2, 0.5, 2.0);
  settings.lower[kThetaF3] = -10.0;
  settings.upper[kThetaF3] = 10.0;
  settings.gains.fill(0.0);
  settings.gains[kThetaY2] = 1e7;
  settings.sign_regularization = 1e-3;
  return settings;
}

}  // namespace kestrel::dualstage
