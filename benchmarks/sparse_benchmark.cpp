// Sparse descriptor models: KLU frequency response vs the dense Hessenberg evaluator, and the
// low-rank RADI CARE vs the dense solve_care, on generated 2-D heat models and (when
// data/rail, or $KESTREL_RAIL_DATA, holds them) the Oberwolfach rail models.
//
// Heat model: 5-point Laplacian on an N x N interior grid of the unit square (n = N^2),
// E = I, B (n x 2) and C (2 x n) Gaussian with a fixed seed. Frequency response: nw = 100
// log-spaced frequencies in [1e-2, 1e4] rad/s, one thread. CARE: A'XE + E'XA - E'XBB'XE +
// C'C = 0, RADI with Hamiltonian shifts to a normalized residual of 1e-10, vs solve_care
// (auto) on the densified problem. BLAS on one thread, times are thread CPU seconds (the
// build machine is shared); each case runs once. After the runs the program prints the ratios
// dense / sparse and the agreement of the two answers.
//
// `--full` adds the larger sizes (heat n = 3600, 4900; rail_5177; dense CARE included).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "kestrel/benchmarks/data_dir.hpp"
#include "kestrel/io/sparse_model.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/sparse_frequency_response.hpp"
#include "kestrel/solvers/riccati.hpp"
#include "kestrel/solvers/sparse_riccati.hpp"

extern "C" void openblas_set_num_threads(int threads);

namespace {

using kestrel::Index;
using kestrel::Matrix;
using kestrel::SparseMatrix;
using kestrel::Vector;
using kestrel::lti::SparseStateSpace;

bool g_full = false;

double cpu_now() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

Matrix gaussian(Index rows, Index cols, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix M(rows, cols);
  for (Index j = 0; j < cols; ++j)
    for (Index i = 0; i < rows; ++i) M(i, j) = normal(rng);
  return M;
}

SparseStateSpace heat_model(Index N) {
  const Index n = N * N;
  const double d = double((N + 1) * (N + 1));
  std::vector<Eigen::Triplet<double>> a;
  for (Index i = 0; i < N; ++i)
    for (Index j = 0; j < N; ++j) {
      const Index row = i * N + j;
      a.emplace_back(row, row, -4.0 * d);
      if (i > 0) a.emplace_back(row, row - N, d);
      if (i + 1 < N) a.emplace_back(row, row + N, d);
      if (j > 0) a.emplace_back(row, row - 1, d);
      if (j + 1 < N) a.emplace_back(row, row + 1, d);
    }
  SparseMatrix A(n, n);
  A.setFromTriplets(a.begin(), a.end());
  return SparseStateSpace(A, SparseMatrix(), gaussian(n, 2, 7), gaussian(2, n, 8));
}

std::filesystem::path rail_path(Index n) {
  // data/rail ships rail_371, rail_1357, rail_5177; $KESTREL_RAIL_DATA may name a folder with all.
  const std::filesystem::path dir = kestrel::benchmarks::collection_dir("rail", {}, "KESTREL_RAIL_DATA");
  return dir / ("rail_" + std::to_string(n) + ".mat");
}

struct Case {
  std::string name;
  SparseStateSpace model;
};

// Results per case name: seconds by method, and the relative agreement.
std::map<std::string, std::map<std::string, double>> g_seconds;
std::map<std::string, double> g_agreement;
std::map<std::string, kestrel::ComplexMatrix> g_last_response;
std::map<std::string, Matrix> g_gain;

void freqresp_sparse(benchmark::State& state, const Case* c) {
  const Vector w = kestrel::lti::log_frequency_grid(1e-2, 1e4, 100);
  kestrel::lti::SparseFrequencyResponseOptions options;
  options.threads = 1;
  for (auto _ : state) {
    const double start = cpu_now();
    const auto r = kestrel::lti::frequency_response(c->model, w, options);
    const double seconds = cpu_now() - start;
    state.SetIterationTime(seconds);
    g_seconds["freqresp " + c->name]["sparse"] = seconds;
    g_last_response["freqresp " + c->name + " sparse"] = r.at(57);
  }
  state.counters["n"] = static_cast<double>(c->model.num_states());
}

void freqresp_dense(benchmark::State& state, const Case* c) {
  const Vector w = kestrel::lti::log_frequency_grid(1e-2, 1e4, 100);
  const kestrel::lti::StateSpace dense = c->model.to_dense();
  for (auto _ : state) {
    const double start = cpu_now();
    const auto r = kestrel::lti::frequency_response(dense, w);
    const double seconds = cpu_now() - start;
    state.SetIterationTime(seconds);
    g_seconds["freqresp " + c->name]["dense"] = seconds;
    const auto& s = g_last_response["freqresp " + c->name + " sparse"];
    if (s.size()) g_agreement["freqresp " + c->name] = (s - r.at(57)).norm() / r.at(57).norm();
  }
  state.counters["n"] = static_cast<double>(c->model.num_states());
}

void care_radi(benchmark::State& state, const Case* c) {
  kestrel::solvers::SparseRiccatiOptions options;
  options.method = kestrel::solvers::SparseRiccatiMethod::radi;
  options.keep_factor = false;
  options.stability_check_max_n = 0;  // the check is O(n^3): not part of the timing
  for (auto _ : state) {
    const double start = cpu_now();
    const auto r = kestrel::solvers::solve_sparse_care(c->model.lqr_problem(), options);
    const double seconds = cpu_now() - start;
    state.SetIterationTime(seconds);
    if (!r.ok()) state.SkipWithError(r.message.c_str());
    g_seconds["care " + c->name]["radi"] = seconds;
    g_gain["care " + c->name] = r.K;
    state.counters["normres"] = r.relative_residual;
    state.counters["steps"] = r.iterations;
    state.counters["rank"] = static_cast<double>(r.rank);
  }
  state.counters["n"] = static_cast<double>(c->model.num_states());
}

void care_dense(benchmark::State& state, const Case* c) {
  kestrel::solvers::RiccatiProblem p;
  p.A = Matrix(c->model.A());
  if (!c->model.has_identity_e()) p.E = Matrix(c->model.E());
  p.B = c->model.B();
  p.Q = c->model.C().transpose() * c->model.C();
  p.R = Matrix::Identity(p.B.cols(), p.B.cols());
  kestrel::solvers::RiccatiOptions options;
  options.estimate_condition = false;
  for (auto _ : state) {
    const double start = cpu_now();
    const auto r = kestrel::solvers::solve_care(p, options);
    const double seconds = cpu_now() - start;
    state.SetIterationTime(seconds);
    if (!r.ok()) state.SkipWithError(r.message.c_str());
    g_seconds["care " + c->name]["dense"] = seconds;
    const auto it = g_gain.find("care " + c->name);
    if (it != g_gain.end()) g_agreement["care " + c->name] = (it->second - r.K).norm() / r.K.norm();
  }
  state.counters["n"] = static_cast<double>(c->model.num_states());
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
  benchmark::Initialize(&count, args.data());

  std::vector<Index> grid = {10, 15, 20, 30, 40, 50};
  if (g_full) grid.insert(grid.end(), {60, 70});
  std::vector<Index> rails = {371, 1357};
  if (g_full) rails.push_back(5177);
  static std::vector<Case> cases;
  cases.reserve(grid.size() + rails.size());
  for (const Index N : grid) cases.push_back({"heat_" + std::to_string(N * N), heat_model(N)});
  for (const Index n : rails)
    if (std::filesystem::exists(rail_path(n)))
      cases.push_back({"rail_" + std::to_string(n), kestrel::io::read_sparse_model(rail_path(n))});
  for (const Case& c : cases) {
    for (const auto& [name, fn] :
         std::vector<std::pair<std::string, void (*)(benchmark::State&, const Case*)>>{
             {"freqresp_sparse", freqresp_sparse},
             {"freqresp_dense", freqresp_dense},
             {"care_radi", care_radi},
             {"care_dense", care_dense}})
      benchmark::RegisterBenchmark((name + "/" + c.name).c_str(), fn, &c)
          ->UseManualTime()
          ->Iterations(1)
          ->Unit(benchmark::kMillisecond);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();

  std::printf("\n%-24s %12s %12s %10s %12s\n", "case", "sparse_s", "dense_s", "dense/sp",
              "rel_diff");
  for (const auto& [name, by_method] : g_seconds) {
    const bool care = name.rfind("care", 0) == 0;
    const auto sparse = by_method.find(care ? "radi" : "sparse");
    const auto dense = by_method.find("dense");
    if (sparse == by_method.end() || dense == by_method.end()) continue;
    const auto agreement = g_agreement.find(name);
    std::printf("%-24s %12.4f %12.4f %10.2f %12.2e\n", name.c_str(), sparse->second, dense->second,
                dense->second / sparse->second,
                agreement == g_agreement.end() ? -1.0 : agreement->second);
  }
  return 0;
}
