// kestrel bench riccati --sweep: the benchmark as a campaign (docs/scale-out.md), one run per
// point of a sweep over problems (sizes, seeds or examples), backends and repeats, on threads
// or across MPI ranks.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace kestrel::benchmarks {
struct BenchmarkRow;
}

namespace kestrel::cli {

// One benchmark row as JSON (bench riccati --json rows and the sweep's runs.jsonl rows).
nlohmann::json benchmark_row_json(const benchmarks::BenchmarkRow& row);

struct RiccatiSweepArgs {
  std::string suite, sweep, methods, sizes, examples, data, out, fail_runs;
  int threads = 0;
  bool resume = false;
  std::int64_t stop_after = 0;
};

// The parsed --sweep "key=v1,v2;key=v3": keys method, n, seed, example, repeat.
struct SweepSpec {
  std::vector<std::string> methods;
  std::vector<std::string> sizes, seeds, examples;  // as given (validated when points are made)
  int repeat = 1;
};

// Throws InvalidInput "--sweep: ..." for a bad key, value or duplicate key.
SweepSpec parse_sweep(const std::string& text);

// Writes OUT/runs.jsonl and OUT/sweep.json and prints the table (rank 0).
void run_riccati_sweep(const RiccatiSweepArgs& args);

}  // namespace kestrel::cli
