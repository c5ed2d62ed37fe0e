#include "riccati_sweep.hpp"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <set>

#include "cli_support.hpp"
#include "kestrel/benchmarks/riccati_harness.hpp"
#include "kestrel/campaign/campaign.hpp"
#include "kestrel/io/atomic_file.hpp"

namespace kestrel::cli {

namespace {

using nlohmann::json;

// One point of the sweep: a problem (a suite example, or a random problem of size n and seed),
// a backend and a repetition.
struct Point {
  std::size_t problem = 0;
  std::string method;
  int repeat = 0;
};

struct Problem {
  std::string name;
  Index n = 0;
  std::uint64_t seed = 0;  // random suites
  int example = -1;        // carex / darex: the index into the suite
};

std::uint64_t parse_seed(const std::string& text) {
  std::size_t used = 0;
  unsigned long long v = 0;
  try {
    v = std::stoull(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || text.empty() || text[0] == '-')
    throw InvalidInput("--sweep: seed: expected non-negative integers, got \"" + text + "\"");
  return v;
}

double number(const json& value) {
  if (value.is_number()) return value.get<double>();
  const std::string text = value.get<std::string>();
  if (text == "inf") return INFINITY;
  if (text == "-inf") return -INFINITY;
  return NAN;
}

benchmarks::BenchmarkRow row_from_json(const json& r) {
  benchmarks::BenchmarkRow row;
  row.example = r.at("example").get<std::string>();
  row.n = r.at("n").get<Index>();
  row.backend = r.at("backend").get<std::string>();
  row.status = r.at("status").get<std::string>();
  row.path = r.at("method").get<std::string>();
  row.relative_residual = number(r.at("relative_residual"));
  row.forward_error = number(r.at("forward_error"));
  row.error_bound = number(r.at("forward_error_bound"));
  row.rcond = number(r.at("rcond"));
  row.seconds = number(r.at("seconds"));
  return row;
}

// "ok" solved; "n/a" the backend does not apply (sign on a DARE); anything else failed.
bool failed(const std::string& status) { return status != "ok" && status != "n/a"; }

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

}  // namespace

SweepSpec parse_sweep(const std::string& text) {
  SweepSpec spec;
  std::set<std::string> seen;
  for (const std::string& part : split_list(text, ';')) {
    const std::size_t eq = part.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == part.size())
      throw InvalidInput("--sweep: expected key=value[,value...] separated by ';', got \"" + part +
                         "\"");
    const std::string key = part.substr(0, eq);
    const std::vector<std::string> values = split_list(part.substr(eq + 1), ',');
    if (!seen.insert(key).second) throw InvalidInput("--sweep: key '" + key + "' given twice");
    for (const std::string& v : values)
      if (v.empty()) throw InvalidInput("--sweep: " + key + ": empty value in \"" + part + "\"");
    if (key == "method")
      spec.methods = values;
    else if (key == "n")
      spec.sizes = values;
    else if (key == "seed")
      spec.seeds = values;
    else if (key == "example")
      spec.examples = values;
    else if (key == "repeat") {
      if (values.size() != 1 || values[0].find_first_not_of("0123456789") != std::string::npos ||
          values[0].size() > 7 || std::stoi(values[0]) < 1 || std::stoi(values[0]) > 1000000)
        throw InvalidInput("--sweep: repeat: expected one count in 1..1000000, got \"" + part +
                           "\"");
      spec.repeat = std::stoi(values[0]);
    } else
      throw InvalidInput("--sweep: unknown key '" + key +
                         "' (expected method, n, seed, example or repeat)");
  }
  return spec;
}

nlohmann::json benchmark_row_json(const benchmarks::BenchmarkRow& r) {
  return {{"example", r.example},
          {"n", r.n},
          {"backend", r.backend},
          {"status", r.status},
          {"method", r.path},
          {"relative_residual", number_to_json(r.relative_residual)},
          {"forward_error", number_to_json(r.forward_error)},
          {"forward_error_bound", number_to_json(r.error_bound)},
          {"rcond", number_to_json(r.rcond)},
          {"seconds", number_to_json(r.seconds)}};
}

void run_riccati_sweep(const RiccatiSweepArgs& args) {
  if (args.out.empty()) throw InvalidInput("--out: required with --sweep (the output directory)");
  const SweepSpec spec = parse_sweep(args.sweep);
  campaign::Session session;  // MPI (under mpirun) and single-threaded BLAS from here on
  const bool random = args.suite == "random" || args.suite == "random-dare";
  if (args.suite != "carex" && args.suite != "darex" && !random)
    throw InvalidInput("--suite: with --sweep expected carex, darex, random or random-dare, got " +
                       args.suite);
  if (random && !spec.examples.empty())
    throw InvalidInput("--sweep: example: only for the carex and darex suites");
  if (!random && (!spec.sizes.empty() || !spec.seeds.empty()))
    throw InvalidInput("--sweep: n and seed: only for the random and random-dare suites");

  std::vector<std::string> method_names =
      spec.methods.empty() ? split_list(args.methods, ',') : spec.methods;
  std::vector<solvers::RiccatiMethod> methods;
  for (std::string& name : method_names) {
    methods.push_back(solvers::riccati_method_from_string(name));
    name = solvers::to_string(methods.back());
  }
  if (methods.empty()) throw InvalidInput("--sweep: method: expected at least one backend");

  // The problems, the same list on every rank; random problems are built when they run.
  std::vector<Problem> problems;
  std::vector<benchmarks::RiccatiExample> examples;
  std::vector<std::string> skipped;
  if (random) {
    const std::vector<std::string> sizes =
        spec.sizes.empty() ? split_list(args.sizes, ',') : spec.sizes;
    for (const std::string& text : sizes) {
      std::size_t used = 0;
      long long n = 0;
      try {
        n = std::stoll(text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != text.size() || n < 1 || n > 20000)
        throw InvalidInput("--sweep: n: expected sizes in 1..20000, got \"" + text + "\"");
      std::vector<std::uint64_t> seeds;
      for (const std::string& s : spec.seeds) seeds.push_back(parse_seed(s));
      if (seeds.empty()) seeds.push_back(static_cast<std::uint64_t>(1000 + n));  // the suite's
      for (std::uint64_t seed : seeds)
        problems.push_back(
            {args.suite + " n=" + std::to_string(n) + " seed=" + std::to_string(seed),
             static_cast<Index>(n), seed, -1});
    }
  } else {
    const std::filesystem::path data = args.data.empty() ? benchmarks::default_riccati_data_dir()
                                                         : std::filesystem::path(args.data);
    examples = benchmarks::riccati_suite(args.suite, {}, data, &skipped);
    std::vector<std::string> wanted =
        spec.examples.empty() ? split_list(args.examples, ',') : spec.examples;
    for (std::size_t e = 0; e < examples.size(); ++e) {
      const std::string number = examples[e].name.substr(examples[e].name.find(' ') + 1);
      if (wanted.empty() || std::count(wanted.begin(), wanted.end(), number))
        problems.push_back({examples[e].name, 0, 0, static_cast<int>(e)});
    }
    for (const std::string& w : wanted)
      if (std::none_of(problems.begin(), problems.end(),
                       [&](const Problem& p) { return p.name == args.suite + " " + w; }))
        throw InvalidInput("--sweep: example: no example " + w + " in suite " + args.suite);
  }

  // Run index -> point: problem outermost, then backend, then repetition.
  std::vector<Point> points;
  for (std::size_t p = 0; p < problems.size(); ++p)
    for (const std::string& method : method_names)
      for (int r = 0; r < spec.repeat; ++r) points.push_back({p, method, r});
  const auto runs = static_cast<std::int64_t>(points.size());
  if (runs == 0) throw InvalidInput("--sweep: no points (suite " + args.suite + " is empty)");
  const std::vector<std::int64_t> fail_list =
      campaign::parse_indices(args.fail_runs, "--fail-runs", runs);
  const std::set<std::int64_t> fail_runs(fail_list.begin(), fail_list.end());

  auto point_json = [&](std::int64_t i) {
    const Point& point = points[static_cast<std::size_t>(i)];
    const Problem& problem = problems[point.problem];
    json j = {{"problem", problem.name}, {"method", point.method}, {"repeat", point.repeat}};
    if (random) j.update({{"n", problem.n}, {"seed", problem.seed}});
    return j;
  };
  campaign::Task task;
  task.runs = runs;
  task.header =
      json{{"suite", args.suite},
           {"sweep", args.sweep},
           {"methods", method_names},
           {"problems", runs / static_cast<std::int64_t>(method_names.size()) / spec.repeat}}
          .dump();
  task.run = [&](std::int64_t i) {
    if (fail_runs.count(i)) throw std::runtime_error("injected failure (--fail-runs)");
    const Point& point = points[static_cast<std::size_t>(i)];
    const Problem& problem = problems[point.problem];
    const Index m = std::max<Index>(1, problem.n / 10);  // as the random suites
    const benchmarks::RiccatiExample example =
        !random                  ? examples[static_cast<std::size_t>(problem.example)]
        : args.suite == "random" ? benchmarks::random_care(problem.n, m, problem.seed)
                                 : benchmarks::random_dare(problem.n, m, problem.seed);
    const benchmarks::BenchmarkRow r =
        benchmarks::run_kestrel(example, solvers::riccati_method_from_string(point.method));
    json row = benchmark_row_json(r);
    row["index"] = i;
    row["point"] = point_json(i);
    return row.dump();
  };
  // A resumed row must be the one run(i) would write: its index and point, and the fields the
  // summary reads.
  task.check_row = [&](std::int64_t i, const std::string& text) {
    const json row = io::parse_json(text);
    if (row.at("index") != i || row.at("point") != point_json(i))
      throw InvalidInput("its index or point differs from run " + std::to_string(i));
    if (row.at("status").get<std::string>() != "error") row_from_json(row);
  };
  task.error_row = [&](std::int64_t i, const std::string& error) {
    return json{{"index", i}, {"point", point_json(i)}, {"status", "error"}, {"error", error}}
        .dump();
  };

  const std::filesystem::path out = args.out;
  campaign::RunnerOptions runner;
  runner.threads = args.threads;
  runner.journal = out / "runs.journal";
  runner.resume = args.resume;
  runner.stop_after = args.stop_after;
  runner.label = "kestrel bench riccati";
  runner.progress = &std::cerr;
  const campaign::Outcome outcome = campaign::run_campaign(session, task, runner);
  if (!outcome.root) return;
  if (!outcome.complete)
    throw std::runtime_error("stopped after " + std::to_string(outcome.computed) +
                             " new runs (--stop-after): continue with --resume");

  // Summary per backend, and every failed point; the table of the solved rows on stdout.
  std::string rows_text;
  std::vector<benchmarks::BenchmarkRow> table;
  json failed_runs = json::array(), per_method = json::object();
  std::map<std::string, std::vector<double>> seconds;
  for (const std::string& name : method_names)
    per_method[name] = {{"runs", 0}, {"ok", 0}, {"failed", 0}, {"max_relative_residual", 0.0}};
  for (const std::string& text : outcome.rows) {
    rows_text += text + "\n";
    const json row = io::parse_json(text);
    const std::string method = row.at("point").at("method").get<std::string>();
    json& m = per_method[method];
    m["runs"] = m["runs"].get<int>() + 1;
    const std::string status = row.at("status").get<std::string>();
    if (failed(status)) {
      m["failed"] = m["failed"].get<int>() + 1;
      json entry = {{"index", row.at("index")}, {"point", row.at("point")}, {"status", status}};
      if (row.contains("error")) entry["error"] = row.at("error");
      failed_runs.push_back(std::move(entry));
    }
    if (status == "error") continue;
    table.push_back(row_from_json(row));
    if (status != "ok") continue;
    m["ok"] = m["ok"].get<int>() + 1;
    const double residual = table.back().relative_residual;
    if (!(residual <= m["max_relative_residual"].get<double>()))
      m["max_relative_residual"] = number_to_json(residual);
    seconds[method].push_back(table.back().seconds);
  }
  for (auto& [name, values] : seconds) {
    per_method[name]["median_seconds"] = median(values);
    per_method[name]["max_seconds"] = *std::max_element(values.begin(), values.end());
  }
  const json summary = {{"format", "kestrel-riccati-sweep"},
                        {"version", 1},
                        {"suite", args.suite},
                        {"sweep", args.sweep},
                        {"runs", runs},
                        {"failures", failed_runs.size()},
                        {"methods", per_method},
                        {"failed_runs", std::move(failed_runs)},
                        {"skipped", skipped},
                        {"rows", "runs.jsonl"}};
  io::write_file_atomically(out / "runs.jsonl", rows_text);
  io::write_file_atomically(out / "sweep.json", summary.dump(2) + "\n");
  std::filesystem::remove(runner.journal);
  std::cout << benchmarks::format_riccati_table(table, method_names.front());
  std::cout << runs << " runs, " << summary["failures"].get<std::size_t>() << " failed; wrote "
            << (out / "sweep.json").string() << " and " << (out / "runs.jsonl").string() << "\n";
}

}  // namespace kestrel::cli
