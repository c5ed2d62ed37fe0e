// Google Benchmark of the dense matrix-equation kernels behind solve_care / solve_lyapunov, on
// random stabilizable systems (kestrel::benchmarks::random_care: m = n / 10, fixed seeds):
//   BM_Care/<backend>/n   solve_care by one backend, without the condition estimate
//                         (the X, residual and closed-loop margin only, as SB02MD returns X)
//   BM_CareFull/n         auto with the whole certificate (Byers condition, error bound)
//   BM_Lyapunov/n         A'X + XA + Q = 0 (Schur form, recursive triangular solve, residual)
//   BM_Sb02md/n, BM_Sb03md/n   SLICOT's Schur-method CARE and Lyapunov solver (references,
//                         linked only here), in the same process.
// The heap keeps freed memory (memory_policy.hpp), as in the kestrel executable.
//
//   build/release/bin/kestrel_matrix_equations_benchmark [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <cstddef>
#include <string>
#include <vector>

#include "kestrel/benchmarks/riccati_examples.hpp"
#include "kestrel/solvers/lyapunov.hpp"
#include "kestrel/solvers/memory_policy.hpp"
#include "kestrel/solvers/riccati.hpp"

#ifdef KESTREL_HAVE_SLICOT
#include "kestrel/reference/slicot.hpp"
#endif

namespace {

namespace kb = kestrel::benchmarks;
namespace ks = kestrel::solvers;
using kestrel::Index;
using kestrel::Matrix;

kb::RiccatiExample problem(Index n) {
  return kb::random_care(n, std::max<Index>(1, n / 10), 1000 + static_cast<std::uint64_t>(n));
}

// The Lyapunov benchmarks' stable matrix, with the problem's spectrum shape: the closed loop
// of the CARE's stabilizing solution.
Matrix closed_loop(const kb::RiccatiExample& e) {
  ks::RiccatiOptions options;
  options.estimate_condition = false;
  const ks::RiccatiResult r = ks::solve_care(e.problem, options);
  return e.problem.A - e.problem.B * r.K;
}

// Fails the benchmark (instead of timing a failure) when X is not certified.
void check(benchmark::State& state, const ks::RiccatiResult& r) {
  if (!r.ok()) state.SkipWithError(("not solved: " + r.message).c_str());
}

void care(benchmark::State& state, ks::RiccatiMethod method, bool full_certificate) {
  const kb::RiccatiExample e = problem(state.range(0));
  ks::RiccatiOptions options;
  options.method = method;
  options.estimate_condition = full_certificate;
  if (method == ks::RiccatiMethod::newton) {
    // Newton needs a stabilizing start: the gain of the same equation by the Schur method,
    // perturbed so that the run takes the usual few steps.
    ks::RiccatiOptions schur;
    schur.method = ks::RiccatiMethod::schur;
    options.initial_gain = 1.05 * ks::solve_care(e.problem, schur).K;
  }
  for (auto _ : state) {
    const ks::RiccatiResult r = ks::solve_care(e.problem, options);
    check(state, r);
    benchmark::DoNotOptimize(r.X.data());
  }
}

void BM_CareAuto(benchmark::State& s) { care(s, ks::RiccatiMethod::automatic, false); }
void BM_CareSda(benchmark::State& s) { care(s, ks::RiccatiMethod::sda, false); }
void BM_CareSchur(benchmark::State& s) { care(s, ks::RiccatiMethod::schur, false); }
void BM_CareGschur(benchmark::State& s) { care(s, ks::RiccatiMethod::generalized_schur, false); }
void BM_CareSign(benchmark::State& s) { care(s, ks::RiccatiMethod::sign, false); }
void BM_CareNewton(benchmark::State& s) { care(s, ks::RiccatiMethod::newton, false); }
void BM_CareFull(benchmark::State& s) { care(s, ks::RiccatiMethod::automatic, true); }

void BM_Lyapunov(benchmark::State& state) {
  const kb::RiccatiExample e = problem(state.range(0));
  const Matrix Ac = closed_loop(e);
  ks::LyapunovOptions lyap;
  lyap.estimate_separation = false;
  lyap.form = ks::LyapunovForm::transposed;
  for (auto _ : state) {
    const ks::LyapunovResult x = ks::solve_continuous_lyapunov(Ac, e.problem.Q, lyap);
    if (!x.ok()) state.SkipWithError(x.message.c_str());
    benchmark::DoNotOptimize(x.X.data());
  }
}

#ifdef KESTREL_HAVE_SLICOT
void BM_Sb02md(benchmark::State& state) {
  const kb::RiccatiExample e = problem(state.range(0));
  const int n = static_cast<int>(state.range(0)), n2 = 2 * n;
  const Matrix G = e.problem.B * e.problem.R.ldlt().solve(e.problem.B.transpose());
  for (auto _ : state) {
    Matrix A = e.problem.A, Gw = G, Q = e.problem.Q, S(n2, n2), U(n2, n2);
    std::vector<double> wr(n2), wi(n2);
    std::vector<int> iwork(n2), bwork(n2);
    const int ldwork = std::max(6 * n, 2) * 16;
    std::vector<double> dwork(ldwork);
    double rcond = 0;
    int info = 0;
    sb02md_("C", "D", "U", "N", "S", &n, A.data(), &n, Gw.data(), &n, Q.data(), &n, &rcond,
            wr.data(), wi.data(), S.data(), &n2, U.data(), &n2, iwork.data(), dwork.data(),
            &ldwork, bwork.data(), &info, 1, 1, 1, 1, 1);
    if (info != 0) state.SkipWithError(("SB02MD INFO " + std::to_string(info)).c_str());
    benchmark::DoNotOptimize(Q.data());
  }
}

void BM_Sb03md(benchmark::State& state) {
  const kb::RiccatiExample e = problem(state.range(0));
  const Matrix Ac = closed_loop(e);
  const int n = static_cast<int>(state.range(0));
  for (auto _ : state) {
    Matrix a = Ac, u(n, n), c = -e.problem.Q;
    double scale = 0, sep = 0, ferr = 0;
    std::vector<double> wr(n), wi(n);
    std::vector<int> iwork(static_cast<std::size_t>(n) * n);
    const int ldwork = 2 * n * n + 3 * n + 16;
    std::vector<double> dwork(ldwork);
    int info = 0;
    sb03md_("C", "X", "N", "N", &n, a.data(), &n, u.data(), &n, c.data(), &n, &scale, &sep, &ferr,
            wr.data(), wi.data(), iwork.data(), dwork.data(), &ldwork, &info, 1, 1, 1, 1);
    if (info != 0) state.SkipWithError(("SB03MD INFO " + std::to_string(info)).c_str());
    benchmark::DoNotOptimize(c.data());
  }
}
BENCHMARK(BM_Sb02md)->Arg(100)->Arg(200)->Arg(400)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sb03md)->Arg(100)->Arg(200)->Arg(400)->Arg(800)->Unit(benchmark::kMillisecond);
#endif

BENCHMARK(BM_CareAuto)->Arg(100)->Arg(200)->Arg(400)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CareFull)->Arg(100)->Arg(200)->Arg(400)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CareSda)->Arg(100)->Arg(200)->Arg(400)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CareSchur)->Arg(100)->Arg(200)->Arg(400)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CareGschur)->Arg(100)->Arg(200)->Arg(400)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CareSign)->Arg(100)->Arg(200)->Arg(400)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CareNewton)->Arg(100)->Arg(200)->Arg(400)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Lyapunov)->Arg(100)->Arg(200)->Arg(400)->Arg(800)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  ks::retain_freed_memory();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
