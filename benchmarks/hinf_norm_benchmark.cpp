// hinf_norm against SLICOT AB13DD (when found) on random stable continuous models with
// n = 10, 50, 200 states, m = p = 2 inputs and outputs, D != 0, tolerance 1e-10.
// After the runs a table gives time(hinf_norm) / time(AB13DD) for each n.
//
//   build/release/bin/kestrel_hinf_norm_benchmark [--benchmark_min_time=...]
#include <benchmark/benchmark.h>

#include <complex>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "kestrel/lti/hinf_norm.hpp"

#ifdef KESTREL_HAVE_SLICOT
#include "kestrel/reference/slicot.hpp"
#endif

namespace {

using kestrel::Index;
using kestrel::Matrix;
using kestrel::lti::StateSpace;

constexpr double kTolerance = 1e-10;
constexpr Index kInputs = 2, kOutputs = 2;

Matrix gaussian(Index rows, Index cols, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix M(rows, cols);
  for (Index j = 0; j < cols; ++j)
    for (Index i = 0; i < rows; ++i) M(i, j) = normal(rng);
  return M;
}

// A = V J V^-1 with J = blockdiag of damped rotations and real poles (real parts in
// [-10, -0.1], frequencies up to 20) and V = I + small perturbation.
StateSpace model(Index n) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(n) * 7919u);
  std::uniform_real_distribution<double> decay(0.1, 10.0), frequency(0.1, 20.0);
  Matrix J = Matrix::Zero(n, n);
  for (Index i = 0; i < n;) {
    if (i + 1 < n && i % 3 == 0) {
      const double re = -decay(rng), im = frequency(rng);
      J(i, i) = J(i + 1, i + 1) = re;
      J(i, i + 1) = im;
      J(i + 1, i) = -im;
      i += 2;
    } else {
      J(i, i) = -decay(rng);
      ++i;
    }
  }
  const Matrix V = Matrix::Identity(n, n) + gaussian(n, n, rng) / (2.0 * std::sqrt(double(n)));
  return StateSpace(V * J * V.inverse(), gaussian(n, kInputs, rng), gaussian(kOutputs, n, rng),
                    0.5 * gaussian(kOutputs, kInputs, rng));
}

std::map<std::string, double> g_seconds;  // "kestrel/n", "ab13dd/n" -> seconds per run

void BM_HinfNorm(benchmark::State& state) {
  const StateSpace g = model(state.range(0));
  kestrel::lti::HinfNormOptions options;
  options.relative_tolerance = kTolerance;
  double norm = 0.0;
  int iterations = 0;
  for (auto _ : state) {
    const auto result = kestrel::lti::hinf_norm(g, options);
    // Through a pointer: GCC miscompiles benchmark 1.7's "+r,m" DoNotOptimize on doubles.
    benchmark::DoNotOptimize(&result);
    norm = result.norm;
    iterations = result.iterations;
  }
  state.SetLabel("norm " + std::to_string(norm) + ", " + std::to_string(iterations) +
                 " pencil solves");
}
BENCHMARK(BM_HinfNorm)->Arg(10)->Arg(50)->Arg(200)->Unit(benchmark::kMillisecond);

#ifdef KESTREL_HAVE_SLICOT
void BM_Ab13dd(benchmark::State& state) {
  const StateSpace g = model(state.range(0));
  int n = static_cast<int>(g.num_states()), m = static_cast<int>(kInputs),
      p = static_cast<int>(kOutputs);
  const int lda = n, lde = 1, ldb = n, ldc = p, ldd = p;
  const int ldwork = 15 * n * n + p * p + m * m + (6 * n + 3) * (p + m) + 4 * p * m + n * m +
                     22 * n + 7 * std::min(p, m);
  const int lcwork = (n + m) * (n + p) + 2 * std::min(p, m) + std::max(p, m);
  std::vector<int> iwork(static_cast<std::size_t>(n));
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  std::vector<std::complex<double>> cwork(static_cast<std::size_t>(lcwork));
  double norm = 0.0;
  for (auto _ : state) {
    // AB13DD overwrites its inputs: fresh copies each run (O(n^2), negligible).
    Matrix A = g.A(), B = g.B(), C = g.C(), D = g.D();
    double e = 0.0, fpeak[2] = {0.0, 1.0}, gpeak[2] = {0.0, 0.0};
    int info = 0;
    ab13dd_("C", "I", "S", "D", &n, &m, &p, fpeak, A.data(), &lda, &e, &lde, B.data(), &ldb,
            C.data(), &ldc, D.data(), &ldd, gpeak, &kTolerance, iwork.data(), dwork.data(), &ldwork,
            cwork.data(), &lcwork, &info, 1, 1, 1, 1);
    if (info != 0) state.SkipWithError("AB13DD failed");
    benchmark::DoNotOptimize(&gpeak[0]);
    norm = gpeak[0] / gpeak[1];
  }
  state.SetLabel("norm " + std::to_string(norm));
}
BENCHMARK(BM_Ab13dd)->Arg(10)->Arg(50)->Arg(200)->Unit(benchmark::kMillisecond);
#endif

// Console output as usual, plus the per-run real time of each benchmark for the table.
class RecordingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      if (run.run_type != Run::RT_Iteration || run.iterations == 0) continue;
      const std::string name = run.benchmark_name();
      const std::string kind = name.rfind("BM_HinfNorm", 0) == 0 ? "kestrel" : "ab13dd";
      const std::string n = name.substr(name.find('/') + 1);
      g_seconds[kind + "/" + n.substr(0, n.find('/'))] =
          run.real_accumulated_time / static_cast<double>(run.iterations);
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  std::printf("\n%6s %14s %14s %10s\n", "n", "hinf_norm ms", "AB13DD ms", "ratio");
  for (const char* n : {"10", "50", "200"}) {
    const auto k = g_seconds.find(std::string("kestrel/") + n);
    const auto s = g_seconds.find(std::string("ab13dd/") + n);
    if (k == g_seconds.end()) continue;
    if (s == g_seconds.end()) {
      std::printf("%6s %14.3f %14s %10s\n", n, 1e3 * k->second, "-", "-");
    } else {
      std::printf("%6s %14.3f %14.3f %10.2f\n", n, 1e3 * k->second, 1e3 * s->second,
                  k->second / s->second);
    }
  }
  return 0;
}
