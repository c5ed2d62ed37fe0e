// kestrel hinfsyn: H-inf synthesis by gamma-iteration (output feedback, DGKF; or state feedback
// with --state-feedback), the result JSON of docs/formats.md ("H-inf results").
//
// Exit status: 1 with one line and no file on bad input; 2 with the result JSON written (its
// status, assumptions and log say why) when there is no verified controller.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include <Eigen/SVD>

#include "cli_support.hpp"
#include "kestrel/benchmarks/data_dir.hpp"
#include "kestrel/io/synthesis_json.hpp"
#include "kestrel/lti/hinf_norm.hpp"
#include "kestrel/lti/hinf_synthesis.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/analysis.hpp"

namespace kestrel::cli {

namespace {

struct Args {
  std::string in, out, regularize, controller_out;
  Index ncon = 0, nmeas = 0;
  bool state_feedback = false, verbose = false;
  double gamma_max = 0.0, rel_tol = 1e-6, suboptimal = 0.0;
};

// One line per gamma on stderr (stdout may carry the JSON).
void print_log(const std::vector<lti::GammaTest>& log) {
  for (const auto& t : log) {
    std::ostringstream line;
    line.precision(10);
    line << "gamma " << t.gamma << ": " << (t.feasible ? "feasible" : "infeasible");
    if (!t.failed_test.empty()) line << " [" << t.failed_test << "] " << t.detail;
    line.precision(3);
    if (!std::isnan(t.x_min_eigenvalue)) line << "; min eig X " << t.x_min_eigenvalue;
    if (!std::isnan(t.y_min_eigenvalue)) line << ", Y " << t.y_min_eigenvalue;
    if (!std::isnan(t.spectral_radius)) line << "; rho(XY)/gamma^2 " << t.spectral_radius;
    if (!std::isnan(t.x_residual)) line << "; residual X " << t.x_residual;
    if (!std::isnan(t.y_residual)) line << ", Y " << t.y_residual;
    std::cerr << line.str() << '\n';
  }
}

double parse_regularization(const std::string& text) {
  if (text.empty()) return 0.0;
  if (text == "auto") return -1.0;
  std::size_t used = 0;
  double eps = 0.0;
  try {
    eps = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !(eps > 0.0) || !std::isfinite(eps))
    throw InvalidInput("--regularize: expected \"auto\" or an eps > 0, got \"" + text + "\"");
  return eps;
}

lti::StateFeedbackPlant state_feedback_plant(const lti::StateSpace& P, Index nmeas, Index ncon) {
  if (P.is_discrete()) throw InvalidInput("--state-feedback: continuous-time plants only");
  const Index nw = P.num_inputs() - ncon, nz = P.num_outputs() - nmeas;
  lti::StateFeedbackPlant plant;
  plant.A = P.A();
  plant.B1 = P.B().leftCols(nw);
  plant.B2 = P.B().rightCols(ncon);
  plant.C1 = P.C().topRows(nz);
  plant.D11 = P.D().topLeftCorner(nz, nw);
  plant.D12 = P.D().topRightCorner(nz, ncon);
  return plant;
}

void run(const Args& args) {
  const io::ModelFile file = load_model(args.in);
  Index ncon = args.ncon, nmeas = args.nmeas;
  if ((ncon == 0) != (nmeas == 0)) throw InvalidInput("--ncon, --nmeas: give both or neither");
  if (ncon == 0) {
    if (!file.partition)
      throw InvalidInput("--ncon, --nmeas: the model has no ncon/nmeas partition; give both");
    ncon = file.partition->ncon;
    nmeas = file.partition->nmeas;
  }
  lti::HinfSynthesisOptions options;
  options.relative_tolerance = args.rel_tol;
  options.suboptimality = args.suboptimal;
  options.gamma_max = args.gamma_max;
  options.regularization = parse_regularization(args.regularize);

  nlohmann::json document;
  std::optional<lti::StateSpace> controller;  // set when verified
  std::string status, message;
  std::vector<lti::GammaTest> log;
  if (args.state_feedback) {
    if (ncon >= file.model.num_inputs() || nmeas >= file.model.num_outputs())
      throw InvalidInput("--ncon, --nmeas: expected fewer than the plant's " +
                         std::to_string(file.model.num_inputs()) + " inputs and " +
                         std::to_string(file.model.num_outputs()) + " outputs");
    const lti::StateFeedbackResult r =
        lti::hinf_state_feedback(state_feedback_plant(file.model, nmeas, ncon), options);
    if (r.status == lti::HinfSynthesisStatus::invalid_input) throw InvalidInput(r.message);
    lti::StateSpace K =
        lti::StateSpace::gain(r.K.size() ? r.K : Matrix::Zero(ncon, file.model.num_states()));
    K.set_input_names(lti::default_names("x", file.model.num_states()));
    K.set_output_names(std::vector<std::string>(file.model.input_names().end() - ncon,
                                                file.model.input_names().end()));
    status = lti::to_string(r.status);
    message = r.message;
    log = r.log;
    if (r.ok()) controller = K;
    document = {{"gamma_opt", number_to_json(r.gamma_opt)},
                {"gamma", number_to_json(r.gamma)},
                {"controller", r.ok() ? io::model_to_json(K) : nlohmann::json(nullptr)},
                {"closed_loop_hinf", number_to_json(r.closed_loop_hinf)},
                {"closed_loop_max_real_pole", number_to_json(r.closed_loop_max_real_pole)},
                {"assumptions", io::assumptions_to_json(r.assumptions)}};
  } else {
    const lti::OutputFeedbackResult r = lti::hinf_output_feedback(file.model, nmeas, ncon, options);
    if (r.status == lti::HinfSynthesisStatus::invalid_input) throw InvalidInput(r.message);
    status = lti::to_string(r.status);
    message = r.message;
    log = r.log;
    if (r.ok()) controller = r.controller;
    document = {{"gamma_opt", number_to_json(r.gamma_opt)},
                {"gamma", number_to_json(r.gamma)},
                {"controller", r.ok() ? io::model_to_json(r.controller) : nlohmann::json(nullptr)},
                {"closed_loop_hinf", number_to_json(r.closed_loop_hinf)},
                {"closed_loop_max_real_pole", number_to_json(r.closed_loop_max_real_pole)},
                {"regularization", r.regularization},
                {"assumptions", io::assumptions_to_json(r.assumptions)}};
  }
  document["status"] = status;
  document["message"] = message;
  document["mode"] = args.state_feedback ? "state_feedback" : "output_feedback";
  document["log"] = io::gamma_log_to_json(log);
  if (args.verbose) {
    print_log(log);
    std::cerr << message << '\n';
  }
  // The controller alone, as a model file that freqresp, c2d and codegen --model read.
  if (controller && !args.controller_out.empty()) io::write_model(args.controller_out, *controller);
  emit_json(args.out, document);
  if (status != "ok")
    throw NoSolution(status + ": " + message +
                     (args.controller_out.empty() ? "" : " (no controller written)"));
}

// Verified full-order optima of the DGKF-regular dev plants (docs/algorithms.md, sec. 5).
const std::map<std::string, double>& compleib_references() {
  static const std::map<std::string, double> references = {{"AC4", 0.557291},  {"AC8", 1.616481},
                                                           {"HE5", 1.765037},  {"NN13", 10.18426},
                                                           {"NN14", 9.431387}, {"CDP", 0.4779007}};
  return references;
}

struct BenchArgs {
  std::string suite = "compleib", data, plants, json, regularize;  // data: --data
  double rel_tol = 1e-6;
};

// Independent evidence for a refusal, computed here from the plant and the witness the
// synthesis named (not by lti/assumptions): the smallest singular value, relative to the norm
// of the data, of the matrix that must lose rank if the assumption really fails.
//   stabilizable / detectable: PBH [A - lambda I, B2] / [A - lambda I; C2] at each named mode,
//     which must also not be stable (Re lambda >= -1e-8 max(1, |lambda|));
//   D12 / D21 rank: sigma_min(D12) / ||[C1 D12]||_2 (D21 with B1');
//   axis zeros: the Rosenbrock matrix [A - jwI, B; C, D] at w = Im z.
// Confirmed when that number is at most kEvidenceTolerance (1e-8, about sqrt(eps): a multiple
// mode is only resolved to that).
constexpr double kEvidenceTolerance = 1e-8;

double sigma_min_relative(const ComplexMatrix& M, double scale) {
  if (M.size() == 0) return 0.0;
  const Eigen::BDCSVD<ComplexMatrix> svd(M);
  const Index k = std::min(M.rows(), M.cols());
  return svd.singularValues()(k - 1) / std::max(scale, std::numeric_limits<double>::min());
}

struct Evidence {
  bool confirmed = false;
  std::string text;
};

Evidence refusal_evidence(const lti::StateSpace& P, Index nmeas, Index ncon,
                          const lti::AssumptionCheck& check) {
  const Index n = P.num_states(), nw = P.num_inputs() - ncon, nz = P.num_outputs() - nmeas;
  const Matrix& A = P.A();
  const Matrix B1 = P.B().leftCols(nw), B2 = P.B().rightCols(ncon);
  const Matrix C1 = P.C().topRows(nz), C2 = P.C().bottomRows(nmeas);
  const Matrix D12 = P.D().topRightCorner(nz, ncon), D21 = P.D().bottomLeftCorner(nmeas, nw);
  Evidence e;
  char buffer[160];
  auto worst = [&](double value, const std::string& what) {
    std::snprintf(buffer, sizeof buffer, "%s%s = %.2e", e.text.empty() ? "" : "; ", what.c_str(),
                  value);
    e.text += buffer;
    return value;
  };
  const std::string& name = check.name;
  if (name.find("stabilizable") != std::string::npos ||
      name.find("detectable") != std::string::npos) {
    const bool dual = name.find("detectable") != std::string::npos;
    const Matrix M = dual ? C2 : B2;
    // [A B2] or [A; C2] (Eigen's comma initializer stacks by the target's shape).
    Matrix data = dual ? Matrix(n + M.rows(), n) : Matrix(n, n + M.cols());
    data << A, M;
    e.confirmed = !check.witnesses.empty();
    for (const Complex& lambda : check.witnesses) {
      ComplexMatrix pencil = dual ? ComplexMatrix(n + M.rows(), n) : ComplexMatrix(n, n + M.cols());
      ComplexMatrix shifted = A.cast<Complex>();
      shifted.diagonal().array() -= lambda;
      pencil << shifted, M.cast<Complex>();
      const double pbh = worst(sigma_min_relative(pencil, data.norm()), "PBH");
      const bool not_stable = lambda.real() >= -1e-8 * std::max(1.0, std::abs(lambda));
      e.confirmed = e.confirmed && pbh <= kEvidenceTolerance && not_stable;
    }
    return e;
  }
  if (name.find("D12") == 0 || name.find("D21") == 0) {
    const bool d12 = name.find("D12") == 0;
    const Matrix D = d12 ? D12 : Matrix(D21.transpose());
    const Matrix M = d12 ? C1 : Matrix(B1);
    Matrix MD(D.rows(), M.cols() + D.cols());
    MD << M, D;
    if (D.rows() < D.cols()) {
      e.confirmed = true;
      e.text = "fewer rows than columns";
      return e;
    }
    const double scale = Eigen::JacobiSVD<Matrix>(MD).singularValues()(0);
    e.confirmed = worst(sigma_min_relative(D.cast<Complex>(), scale), "sigma_min") <= 1e-10;
    return e;
  }
  if (name.find("zeros") != std::string::npos) {
    const bool side12 = name.find("B2; C1, D12") != std::string::npos;
    const Matrix& B = side12 ? B2 : B1;
    const Matrix& C = side12 ? C1 : C2;
    const Matrix& D = side12 ? D12 : D21;
    Matrix S(n + C.rows(), n + B.cols());
    S << A, B, C, D;
    e.confirmed = !check.witnesses.empty();
    for (const Complex& z : check.witnesses) {
      ComplexMatrix R = S.cast<Complex>();
      R.topLeftCorner(n, n).diagonal().array() -= Complex(0.0, z.imag());
      const double value = worst(sigma_min_relative(R, S.norm()), "Rosenbrock sigma_min");
      e.confirmed = e.confirmed && value <= kEvidenceTolerance;
    }
    return e;
  }
  e.text = "no independent test for this assumption";
  return e;
}

// Every COMPleib plant (or the chosen ones) through hinf_output_feedback: the regular ones are
// iterated, the others answered with the failed assumption; one table row per plant, classed
//   solved   status ok and the controller passes the closed-loop check here (stable,
//            ||T_zw||_inf <= gamma (1 + 1e-6) by hinf_norm on lft_lower of the plant as given);
//   refused  an assumption failed and refusal_evidence confirms it;
//   wrong    anything else (infeasible, not converged, verification failed, unconfirmed).
void run_bench(const BenchArgs& args) {
  if (args.suite != "compleib")
    throw InvalidInput("--suite: expected compleib, got \"" + args.suite + "\"");
  const double regularization = parse_regularization(args.regularize);
  const std::filesystem::path dir = benchmarks::collection_dir("compleib", args.data);
  if (dir.empty() || !std::filesystem::is_directory(dir))
    throw InvalidInput("--data: no folder " + (dir.empty() ? std::string("data/compleib") : dir.string()) +
                       " (the COMPleib NAME.json folder; default: the bundled data/compleib, "
                       "or $KESTREL_DATA/compleib)");
  std::vector<std::string> names;
  if (args.plants.empty()) {
    for (const auto& entry : std::filesystem::directory_iterator(dir))
      if (entry.path().extension() == ".json") names.push_back(entry.path().stem().string());
    std::sort(names.begin(), names.end());
  } else {
    std::stringstream in(args.plants);
    std::string item;
    while (std::getline(in, item, ',')) {
      if (!std::filesystem::exists(dir / (item + ".json")))
        throw InvalidInput("--plants: no plant " + item + " in " + dir.string());
      names.push_back(item);
    }
  }
  nlohmann::json rows = nlohmann::json::array();
  std::ostringstream table;
  char line[1024];
  std::snprintf(line, sizeof line, "%-6s %4s  %-19s %-7s %14s %12s %10s %14s %8s %6s %9s  %s\n",
                "plant", "n", "status", "class", "gamma_opt", "reference", "rel.diff",
                "||T_zw||inf", "eps", "tests", "seconds", "evidence");
  table << line;
  std::map<std::string, int> counts;
  for (const std::string& name : names) {
    const io::ModelFile file = io::read_model(dir / (name + ".json"));
    const Index nmeas = file.partition->nmeas, ncon = file.partition->ncon;
    lti::HinfSynthesisOptions options;
    options.relative_tolerance = args.rel_tol;
    options.suboptimality = 1e-3;
    options.regularization = regularization;
    const auto start = std::chrono::steady_clock::now();
    const lti::OutputFeedbackResult r =
        lti::hinf_output_feedback(file.model, nmeas, ncon, options);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const auto ref = compleib_references().find(name);
    const double reference = ref == compleib_references().end() ? lti::kNotComputed : ref->second;
    const double diff = r.gamma_opt / reference - 1.0;
    std::string status = lti::to_string(r.status), verdict = "wrong", evidence;
    double loop_norm = lti::kNotComputed;
    if (r.ok()) {
      const lti::StateSpace loop = lti::lft_lower(file.model, r.controller, nmeas, ncon);
      if (lti::is_stable(loop)) loop_norm = lti::hinf_norm(loop).norm;
      if (loop_norm <= r.gamma * (1.0 + 1e-6)) verdict = "solved";
      evidence = "independent ||T_zw||inf / gamma = " + format_double(loop_norm / r.gamma);
    } else if (r.status == lti::HinfSynthesisStatus::assumption_failed) {
      for (const auto& c : r.assumptions)
        if (!c.holds) {
          status += ": " + c.name.substr(0, c.name.find(' ', 4));
          const Evidence e = refusal_evidence(file.model, nmeas, ncon, c);
          verdict = e.confirmed ? "refused" : "wrong";
          evidence = c.name + ": " + e.text;
          break;
        }
    } else {
      evidence = r.message.substr(0, 160);
    }
    ++counts[verdict];
    std::snprintf(line, sizeof line,
                  "%-6s %4ld  %-19s %-7s %14.8g %12.8g %10.2e %14.8g %8.1e %6zu %9.3f  %s\n",
                  name.c_str(), static_cast<long>(file.model.num_states()),
                  status.substr(0, 19).c_str(), verdict.c_str(), r.gamma_opt, reference, diff,
                  loop_norm, r.regularization, r.log.size(), seconds, evidence.c_str());
    table << line;
    rows.push_back({{"plant", name},
                    {"n", file.model.num_states()},
                    {"status", lti::to_string(r.status)},
                    {"class", verdict},
                    {"evidence", evidence},
                    {"message", r.message},
                    {"gamma_opt", number_to_json(r.gamma_opt)},
                    {"gamma", number_to_json(r.gamma)},
                    {"regularization", r.regularization},
                    {"reference", number_to_json(reference)},
                    {"closed_loop_hinf", number_to_json(r.closed_loop_hinf)},
                    {"independent_closed_loop_hinf", number_to_json(loop_norm)},
                    {"gamma_tests", r.log.size()},
                    {"seconds", seconds}});
  }
  std::snprintf(line, sizeof line, "solved %d, refused (confirmed) %d, wrong %d of %zu plants\n",
                counts["solved"], counts["refused"], counts["wrong"], names.size());
  table << line;
  emit("", table.str());
  if (!args.json.empty())
    emit_json(args.json, {{"suite", args.suite},
                          {"relative_tolerance", args.rel_tol},
                          {"regularize", args.regularize.empty() ? "none" : args.regularize},
                          {"solved", counts["solved"]},
                          {"refused", counts["refused"]},
                          {"wrong", counts["wrong"]},
                          {"rows", rows}});
}

}  // namespace

void register_bench_hinfsyn(CLI::App& bench) {
  auto* command = bench.add_subcommand(
      "hinfsyn", "H-inf output feedback over the COMPleib plants: gamma_opt vs references, time");
  auto args = std::make_shared<BenchArgs>();
  command->add_option("--suite", args->suite, "compleib");
  command->add_option("--data", args->data,
                      "folder with the COMPleib NAME.json files (default: the bundled data/compleib)");
  command->add_option("--plants", args->plants, "comma-separated plant names (default: all)");
  command->add_option("--rel-tol", args->rel_tol, "relative tolerance of the bisection")
      ->check(CLI::Range(1e-14, 0.5));
  command->add_option("--json", args->json, "also write the rows as JSON");
  command->add_option("--regularize", args->regularize,
                      "singular D12 / D21: eps > 0, or auto (as hinfsyn --regularize)");
  command->callback([args] { run_bench(*args); });
}

void register_hinfsyn(CLI::App& app) {
  auto* command = app.add_subcommand(
      "hinfsyn", "H-inf synthesis by gamma-iteration (DGKF output feedback or state feedback)");
  auto args = std::make_shared<Args>();
  command
      ->add_option("--in,-i,--model,-m", args->in,
                   "generalized plant JSON (Kestrel with ncon/nmeas, or COMPleib)")
      ->required();
  command->add_option("--ncon", args->ncon, "number of controls (the last inputs)")
      ->check(CLI::PositiveNumber);
  command->add_option("--nmeas", args->nmeas, "number of measurements (the last outputs)")
      ->check(CLI::PositiveNumber);
  command->add_flag("--state-feedback", args->state_feedback,
                    "design u = K x (full state), ignoring the measurements");
  command
      ->add_option("--gamma-max", args->gamma_max, "upper end of the search (default: automatic)")
      ->check(CLI::PositiveNumber);
  command->add_option("--rel-tol", args->rel_tol, "relative tolerance of the bisection on gamma")
      ->check(CLI::Range(1e-14, 0.5));
  command
      ->add_option("--suboptimal", args->suboptimal,
                   "delta: design the controller at (1 + delta) gamma_opt")
      ->check(CLI::NonNegativeNumber);
  command->add_option("--regularize", args->regularize,
                      "singular D12 / D21: eps > 0, or auto (gamma is then an upper bound)");
  command->add_option("--out,-o", args->out, "result JSON file (default: stdout)");
  command->add_option("--controller-out", args->controller_out,
                      "also write the verified controller as a model file (for codegen --model, "
                      "freqresp, c2d)");
  command->add_flag("--verbose,-v", args->verbose, "print the per-gamma log on stderr");
  command->callback([args] { run(*args); });
}

}  // namespace kestrel::cli
