// kestrel care / dare: dense Riccati equations from a problem JSON (docs/formats.md,
// "Riccati problems and results"); kestrel bench riccati: the benchmark harness.
#include <cmath>
#include <fstream>
#include <iostream>

#include "cli_support.hpp"
#include "kestrel/benchmarks/riccati_harness.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/solvers/riccati.hpp"
#include "kestrel/io/riccati_problem.hpp"
#include "riccati_sweep.hpp"
#include "sparse_commands.hpp"

namespace kestrel::cli {
namespace {

nlohmann::json result_to_json(const solvers::RiccatiResult& r) {
  return {{"status", solvers::to_string(r.status)},
          {"message", r.message},
          {"X", io::matrix_to_json(r.X)},
          {"K", io::matrix_to_json(r.K)},
          {"relative_residual", number_to_json(r.relative_residual)},
          {"componentwise_residual", number_to_json(r.componentwise_residual)},
          {"rcond", number_to_json(r.rcond)},
          {"forward_error_bound", number_to_json(r.forward_error_bound)},
          {"gain_error_bound", number_to_json(r.gain_error_bound)},
          {"balanced", r.balanced},
          {"closed_loop_margin", number_to_json(r.closed_loop_margin)},
          {"symmetry_defect", number_to_json(r.symmetry_defect)},
          {"method", r.method},
          {"iterations", r.iterations},
          {"seconds", r.seconds}};
}

void register_riccati(CLI::App& app, bool discrete) {
  const char* name = discrete ? "dare" : "care";
  auto* command = app.add_subcommand(
      name,
      discrete
          ? "discrete algebraic Riccati equation A'XA - E'XE - (A'XB+S)(R+B'XB)^-1(B'XA+S') + Q = 0"
          : "continuous algebraic Riccati equation Q + A'XE + E'XA - (E'XB+S)R^-1(B'XE+S') = 0");
  struct Args {
    std::string in, out, method = "auto";
    bool refine = false, sparse = false;
    SparseCareArgs sparse_args;
  };
  auto args = std::make_shared<Args>();
  command
      ->add_option("--in,-i", args->in,
                   discrete ? "problem JSON: A, B, Q, R [, S, E] or A, G, Q"
                            : "problem JSON: A, B, Q, R [, S, E] or A, G, Q; with --sparse a "
                              "sparse model (.mat, JSON with A_mtx, Matrix Market base)")
      ->required();
  command->add_option("--method", args->method,
                      discrete ? "schur | gschur | newton | sign | sda | auto"
                               : "schur | gschur | newton | sign | sda | auto; with --sparse: "
                                 "radi | newton-adi | dense | auto");
  command->add_flag("--refine", args->refine, "Newton refinement of the backend's X");
  command->add_option("--out,-o", args->out, "result JSON file (default: stdout)");
  if (!discrete) {
    SparseCareArgs& s = args->sparse_args;
    command->add_flag("--sparse", args->sparse,
                      "low-rank CARE A'XE + E'XA - E'XBB'XE + C'C = 0 of a sparse model (X = ZZ')");
    command->add_option("--shifts", s.shifts, "--sparse: hamiltonian | projection | heuristic");
    command->add_option("--tol", s.tolerance, "--sparse: normalized residual tolerance");
    command->add_option("--max-iter", s.max_iterations,
                        "--sparse: most RADI steps (newton-adi: ADI steps per Newton step)");
    command->add_option("--max-newton", s.max_newton_steps,
                        "--sparse newton-adi: most Newton steps");
    command->add_flag("--verify", s.verify, "--sparse: recompute the residual from Z");
    command->add_flag("--no-factor", s.no_factor, "--sparse: omit Z from the result (K only)");
  }
  command->callback([args, discrete] {
    if (args->sparse) {
      if (args->refine) throw InvalidInput("--refine: not available with --sparse");
      SparseCareArgs s = args->sparse_args;
      s.model = args->in;
      s.out = args->out;
      s.method = args->method;
      run_sparse_care(s);
      return;
    }
    solvers::RiccatiOptions options;
    options.method = solvers::riccati_method_from_string(args->method);
    options.refine = args->refine;
    const solvers::RiccatiProblem problem = io::read_riccati_problem(args->in);
    const solvers::RiccatiResult r =
        discrete ? solvers::solve_dare(problem, options) : solvers::solve_care(problem, options);
    // Invalid input: one line, no output file.
    if (r.status == solvers::Status::invalid_input) throw InvalidInput(r.message);
    emit_json(args->out, result_to_json(r));
    if (!r.ok()) throw NoSolution(std::string(solvers::to_string(r.status)) + ": " + r.message);
  });
}

std::vector<Index> parse_sizes(const std::string& text) {
  std::vector<Index> sizes;
  for (const std::string& item : split_list(text)) {
    std::size_t used = 0;
    long long v = 0;
    try {
      v = std::stoll(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || item.empty() || v < 1 || v > 20000)
      throw InvalidInput("--sizes: expected comma-separated sizes in 1..20000, got \"" + text +
                         "\"");
    sizes.push_back(static_cast<Index>(v));
  }
  return sizes;
}

}  // namespace

void register_care(CLI::App& app) { register_riccati(app, false); }
void register_dare(CLI::App& app) { register_riccati(app, true); }

void register_bench(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "benchmark harnesses");
  bench->require_subcommand(1);
  register_bench_hinfsyn(*bench);
  auto* riccati =
      bench->add_subcommand("riccati", "CAREX / DAREX / random Riccati suites: table and ratios");
  struct Args {
    std::string suite = "carex", methods = "auto,schur,gschur,newton,sign,sda",
                sizes = "100,200,400", json, data, examples;
    RiccatiSweepArgs sweep;
  };
  auto args = std::make_shared<Args>();
  riccati->add_option("--suite", args->suite, "carex | darex | random | random-dare | rail");
  riccati->add_option("--methods", args->methods,
                      "comma-separated backends; the first is the ratio baseline");
  riccati->add_option("--sizes", args->sizes, "sizes for the random suites");
  riccati->add_option("--examples", args->examples,
                      "comma-separated example numbers, e.g. 1.1,2.3 (default: all)");
  riccati->add_option("--data", args->data,
                      "folder with BB01xxx.dat / BB02xxx.dat (default: the bundled data/slicot; rail: with "
                      "rail_<n>.mat, default data/rail)");
  riccati->add_option("--json", args->json, "also write the rows as JSON");
  RiccatiSweepArgs& sweep = args->sweep;
  riccati->add_option("--sweep", sweep.sweep,
                      "run as a campaign over \"method=..;n=..;seed=..;example=..;repeat=k\" "
                      "(threads, or MPI ranks under mpirun; docs/scale-out.md)");
  riccati->add_option("--out,-o", sweep.out, "--sweep: output directory (sweep.json, runs.jsonl)");
  riccati->add_option("--threads", sweep.threads, "--sweep: worker threads (0: all cores)");
  riccati->add_flag("--resume", sweep.resume, "--sweep: continue from OUT/runs.journal");
  riccati->add_option("--fail-runs", sweep.fail_runs, "--sweep: runs that throw (testing)")
      ->group("Testing");
  riccati
      ->add_option("--stop-after", sweep.stop_after,
                   "--sweep: stop after this many new runs (testing)")
      ->group("Testing");
  riccati->callback([args, riccati] {
    if (!args->sweep.sweep.empty()) {
      if (!args->json.empty()) throw InvalidInput("--json: not used with --sweep (see --out)");
      RiccatiSweepArgs s = args->sweep;
      s.suite = args->suite;
      s.methods = args->methods;
      s.sizes = args->sizes;
      s.examples = args->examples;
      s.data = args->data;
      run_riccati_sweep(s);
      return;
    }
    if (args->suite == "rail") {
      // Sparse methods and rail sizes; defaults unless given.
      const bool methods_given = riccati->get_option("--methods")->count() > 0;
      const bool sizes_given = riccati->get_option("--sizes")->count() > 0;
      if (!args->examples.empty()) throw InvalidInput("--examples: not used by the rail suite");
      run_rail_bench(methods_given ? args->methods : "", sizes_given ? args->sizes : "", args->data,
                     args->json);
      return;
    }
    std::vector<solvers::RiccatiMethod> methods;
    std::vector<std::string> names;
    for (const std::string& item : split_list(args->methods)) {
      methods.push_back(solvers::riccati_method_from_string(item));
      names.emplace_back(solvers::to_string(methods.back()));
    }
    if (methods.empty()) throw InvalidInput("--methods: expected at least one backend, got \"\"");
    const std::vector<Index> sizes = parse_sizes(args->sizes);
    const std::filesystem::path data = args->data.empty() ? benchmarks::default_riccati_data_dir()
                                                          : std::filesystem::path(args->data);
    std::vector<std::string> skipped;
    std::vector<benchmarks::RiccatiExample> suite =
        benchmarks::riccati_suite(args->suite, sizes, data, &skipped);
    if (!args->examples.empty()) {
      std::vector<benchmarks::RiccatiExample> chosen;
      for (const std::string& item : split_list(args->examples)) {
        bool found = false;
        for (const auto& e : suite)
          if (e.name.substr(e.name.find(' ') + 1) == item) {
            chosen.push_back(e);
            found = true;
          }
        if (!found)
          throw InvalidInput("--examples: no example " + item + " in suite " + args->suite);
      }
      suite = std::move(chosen);
    }
    std::vector<benchmarks::BenchmarkRow> rows;
    for (const auto& example : suite)
      for (const auto method : methods) rows.push_back(benchmarks::run_kestrel(example, method));
    std::string text = benchmarks::format_riccati_table(rows, names.front());
    for (const std::string& s : skipped) text += "skipped: " + s + "\n";
    emit("", text);
    if (!args->json.empty()) {
      nlohmann::json document = {{"suite", args->suite}, {"baseline", names.front()}};
      document["rows"] = nlohmann::json::array();
      for (const auto& r : rows) document["rows"].push_back(benchmark_row_json(r));
      document["skipped"] = skipped;
      emit_json(args->json, document);
    }
  });
}

}  // namespace kestrel::cli
