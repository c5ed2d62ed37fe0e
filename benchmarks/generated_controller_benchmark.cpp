// Issue 7: nanoseconds per step of the generated dual-stage controller (apps/generated: the
// bundled design, double and float) against the library's Eigen controller_step on the same
// design and inputs. The generated header states the multiply-add count per step; the
// "madd_per_ns" counter relates it to the measured time.
#include <benchmark/benchmark.h>

#include <string>

#include "isp_double.hpp"
#include "isp_float.hpp"
#include "kestrel/dualstage/controller.hpp"
#include "kestrel/dualstage/design_io.hpp"

namespace {

namespace ds = kestrel::dualstage;
using namespace kestrel_generated;

const ds::Design& design() {
  static const ds::Design d =
      ds::read_design(std::string(KESTREL_GENERATED_DIR) + "/design/design.json");
  return d;
}

void BM_LibraryControllerStep(benchmark::State& state) {
  const ds::ControllerModel model = ds::make_controller(design());
  ds::ControllerData data = ds::make_controller_data(model);
  ds::Measurements y{0.01, 0.2, 0.15, 4e-7, 4e-5};
  const ds::Reference r{0.01001, 0.201, -0.3};
  for (auto _ : state) {
    const ds::ControlOutput u = ds::controller_step(model, data, y, r);
    benchmark::DoNotOptimize(u);
    y.theta += 1e-9;
  }
}

void BM_GeneratedDoubleStep(benchmark::State& state) {
  isp_double_state s{};
  isp_double_init(isp_double_default_params, s);
  isp_double_measurements y{0.01, 0.2, 0.15, 4e-7, 4e-5};
  const isp_double_reference r{0.01001, 0.201, -0.3};
  isp_double_outputs out{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(isp_double_step(isp_double_default_params, s, y, r, out));
    benchmark::DoNotOptimize(out);
    y.theta += 1e-9;
  }
  state.counters["madd_per_ns"] =
      benchmark::Counter(static_cast<double>(isp_double_multiply_adds * state.iterations()) * 1e-9,
                         benchmark::Counter::kIsRate);
}

void BM_GeneratedFloatStep(benchmark::State& state) {
  isp_float_state s{};
  isp_float_init(isp_float_default_params, s);
  isp_float_measurements y{0.01f, 0.2f, 0.15f, 4e-7f, 4e-5f};
  const isp_float_reference r{0.01001f, 0.201f, -0.3f};
  isp_float_outputs out{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(isp_float_step(isp_float_default_params, s, y, r, out));
    benchmark::DoNotOptimize(out);
    y.theta += 1e-9f;
  }
  state.counters["madd_per_ns"] =
      benchmark::Counter(static_cast<double>(isp_float_multiply_adds * state.iterations()) * 1e-9,
                         benchmark::Counter::kIsRate);
}

BENCHMARK(BM_LibraryControllerStep);
BENCHMARK(BM_GeneratedDoubleStep);
BENCHMARK(BM_GeneratedFloatStep);

}  // namespace

BENCHMARK_MAIN();
