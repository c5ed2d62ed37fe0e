// kestrel care --sparse and kestrel bench riccati --suite rail: the low-rank CARE of sparse
// descriptor models (solvers/sparse_riccati.hpp).
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "cli_support.hpp"
#include "kestrel/benchmarks/data_dir.hpp"
#include "kestrel/benchmarks/riccati_examples.hpp"
#include "kestrel/io/sparse_model.hpp"
#include "kestrel/solvers/sparse_riccati.hpp"
#include "sparse_commands.hpp"

namespace kestrel::cli {
namespace {

nlohmann::json result_to_json(const solvers::SparseRiccatiResult& r) {
  nlohmann::json shifts = nlohmann::json::array();
  for (const Complex& s : r.shifts) shifts.push_back(complex_to_json(s));
  nlohmann::json history = nlohmann::json::array();
  for (const double v : r.residual_history) history.push_back(number_to_json(v));
  nlohmann::json steps = nlohmann::json::array();
  for (const double v : r.step_sizes) steps.push_back(number_to_json(v));
  nlohmann::json document = {{"status", solvers::to_string(r.status)},
                             {"message", r.message},
                             {"K", io::matrix_to_json(r.K)},
                             {"rank", r.rank},
                             {"relative_residual", number_to_json(r.relative_residual)},
                             {"verified_residual", number_to_json(r.verified_residual)},
                             {"closed_loop_margin", number_to_json(r.closed_loop_margin)},
                             {"closed_loop_method", r.closed_loop_method},
                             {"method", r.method},
                             {"iterations", r.iterations},
                             {"newton_steps", r.newton_steps},
                             {"step_sizes", steps},
                             {"shifts", shifts},
                             {"residual_history", history},
                             {"seconds", r.seconds}};
  if (r.Z.size() > 0 || r.rank == 0) document["Z"] = io::matrix_to_json(r.Z);
  return document;
}

std::string sci(double v) {
  if (std::isnan(v)) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "%.2e", v);
  return text;
}

}  // namespace

void run_sparse_care(const SparseCareArgs& args) {
  solvers::SparseRiccatiOptions options;
  options.method = solvers::sparse_riccati_method_from_string(args.method);
  options.shifts = solvers::shift_strategy_from_string(args.shifts);
  options.tolerance = args.tolerance;
  options.max_iterations = args.max_iterations;
  options.max_newton_steps = args.max_newton_steps;
  options.verify_residual = args.verify;
  options.keep_factor = !args.no_factor;
  const lti::SparseStateSpace model = io::read_sparse_model(args.model);
  const solvers::SparseRiccatiResult r = solvers::solve_sparse_care(model.lqr_problem(), options);
  if (r.status == solvers::Status::invalid_input) throw InvalidInput(r.message);
  emit_json(args.out, result_to_json(r));
  if (!r.ok()) throw NoSolution(std::string(solvers::to_string(r.status)) + ": " + r.message);
}

void run_rail_bench(const std::string& methods_text, const std::string& sizes_text,
                    const std::string& data, const std::string& json) {
  static const std::set<Index> rail_sizes{371, 1357, 5177, 20209, 79841};
  // Dense CARE beyond this is hours and gigabytes: skipped with a note.
  constexpr Index kDenseLimit = 5177;
  std::vector<solvers::SparseRiccatiMethod> methods;
  for (const std::string& name : split_list(methods_text.empty() ? "radi,dense" : methods_text))
    methods.push_back(solvers::sparse_riccati_method_from_string(name));
  if (methods.empty())
    throw InvalidInput("--methods: expected at least one of radi, newton-adi, dense, auto");
  std::vector<Index> sizes;
  for (const std::string& item : split_list(sizes_text.empty() ? "371,1357" : sizes_text)) {
    std::size_t used = 0;
    long long v = 0;
    try {
      v = std::stoll(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || item.empty() || !rail_sizes.count(static_cast<Index>(v)))
      throw InvalidInput(
          "--sizes: expected rail sizes among 371, 1357, 5177, 20209, 79841, got \"" + sizes_text +
          "\"");
    sizes.push_back(static_cast<Index>(v));
  }
  const std::filesystem::path folder =
      benchmarks::collection_dir("rail", data);
  std::ostringstream table;
  char line[256];
  std::snprintf(line, sizeof line, "%-12s %6s %-16s %-24s %9s %9s %9s %12s %9s %9s %7s\n", "model",
                "n", "method", "status", "normres", "margin", "K_diff", "||K||_F", "rank", "time_s",
                "t/base");
  table << line;
  nlohmann::json rows = nlohmann::json::array();
  std::vector<std::string> skipped;
  for (const Index n : sizes) {
    const std::filesystem::path path = folder / ("rail_" + std::to_string(n) + ".mat");
    if (!std::filesystem::exists(path)) {
      skipped.push_back(path.string() + " not present");
      continue;
    }
    const lti::SparseStateSpace model = io::read_sparse_model(path);
    const solvers::SparseRiccatiProblem problem = model.lqr_problem();
    Matrix base_k;
    double base_seconds = 0.0;
    for (const auto method : methods) {
      if (method == solvers::SparseRiccatiMethod::dense && n > kDenseLimit) {
        skipped.push_back("rail_" + std::to_string(n) + " dense (n > " +
                          std::to_string(kDenseLimit) + ")");
        continue;
      }
      solvers::SparseRiccatiOptions options;
      options.method = method;
      options.keep_factor = false;
      const solvers::SparseRiccatiResult r = solvers::solve_sparse_care(problem, options);
      double k_diff = std::nan("");
      std::string ratio = "-";
      if (base_k.size() == 0 && r.ok()) {
        base_k = r.K;
        base_seconds = r.seconds;
      } else if (r.ok()) {
        k_diff = (r.K - base_k).norm() / base_k.norm();
        if (base_seconds > 0) ratio = sci(r.seconds / base_seconds);
      }
      const std::string name = "rail_" + std::to_string(n);
      std::snprintf(
          line, sizeof line, "%-12s %6lld %-16s %-24s %9s %9s %9s %12.8e %9lld %9.3f %7s\n",
          name.c_str(), static_cast<long long>(n), r.method.substr(0, 16).c_str(),
          std::string(solvers::to_string(r.status)).substr(0, 24).c_str(),
          sci(r.relative_residual).c_str(), sci(r.closed_loop_margin).c_str(), sci(k_diff).c_str(),
          r.K.norm(), static_cast<long long>(r.rank), r.seconds, ratio.c_str());
      table << line;
      rows.push_back({{"model", name},
                      {"n", n},
                      {"method", r.method},
                      {"status", solvers::to_string(r.status)},
                      {"message", r.message},
                      {"relative_residual", number_to_json(r.relative_residual)},
                      {"closed_loop_margin", number_to_json(r.closed_loop_margin)},
                      {"closed_loop_method", r.closed_loop_method},
                      {"K_relative_difference", number_to_json(k_diff)},
                      {"K_norm", r.K.norm()},
                      {"rank", r.rank},
                      {"iterations", r.iterations},
                      {"newton_steps", r.newton_steps},
                      {"seconds", r.seconds}});
    }
  }
  for (const std::string& s : skipped) table << "skipped: " << s << "\n";
  emit("", table.str());
  if (!json.empty()) emit_json(json, {{"suite", "rail"}, {"rows", rows}, {"skipped", skipped}});
}

}  // namespace kestrel::cli
