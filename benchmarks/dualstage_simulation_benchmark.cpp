// Dual-stage simulation speed (issue target: a 10 s case at 10 kHz control "well under 2 s"):
// the discrete controller at 10 kHz on the truth plant with RK4 at 10 us (1e6 RK4 steps and
// 1e5 controller steps per simulated 10 s), and one controller_step alone.
#include <benchmark/benchmark.h>

#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/dualstage/simulation.hpp"

namespace {

namespace ds = kestrel::dualstage;

// The section 7 design: the fixed biquad weights at rho (8, 22).
const ds::Design& design() {
  static const ds::Design d = [] {
    ds::DesignConfig config = ds::default_config(KESTREL_SOURCE_DIR);
    config.weights.source = ds::WeightSource::biquad;
    config.weights.auto_rho = false;
    return ds::design_dualstage(config).design;
  }();
  return d;
}

void scenario(benchmark::State& state, ds::CaseId id, ds::Compensation compensation) {
  ds::ControllerOptions options;
  options.compensation = compensation;
  const ds::ControllerModel controller = ds::make_controller(design(), options);
  ds::Scenario s = ds::make_scenario(id, design().nominal, 10.0);
  s.log_interval = 1e-3;
  double error = 0.0;
  for (auto _ : state) {
    const ds::SimulationResult result = ds::simulate(controller, s);
    error = result.metrics.max_error_deg;
    benchmark::ClobberMemory();
  }
  state.counters["max_error_deg"] = error;
  state.counters["simulated_s"] = s.duration;
}

void BM_Case1Adaptive10s(benchmark::State& state) {
  scenario(state, ds::CaseId::case1, ds::Compensation::adaptive);
}
void BM_ExperimentAdaptive10s(benchmark::State& state) {
  scenario(state, ds::CaseId::experiment, ds::Compensation::adaptive);
}
void BM_Case1NominalLinear10s(benchmark::State& state) {
  scenario(state, ds::CaseId::case1, ds::Compensation::nominal_linear);
}

void BM_ControllerStep(benchmark::State& state) {
  const ds::ControllerModel controller = ds::make_controller(design());
  ds::ControllerData data = ds::make_controller_data(controller);
  ds::Measurements y{0.01, 0.2, 0.15, 4e-7, 4e-5};
  const ds::Reference r{0.01001, 0.201, -0.3};
  for (auto _ : state) {
    const ds::ControlOutput u = ds::controller_step(controller, data, y, r);
    benchmark::DoNotOptimize(u);
    y.theta += 1e-9;
  }
}

BENCHMARK(BM_Case1Adaptive10s)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExperimentAdaptive10s)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Case1NominalLinear10s)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ControllerStep);

}  // namespace

BENCHMARK_MAIN();
