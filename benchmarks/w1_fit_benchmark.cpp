// W1 fit timing and quality: 500 log-spaced points, order 4 (target: under 1 s), Ipopt start
// alone vs NLopt alone vs Ipopt start + NLopt polish, on the dual-stage gimbal radius
// (docs/dualstage-model.md section 4) and on a three-resonance plant; plus automatic order, also on
// the bundled synthetic measured FRFs (data/frf: 4 noisy runs, 300 points) about their nominal
// models, where the printed table shows the excess lower bound the noisy radius forces.
// BM_W1Fit_VsLeastSquares: certified Kestrel (automatic order) side by side with the uncertified
// grid-only least-squares fit of the same order (w1_fit_reference.hpp), on the bundled FRFs
// (gimbal, msl), the voice-coil plant (data/frf/voice-coil, 5 runs, 600 points) and the same
// voice-coil runs rounded to magnitude dB / phase deg with 10 significant digits (a ~1e-10
// relative change); each row also refits with the radius perturbed by 1e-9 relative (fixed seed)
// and says whether the chosen order is the same, and re-proves Kestrel's certificate by an
// independent dense check (64 log-spaced points in every grid interval).
#include <benchmark/benchmark.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>

#include <random>

#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "w1_fit_reference.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "kestrel/weights/uncertainty.hpp"
#include "kestrel/weights/w1_fit.hpp"

namespace {

using kestrel::Complex;
using kestrel::Index;
using kestrel::Vector;
using kestrel::weights::W1FitOptions;
using kestrel::weights::W1Optimizer;

constexpr double kPi = std::numbers::pi;
const Complex kJ(0.0, 1.0);

Vector log_grid(double lo, double hi, Index count) {
  Vector w(count);
  for (Index k = 0; k < count; ++k)
    w(k) = lo * std::pow(hi / lo, static_cast<double>(k) / static_cast<double>(count - 1));
  return w;
}

// (s^2/wz^2 + 2 zeta s/wz + 1) / (s^2/wp^2 + 2 zeta s/wp + 1)
Complex pair(Complex s, double fz, double fp, double zeta) {
  const double wz = 2.0 * kPi * fz, wp = 2.0 * kPi * fp;
  return (s * s / (wz * wz) + 2.0 * zeta * s / wz + 1.0) /
         (s * s / (wp * wp) + 2.0 * zeta * s / wp + 1.0);
}

// |G_Gnom (pair - 1)|, G_Gnom = 2 / (s (s + 1.2)), 0.1 Hz .. 5 kHz.
void dual_stage(Index count, Vector& w, Vector& r) {
  w = log_grid(2.0 * kPi * 0.1, 2.0 * kPi * 5000.0, count);
  r.resize(count);
  for (Index k = 0; k < count; ++k) {
    const Complex s = kJ * w(k);
    r(k) = std::abs(2.0 / (s * (s + 1.2)) * (pair(s, 130.0, 180.0, 0.1) - 1.0));
  }
}

// |G_nom (pair1 pair2 pair3 - 1)|, G_nom = 1 / (s (s + 10)), three lightly damped (zeta 0.03)
// antiresonance/resonance pairs at 40/55, 250/320 and 1100/1400 Hz; 1 Hz .. 5 kHz.
void three_resonances(Index count, Vector& w, Vector& r) {
  w = log_grid(2.0 * kPi * 1.0, 2.0 * kPi * 5000.0, count);
  r.resize(count);
  for (Index k = 0; k < count; ++k) {
    const Complex s = kJ * w(k);
    const Complex modes =
        pair(s, 40.0, 55.0, 0.03) * pair(s, 250.0, 320.0, 0.03) * pair(s, 1100.0, 1400.0, 0.03);
    r(k) = std::abs(1.0 / (s * (s + 10.0)) * (modes - 1.0));
  }
}

// Additive radius of data/frf/<plant>_run{1..4}.csv about data/models/<plant>_nominal.json.
void bundled(const std::string& plant, Vector& w, Vector& r) {
  const std::string root = KESTREL_SOURCE_DIR;
  std::vector<kestrel::lti::FrequencyResponse> runs;
  for (int i = 1; i <= 4; ++i)
    runs.push_back(kestrel::weights::read_frf_csv(root + "/data/frf/" + plant + "_run" +
                                                  std::to_string(i) + ".csv"));
  const auto nominal = kestrel::io::read_model(root + "/data/models/" + plant + "_nominal.json");
  const auto radius = kestrel::weights::uncertainty_radius(runs, nominal.model);
  w = radius.frequencies;
  r = radius.radius;
}
void bundled_gimbal(Index, Vector& w, Vector& r) { bundled("gimbal", w, r); }
void bundled_msl(Index, Vector& w, Vector& r) { bundled("msl", w, r); }

// Additive radius of data/frf/voice-coil/run{1..5}.csv about its nominal.json; rounded: each
// point written as 20 log10|H| and arg H in degrees with 10 significant digits and read back.
void voice_coil_radius(bool rounded, Vector& w, Vector& r) {
  const std::string root = std::string(KESTREL_SOURCE_DIR) + "/data/frf/voice-coil/";
  std::vector<kestrel::lti::FrequencyResponse> runs;
  for (int i = 1; i <= 5; ++i) {
    auto run = kestrel::weights::read_frf_csv(root + "run" + std::to_string(i) + ".csv");
    if (rounded) {
      std::vector<kestrel::ComplexMatrix> response;
      for (Index k = 0; k < run.num_frequencies(); ++k) {
        const Complex h = run.at(k)(0, 0);
        char text[64];
        std::snprintf(text, sizeof text, "%.10g %.10g", 20.0 * std::log10(std::abs(h)),
                      std::arg(h) * 180.0 / kPi);
        double db = 0.0, deg = 0.0;
        std::sscanf(text, "%lf %lf", &db, &deg);
        response.push_back(kestrel::ComplexMatrix::Constant(
            1, 1, std::polar(std::pow(10.0, db / 20.0), deg * kPi / 180.0)));
      }
      run = kestrel::lti::FrequencyResponse(run.frequencies(), response, run.coherence());
    }
    runs.push_back(run);
  }
  const auto nominal = kestrel::io::read_model(root + "nominal.json");
  const auto radius = kestrel::weights::uncertainty_radius(runs, nominal.model);
  w = radius.frequencies;
  r = radius.radius;
}

// Independent dense check of |W| >= c_k = max(r_k, r_{k+1}) on [w_k, w_{k+1}]: the minimum over
// 64 log-spaced points per interval of 20 log10(|W| / c_k), from lti::frequency_response.
double dense_min_margin_db(const kestrel::lti::StateSpace& W, const Vector& w, const Vector& r) {
  constexpr int kPerInterval = 64;
  Vector dense((w.size() - 1) * kPerInterval + 1);
  for (Index k = 0; k + 1 < w.size(); ++k)
    for (int j = 0; j < kPerInterval; ++j)
      dense(k * kPerInterval + j) = w(k) * std::pow(w(k + 1) / w(k), j / double(kPerInterval));
  dense(dense.size() - 1) = w(w.size() - 1);
  const auto response = kestrel::lti::frequency_response(W, dense);
  double margin = HUGE_VAL;
  for (Index i = 0; i < dense.size(); ++i) {
    const Index k = std::min<Index>(i / kPerInterval, w.size() - 2);
    const double c = std::max(r(k), r(k + 1));
    margin = std::min(margin, 20.0 * std::log10(std::abs(response.at(i)(0, 0)) / c));
  }
  return margin;
}

void BM_W1Fit_VsLeastSquares(benchmark::State& state) {
  const int plant = static_cast<int>(state.range(0));
  static const char* kNames[] = {"bundled gimbal", "bundled msl", "voice-coil",
                                 "voice-coil dB/deg"};
  Vector w, r;
  if (plant == 0) bundled("gimbal", w, r);
  if (plant == 1) bundled("msl", w, r);
  if (plant >= 2) voice_coil_radius(plant == 3, w, r);
  W1FitOptions options;
  options.max_order = plant >= 2 ? 14 : 8;
  options.target_excess_db = 0.1;  // below every lower bound: the search runs to its end
  kestrel::weights::W1FitResult fit;
  double cpu_seconds = 0.0;
  for (auto _ : state) {
    const std::clock_t start = std::clock();
    fit = kestrel::weights::fit_uncertainty_weight(w, r, options);
    cpu_seconds = double(std::clock() - start) / CLOCKS_PER_SEC;
    benchmark::DoNotOptimize(&fit);
  }
  // The same fit on r (1 + 1e-9 u_k), u_k uniform in [-1, 1] (seed 23).
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Vector perturbed = r;
  for (Index k = 0; k < r.size(); ++k) perturbed(k) *= 1.0 + 1e-9 * unit(rng);
  const auto again = kestrel::weights::fit_uncertainty_weight(w, perturbed, options);
  const auto reference = kestrel::benchmark_reference::least_squares_fit(w, r, fit.order, fit.order);
  const auto reference_certificate = kestrel::weights::certify_weight(reference.weight, w, r);
  const double dense = dense_min_margin_db(fit.weight, w, r);
  std::printf(
      "  %-18s order %2d: Kestrel certified %s (dense check min margin %.2e dB), max excess %.3f dB, "
      "lower bound %.3f dB (+%.3f), mean excess %.3f dB, %.2f s CPU; perturbed 1e-9: order %d "
      "(%s), max excess %.3f dB | least squares: mean excess %.3f dB, max %.3f dB, certified %s "
      "(min margin %.3f dB)\n",
      kNames[plant], fit.order, fit.certified ? "yes" : "NO", dense, fit.max_excess_db,
      fit.excess_lower_bound_db, fit.max_excess_db - fit.excess_lower_bound_db,
      fit.mean_excess_db, cpu_seconds, again.order, again.order == fit.order ? "same" : "DIFFERENT",
      again.max_excess_db, reference.mean_excess_db, reference.max_excess_db,
      reference_certificate.certified ? "yes" : "no", reference_certificate.min_margin_db);
  for (const auto& row : fit.orders) {
    const auto ls = kestrel::benchmark_reference::least_squares_fit(w, r, row.order, row.order);
    std::printf("    order %2d: certified max excess %.3f dB, %.2f s | least squares mean %.3f dB, "
                "max %.3f dB\n",
                row.order, row.max_excess_db, row.seconds, ls.mean_excess_db, ls.max_excess_db);
  }
  state.SetLabel(kNames[plant]);
  state.counters["order"] = fit.order;
  state.counters["max_excess_db"] = fit.max_excess_db;
  state.counters["lower_bound_db"] = fit.excess_lower_bound_db;
  state.counters["mean_excess_db"] = fit.mean_excess_db;
  state.counters["ls_mean_excess_db"] = reference.mean_excess_db;
  state.counters["cpu_s"] = cpu_seconds;
  state.counters["certified"] = fit.certified && dense >= -1e-6 ? 1.0 : 0.0;
  state.counters["same_order_perturbed"] = again.order == fit.order ? 1.0 : 0.0;
}

void run(benchmark::State& state, const char* tag, void (*radius)(Index, Vector&, Vector&),
         int order) {
  Vector w, r;
  radius(500, w, r);
  W1FitOptions options;
  options.order = order;
  options.optimizer = static_cast<W1Optimizer>(state.range(0) % 3);
  options.scaled_start = state.range(0) >= 3;  // 3, 4, 5: the same with the scaled Ipopt start
  kestrel::weights::W1FitResult fit;
  for (auto _ : state) {
    fit = kestrel::weights::fit_uncertainty_weight(w, r, options);
    benchmark::DoNotOptimize(&fit);
    benchmark::ClobberMemory();
  }
  state.SetLabel(std::string(kestrel::weights::to_string(options.optimizer)) +
                 (options.scaled_start ? " scaled" : ""));
  state.counters["order"] = fit.order;
  state.counters["max_excess_db"] = fit.max_excess_db;
  state.counters["mean_excess_db"] = fit.mean_excess_db;
  state.counters["area_db_dec"] = fit.area_db_decade;
  state.counters["min_margin_db"] = fit.min_margin_db;
  state.counters["gain_raise_db"] = fit.gain_raise_db;
  state.counters["certified"] = fit.certified ? 1.0 : 0.0;
  state.counters["excess_lower_bound_db"] = fit.excess_lower_bound_db;
  state.counters["points"] = static_cast<double>(w.size());
  for (const auto& row : fit.orders) {
    std::printf(
        "  %s/%s%s order %d: max excess %.3f dB (over the 3-point envelope %.3f), margin %.2e dB, "
        "area %.2f dB*dec, %.3f s, start %s, polish %s\n",
        tag, std::string(kestrel::weights::to_string(options.optimizer)).c_str(),
        options.scaled_start ? " scaled" : "", row.order, row.max_excess_db,
        row.max_envelope_excess_db, row.min_margin_db, row.area_db_decade, row.seconds,
        row.start_status.c_str(), row.polish_status.c_str());
  }
  std::printf("  %s: excess lower bound %.3f dB (any weight certified against this radius)\n", tag,
              fit.excess_lower_bound_db);
}

void BM_W1Fit_DualStage_Order4(benchmark::State& state) { run(state, "dual_stage", dual_stage, 4); }
void BM_W1Fit_ThreeResonances_Order4(benchmark::State& state) {
  run(state, "three_resonances", three_resonances, 4);
}
void BM_W1Fit_ThreeResonances_Auto(benchmark::State& state) {
  run(state, "three_resonances_auto", three_resonances, -1);
}

void BM_W1Fit_BundledGimbal_Auto(benchmark::State& state) {
  run(state, "bundled_gimbal_auto", bundled_gimbal, -1);
}
void BM_W1Fit_BundledMsl_Auto(benchmark::State& state) {
  run(state, "bundled_msl_auto", bundled_msl, -1);
}

// range(0): 0 = ipopt (start only), 1 = nlopt (polish from a neutral start), 2 = both; 3..5 the
// same with W1FitOptions::scaled_start.
BENCHMARK(BM_W1Fit_DualStage_Order4)
    ->DenseRange(0, 2)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK(BM_W1Fit_ThreeResonances_Order4)
    ->DenseRange(0, 2)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK(BM_W1Fit_ThreeResonances_Auto)
    ->DenseRange(0, 2)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_W1Fit_BundledGimbal_Auto)
    ->DenseRange(0, 5)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_W1Fit_BundledMsl_Auto)->DenseRange(0, 5)->Unit(benchmark::kMillisecond)->Iterations(1);
// range(0): 0 bundled gimbal, 1 bundled msl, 2 voice-coil, 3 voice-coil rounded to dB/deg.
BENCHMARK(BM_W1Fit_VsLeastSquares)->DenseRange(0, 3)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
