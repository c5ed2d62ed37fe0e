// The sparse (large-model) paths of kestrel care and kestrel bench riccati: the LQR equation
// A'XE + E'XA - E'XBB'XE + C'C = 0 of a sparse descriptor model (io/sparse_model.hpp).
#pragma once

#include <string>

namespace kestrel::cli {

struct SparseCareArgs {
  std::string model, out, method = "auto", shifts = "hamiltonian";
  double tolerance = 1e-10;
  int max_iterations = 500, max_newton_steps = 30;
  bool verify = false, no_factor = false;
};

// kestrel care --sparse: writes the low-rank result JSON (docs/formats.md: "Z" instead of "X").
void run_sparse_care(const SparseCareArgs& args);

// kestrel bench riccati --suite rail: methods and sizes as given on the command line ("" for
// the defaults radi,dense and 371,1357; methods among radi, newton-adi, dense, auto); data: the
// folder with rail_<n>.mat ("" for the bundled data/rail: benchmarks::collection_dir).
void run_rail_bench(const std::string& methods, const std::string& sizes, const std::string& data,
                    const std::string& json);

}  // namespace kestrel::cli
