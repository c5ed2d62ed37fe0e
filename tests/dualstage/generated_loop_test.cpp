// The generated controller of the bundled design (apps/generated, built by kestrel itself)
// closes the loop on the truth plant of Case 2 in place of controller_step: the voltages are
// identical at every step in double, so the metrics are the library's; float stays close.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <numbers>
#include <string>

#include "isp_double.hpp"
#include "isp_float.hpp"
#include "kestrel/dualstage/design_io.hpp"
#include "kestrel/dualstage/plant.hpp"
#include "kestrel/dualstage/simulation.hpp"

namespace kestrel::dualstage {
namespace {

const Design& generated_design() {
  static const Design design =
      read_design(std::string(KESTREL_GENERATED_DIR) + "/design/design.json");
  return design;
}

struct LoopRun {
  std::vector<double> umy, uf;
  double max_error_deg = 0.0;
  int faults = 0;
};

using Step = std::function<ControlOutput(const Measurements&, const Reference&, int* status)>;

// Case 2 on the truth plant: the controller at Ts, RK4 at Ts / 10, max |yd - yT| after 0.5 s.
LoopRun close_loop(double Ts, const Step& step, double duration) {
  const Scenario scenario = make_scenario(CaseId::case2, generated_design().nominal);
  const TruthPlant plant(scenario.truth);
  PlantState x = plant.initial_state(scenario.reference.at(0.0).yd_rate);
  LoopRun run;
  const int steps = static_cast<int>(std::lround(duration / Ts));
  for (int k = 0; k < steps; ++k) {
    const double t = k * Ts;
    const Reference r = scenario.reference.at(t);
    if (t >= 0.5)
      run.max_error_deg = std::max(
          run.max_error_deg, std::abs(r.yd - plant.line_of_sight(x)) * 180.0 / std::numbers::pi);
    const Measurements y{x[kTheta], x[kOmega], x[kOmega] - scenario.base.rate(t), x[kEta],
                         x[kEtaRate]};
    int status = 0;
    const ControlOutput u = step(y, r, &status);
    run.faults += status != 0;
    run.umy.push_back(u.umy);
    run.uf.push_back(u.uf);
    for (int s = 0; s < 10; ++s)
      plant.rk4_step(t + s * Ts / 10, Ts / 10, x, {u.umy, u.uf}, scenario.base);
  }
  return run;
}

LoopRun library_loop(double duration) {
  const ControllerModel model = make_controller(generated_design());
  ControllerData data = make_controller_data(model);
  return close_loop(
      model.Ts,
      [&](const Measurements& y, const Reference& r, int*) {
        return controller_step(model, data, y, r);
      },
      duration);
}

TEST(GeneratedLoop, DoubleModuleClosesCase2LikeTheLibrary) {
  using namespace kestrel_generated;
  EXPECT_EQ(isp_double_sample_time, generated_design().control_period);
  isp_double_state state{};
  isp_double_init(isp_double_default_params, state);
  const LoopRun generated = close_loop(
      isp_double_sample_time,
      [&](const Measurements& y, const Reference& r, int* status) {
        const isp_double_measurements m{y.theta, y.omega, y.relative_rate, y.eta, y.eta_rate};
        const isp_double_reference ref{r.yd, r.yd_rate, r.yd_accel};
        isp_double_outputs out{};
        *status = static_cast<int>(isp_double_step(isp_double_default_params, state, m, ref, out));
        return ControlOutput{out.umy, out.uf};
      },
      2.0);
  const LoopRun library = library_loop(2.0);
  EXPECT_EQ(generated.faults, 0);
  ASSERT_EQ(generated.umy.size(), library.umy.size());
  for (std::size_t k = 0; k < library.umy.size(); ++k) {
    ASSERT_EQ(generated.umy[k], library.umy[k]) << "step " << k;
    ASSERT_EQ(generated.uf[k], library.uf[k]) << "step " << k;
  }
  EXPECT_EQ(generated.max_error_deg, library.max_error_deg);
  EXPECT_LT(generated.max_error_deg, 0.012);  // the paper's AH figure for Case 2
}

TEST(GeneratedLoop, FloatModuleClosesCase2Nearly) {
  using namespace kestrel_generated;
  static_assert(sizeof(isp_float_real) == 4);
  isp_float_state state{};
  isp_float_init(isp_float_default_params, state);
  const LoopRun generated = close_loop(
      isp_float_sample_time,
      [&](const Measurements& y, const Reference& r, int* status) {
        const isp_float_measurements m{float(y.theta), float(y.omega), float(y.relative_rate),
                                       float(y.eta), float(y.eta_rate)};
        const isp_float_reference ref{float(r.yd), float(r.yd_rate), float(r.yd_accel)};
        isp_float_outputs out{};
        *status = static_cast<int>(isp_float_step(isp_float_default_params, state, m, ref, out));
        return ControlOutput{out.umy, out.uf};
      },
      2.0);
  const LoopRun library = library_loop(2.0);
  EXPECT_EQ(generated.faults, 0);
  std::cout << "Case 2, 2 s: max error " << generated.max_error_deg << " deg (float) vs "
            << library.max_error_deg << " deg (double)\n";
  EXPECT_LT(generated.max_error_deg, 0.012);
  EXPECT_NEAR(generated.max_error_deg, library.max_error_deg, 0.02 * library.max_error_deg);
}

}  // namespace
}  // namespace kestrel::dualstage
