// Frequency response: Kestrel's Hessenberg evaluator vs a dense LU solve per frequency
// (LAPACK zgesv) vs SLICOT TB05AD (reference only, when Debian's libslicot is present).
//
// Systems: A = G / sqrt(n) - 1.5 I (G Gaussian, eigenvalues in a disc of radius ~1 about -1.5,
// well away from the jw axis), m = p = 2, D random; w log-spaced in [1e-2, 1e3] rad/s.
// All three compute G(jw) = C (jwI - A)^-1 B + D (D added to TB05AD's result) and store it;
// Kestrel and TB05AD (BALEIG = 'A') also estimate rcond per frequency; BLAS runs on one thread
// and times are thread CPU seconds (the build machine is shared).
//
// Default run is short: per-frequency costs are measured on a subset of the grid and scaled to
// nw (setup, i.e. balancing + Hessenberg reduction, is timed once and added); `--full` measures
// every frequency. After the runs the program prints ratios dense/kestrel and tb05ad/kestrel
// per (n, nw) and the largest relative disagreement between the three methods.
#include <benchmark/benchmark.h>
#include <lapacke.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "kestrel/lti/frequency_response.hpp"

#ifdef KESTREL_HAVE_SLICOT
#include "kestrel/reference/slicot.hpp"
#endif

extern "C" void openblas_set_num_threads(int threads);

namespace {

using kestrel::Complex;
using kestrel::ComplexMatrix;
using kestrel::Index;
using kestrel::Matrix;
using kestrel::Vector;
using kestrel::lti::StateSpace;

constexpr Index kInputs = 2, kOutputs = 2;
bool g_full = false;

Matrix gaussian(Index rows, Index cols, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix M(rows, cols);
  for (Index j = 0; j < cols; ++j)
    for (Index i = 0; i < rows; ++i) M(i, j) = normal(rng);
  return M;
}

StateSpace test_system(Index n) {
  const auto seed = static_cast<std::uint64_t>(n);
  Matrix A = gaussian(n, n, seed) / std::sqrt(static_cast<double>(n));
  A.diagonal().array() -= 1.5;
  return StateSpace(A, gaussian(n, kInputs, seed + 1), gaussian(kOutputs, n, seed + 2),
                    gaussian(kOutputs, kInputs, seed + 3));
}

// Thread CPU time: the machine is shared, and every method runs single-threaded in this thread
// (OpenBLAS set to one thread), so CPU time is the cost measure that contention does not inflate.
double cpu_now() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}
double seconds_since(double start) { return cpu_now() - start; }

// One sweep: responses at w(0..count-1) into G; returns {setup seconds, sweep seconds}.
struct Sweep {
  double setup = 0.0, per_frequency = 0.0;
};

Sweep run_kestrel(const StateSpace& sys, const Vector& w, Index count,
                  std::vector<ComplexMatrix>& G, std::vector<double>& rcond) {
  Sweep sweep;
  double start = cpu_now();
  kestrel::lti::FrequencyResponseEvaluator evaluator(sys);
  sweep.setup = seconds_since(start);
  start = cpu_now();
  for (Index k = 0; k < count; ++k)
    rcond[static_cast<std::size_t>(k)] =
        evaluator.evaluate(Complex(0.0, w(k)), G[static_cast<std::size_t>(k)]);
  sweep.per_frequency = seconds_since(start) / static_cast<double>(count);
  return sweep;
}

Sweep run_dense(const StateSpace& sys, const Vector& w, Index count,
                std::vector<ComplexMatrix>& G) {
  const Index n = sys.num_states();
  const ComplexMatrix A = sys.A().cast<Complex>(), B = sys.B().cast<Complex>();
  const ComplexMatrix C = sys.C().cast<Complex>(), D = sys.D().cast<Complex>();
  ComplexMatrix M(n, n), X(n, kInputs);
  std::vector<lapack_int> pivots(static_cast<std::size_t>(n));
  Sweep sweep;
  const double start = cpu_now();
  for (Index k = 0; k < count; ++k) {
    M = -A;
    M.diagonal().array() += Complex(0.0, w(k));
    X = B;
    LAPACKE_zgesv(LAPACK_COL_MAJOR, static_cast<lapack_int>(n), kInputs,
                  reinterpret_cast<lapack_complex_double*>(M.data()), static_cast<lapack_int>(n),
                  pivots.data(), reinterpret_cast<lapack_complex_double*>(X.data()),
                  static_cast<lapack_int>(n));
    G[static_cast<std::size_t>(k)].noalias() = C * X;
    G[static_cast<std::size_t>(k)] += D;
  }
  sweep.per_frequency = seconds_since(start) / static_cast<double>(count);
  return sweep;
}

#ifdef KESTREL_HAVE_SLICOT
// BALEIG = 'A' (balance, eigenvalues, rcond) with INITA = 'G' on the first frequency, then
// INITA = 'H' reusing the Hessenberg form left in A, B, C. TB05AD omits D: we add it.
Sweep run_tb05ad(const StateSpace& sys, const Vector& w, Index count, std::vector<ComplexMatrix>& G,
                 std::vector<double>& rcond) {
  const int n = static_cast<int>(sys.num_states()), m = kInputs, p = kOutputs;
  Matrix A = sys.A(), B = sys.B(), C = sys.C();
  const ComplexMatrix D = sys.D().cast<Complex>();
  Vector evre(n), evim(n);
  ComplexMatrix hinvb(n, m), g(p, m);
  std::vector<int> iwork(static_cast<std::size_t>(n));
  const int ldwork = 2 * n + 64 * n, lzwork = n * (n + 2);
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  std::vector<Complex> zwork(static_cast<std::size_t>(lzwork));
  int info = 0;
  double rc = 0.0;
  const auto call = [&](char inita, Index k) {
    const Complex freq(0.0, w(k));
    tb05ad_("A", &inita, &n, &m, &p, &freq, A.data(), &n, B.data(), &n, C.data(), &p, &rc, g.data(),
            &p, evre.data(), evim.data(), hinvb.data(), &n, iwork.data(), dwork.data(), &ldwork,
            zwork.data(), &lzwork, &info, 1, 1);
    G[static_cast<std::size_t>(k)] = g + D;
    rcond[static_cast<std::size_t>(k)] = rc;
  };
  Sweep sweep;
  double start = cpu_now();
  call('G', 0);
  sweep.setup = seconds_since(start);
  start = cpu_now();
  for (Index k = 1; k < count; ++k) call('H', k);
  sweep.per_frequency = count > 1 ? seconds_since(start) / static_cast<double>(count - 1) : 0.0;
  // The first call did one frequency as well: count it out of the setup.
  sweep.setup = std::max(0.0, sweep.setup - sweep.per_frequency);
  return sweep;
}
#endif

// How many frequencies to actually time for (method, n, nw) in the default (short) run.
Index measured_count(const std::string& method, Index n, Index nw) {
  if (g_full) return nw;
  if (method == "dense") {
    if (n >= 1000) return std::min<Index>(nw, 4);
    if (n >= 200) return std::min<Index>(nw, 200);
    return nw;
  }
  return n >= 1000 ? std::min<Index>(nw, 1000) : nw;
}

struct Timing {
  double seconds = 0.0;  // setup + per_frequency * nw
  Index measured = 0;
};
std::map<std::tuple<std::string, Index, Index>, Timing> g_timings;

void register_case(const std::string& method, Index n, Index nw) {
  const std::string name =
      "freqresp/" + method + "/n:" + std::to_string(n) + "/nw:" + std::to_string(nw);
  benchmark::RegisterBenchmark(name.c_str(),
                               [method, n, nw](benchmark::State& state) {
                                 const StateSpace sys = test_system(n);
                                 const Vector w = kestrel::lti::log_frequency_grid(1e-2, 1e3, nw);
                                 const Index count = measured_count(method, n, nw);
                                 std::vector<ComplexMatrix> G(static_cast<std::size_t>(count),
                                                              ComplexMatrix(kOutputs, kInputs));
                                 std::vector<double> rcond(static_cast<std::size_t>(count));
                                 for (auto _ : state) {
                                   Sweep sweep;
                                   if (method == "kestrel")
                                     sweep = run_kestrel(sys, w, count, G, rcond);
                                   if (method == "dense") sweep = run_dense(sys, w, count, G);
#ifdef KESTREL_HAVE_SLICOT
                                   if (method == "tb05ad")
                                     sweep = run_tb05ad(sys, w, count, G, rcond);
#endif
                                   const double total =
                                       sweep.setup + sweep.per_frequency * static_cast<double>(nw);
                                   state.SetIterationTime(total);
                                   g_timings[{method, n, nw}] = Timing{total, count};
                                   state.counters["setup_ms"] = 1e3 * sweep.setup;
                                   state.counters["per_freq_us"] = 1e6 * sweep.per_frequency;
                                   state.counters["timed_freqs"] = static_cast<double>(count);
                                 }
                               })
      ->UseManualTime()
      ->Iterations(1)
      ->Unit(benchmark::kMillisecond);
}

double relative(const ComplexMatrix& a, const ComplexMatrix& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

// Largest pairwise relative disagreement over a check grid, where rcond > 1e-8 (away from poles).
void print_disagreement(const std::vector<Index>& sizes) {
  std::printf("\nMax relative disagreement ||G1 - G2||_F / ||G2||_F (check grid, rcond > 1e-8):\n");
  std::printf("%6s %7s %16s %16s %16s\n", "n", "points", "kestrel-dense", "tb05ad-dense",
              "kestrel-tb05ad");
  for (const Index n : sizes) {
    const StateSpace sys = test_system(n);
    const Index count = n >= 1000 ? 4 : 50;
    const Vector w = kestrel::lti::log_frequency_grid(1e-2, 1e3, count);
    std::vector<ComplexMatrix> gk(count, ComplexMatrix(kOutputs, kInputs)), gd = gk, gt = gk;
    std::vector<double> rk(count), rt(count, 1.0);
    run_kestrel(sys, w, count, gk, rk);
    run_dense(sys, w, count, gd);
    double kd = 0.0, td = 0.0, kt = 0.0;
#ifdef KESTREL_HAVE_SLICOT
    run_tb05ad(sys, w, count, gt, rt);
#endif
    for (Index k = 0; k < count; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      if (rk[kk] <= 1e-8) continue;
      kd = std::max(kd, relative(gk[kk], gd[kk]));
#ifdef KESTREL_HAVE_SLICOT
      td = std::max(td, relative(gt[kk], gd[kk]));
      kt = std::max(kt, relative(gk[kk], gt[kk]));
#endif
    }
#ifdef KESTREL_HAVE_SLICOT
    std::printf("%6ld %7ld %16.2e %16.2e %16.2e\n", static_cast<long>(n), static_cast<long>(count),
                kd, td, kt);
#else
    std::printf("%6ld %7ld %16.2e %16s %16s\n", static_cast<long>(n), static_cast<long>(count), kd,
                "-", "-");
#endif
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--full") == 0)
      g_full = true;
    else
      args.push_back(argv[i]);
  }
  int count = static_cast<int>(args.size());
  openblas_set_num_threads(1);
  const std::vector<Index> sizes = {10, 50, 200, 1000};
  const std::vector<Index> grids = {1000, 10000};
  std::vector<std::string> methods = {"kestrel", "dense"};
#ifdef KESTREL_HAVE_SLICOT
  methods.push_back("tb05ad");
#else
  std::printf("SLICOT (libslicot) absent: TB05AD comparison skipped\n");
#endif
  for (const Index n : sizes)
    for (const Index nw : grids)
      for (const std::string& method : methods) register_case(method, n, nw);
  benchmark::Initialize(&count, args.data());
  if (benchmark::ReportUnrecognizedArguments(count, args.data())) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();

  std::printf(
      "\nm = p = 2, one BLAS thread; thread CPU seconds = setup + nw x per-frequency cost%s\n",
      g_full ? "" : " (per-frequency cost timed on 'timed' frequencies)");
  std::printf("%6s %7s %12s %7s %12s %7s %12s %7s %12s %14s\n", "n", "nw", "kestrel_s", "timed",
              "dense_s", "timed", "tb05ad_s", "timed", "dense/kest", "tb05ad/kest");
  for (const Index n : sizes) {
    for (const Index nw : grids) {
      const auto k = g_timings.find({"kestrel", n, nw});
      const auto d = g_timings.find({"dense", n, nw});
      const auto t = g_timings.find({"tb05ad", n, nw});
      if (k == g_timings.end()) continue;
      const auto value = [&](auto it) { return it == g_timings.end() ? 0.0 : it->second.seconds; };
      const auto timed = [&](auto it) {
        return it == g_timings.end() ? 0L : static_cast<long>(it->second.measured);
      };
      std::printf("%6ld %7ld %12.4g %7ld %12.4g %7ld %12.4g %7ld %12.3g %14.3g\n",
                  static_cast<long>(n), static_cast<long>(nw), value(k), timed(k), value(d),
                  timed(d), value(t), timed(t), d == g_timings.end() ? 0.0 : value(d) / value(k),
                  t == g_timings.end() ? 0.0 : value(t) / value(k));
    }
  }
  print_disagreement(sizes);
  return 0;
}
