// kestrel margins: classical (allmargin) and disk margins of the loop L = G K, on the model and
// on measured FRF runs (docs/user-guide.md, "Stability margins").
#include <cmath>
#include <filesystem>
#include <numbers>

#include "cli_support.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/margins.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "margins_command.hpp"

namespace kestrel::cli {

namespace {

double hz(double rad_per_s) { return rad_per_s / (2.0 * std::numbers::pi); }

nlohmann::json disk_json(const lti::DiskMargin& disk) {
  return {{"alpha", number_to_json(disk.alpha)},
          {"gain_db", number_to_json(disk.gain_db)},
          {"phase_deg", number_to_json(disk.phase_deg)},
          {"hz", number_to_json(hz(disk.frequency))}};
}

nlohmann::json crossings_json(const lti::ClassicalMargins& margins, Index loop) {
  nlohmann::json gain = nlohmann::json::array(), phase = nlohmann::json::array();
  for (const auto& c : margins.gain_crossovers) {
    gain.push_back({{"loop", loop + 1},
                    {"hz", number_to_json(hz(c.frequency))},
                    {"phase_margin_deg", number_to_json(c.phase_margin_deg)}});
  }
  for (const auto& c : margins.phase_crossovers) {
    phase.push_back({{"loop", loop + 1},
                     {"hz", number_to_json(hz(c.frequency))},
                     {"gain_margin_db", number_to_json(c.gain_margin_db)}});
  }
  return {{"gain_crossovers", gain}, {"phase_crossovers", phase}};
}

// The summary keys of one set of classical margins.
void put_classical(nlohmann::json& out, const lti::ClassicalMargins& m) {
  out["gain_margin_db"] = number_to_json(m.gain_margin_db);
  out["gain_margin_hz"] = number_to_json(hz(m.gain_margin_frequency));
  out["phase_margin_deg"] = number_to_json(m.phase_margin_deg);
  out["phase_margin_hz"] = number_to_json(hz(m.phase_margin_frequency));
}

nlohmann::json all_crossings(const std::vector<const lti::ClassicalMargins*>& loops) {
  nlohmann::json gain = nlohmann::json::array(), phase = nlohmann::json::array();
  for (std::size_t i = 0; i < loops.size(); ++i) {
    const nlohmann::json c = crossings_json(*loops[i], static_cast<Index>(i));
    for (const auto& x : c["gain_crossovers"]) gain.push_back(x);
    for (const auto& x : c["phase_crossovers"]) phase.push_back(x);
  }
  return {{"gain_crossovers", gain}, {"phase_crossovers", phase}};
}

nlohmann::json multiloop_json(const lti::MultiLoopDiskMargin& m, bool grid) {
  nlohmann::json out = disk_json(m.bound);
  out["alpha_unstructured"] = number_to_json(m.alpha_unstructured);
  std::vector<double> scaling(m.scaling.data(), m.scaling.data() + m.scaling.size());
  out["scaling"] = scaling;
  out["note"] = grid ? "grid values: alpha = 1 / max_k mu_upper((S - T)/2 at w_k) with a diagonal "
                       "D per frequency, a lower bound on the multi-loop alpha at the grid points"
                     : "alpha = 1 / ||D (S - T)/2 D^-1||_inf with one constant diagonal D: a "
                       "certified lower bound on the multi-loop alpha, not its exact value";
  return out;
}

struct Args {
  std::string plant, controller, out;
  std::vector<std::string> frf;
  weights::FrfCsvOptions csv;  // --freq-col ... (add_frf_csv_options)
  double ts = 0.0;
  long delay = 0;
};

// The loop on the model: continuous G K, or the sampled loop of a discrete K.
lti::StateSpace model_loop(const lti::StateSpace& G, const lti::StateSpace& K, const Args& a) {
  if (K.is_discrete()) return lti::sampled_loop(G, K, a.delay);
  if (G.is_discrete()) {
    throw_invalid("--plant", "a discrete plant (Ts = " + format_double(G.sample_time()) +
                                 ") needs a discrete controller with the same Ts, got a "
                                 "continuous one");
  }
  return G * K;
}

void check_arguments(const lti::StateSpace& G, const lti::StateSpace& K, const Args& a,
                     bool ts_given, bool delay_given) {
  if (K.num_inputs() != G.num_outputs() || K.num_outputs() != G.num_inputs()) {
    throw_invalid("--controller", "expected " + std::to_string(G.num_inputs()) + " outputs x " +
                                      std::to_string(G.num_outputs()) + " inputs (the plant is " +
                                      std::to_string(G.num_outputs()) + " x " +
                                      std::to_string(G.num_inputs()) + "), got " +
                                      std::to_string(K.num_outputs()) + " x " +
                                      std::to_string(K.num_inputs()));
  }
  if (ts_given) {
    if (!(a.ts > 0.0) || !std::isfinite(a.ts)) {
      throw_invalid("--ts", "expected a finite sample time > 0, got " + format_double(a.ts));
    }
    if (!K.is_discrete()) {
      throw_invalid("--ts", "the controller " + a.controller +
                                " is continuous (Ts = 0); --ts needs a discrete controller");
    }
    if (std::abs(K.sample_time() - a.ts) > 1e-12 * a.ts) {
      throw_invalid("--ts", "expected the controller's sample time " +
                                format_double(K.sample_time()) + ", got " + format_double(a.ts));
    }
  }
  if (delay_given && !K.is_discrete()) {
    throw_invalid("--delay",
                  "a delay in samples needs a discrete controller, got a continuous one");
  }
  if (!a.frf.empty() && G.is_discrete()) {
    throw_invalid("--frf", "measured FRFs are compared with a continuous plant model, got Ts = " +
                               format_double(G.sample_time()));
  }
}

// One measured run: the loop on the data (lti::measured_loop_margins).
nlohmann::json run_json(const std::string& file, std::size_t index,
                        const lti::FrequencyResponse& run, const lti::StateSpace& G,
                        const lti::StateSpace& K, const Args& a, bool model_stable) {
  lti::GridMargins m;
  try {
    m = lti::measured_loop_margins(run, G, K, K.is_discrete() ? a.delay : 0, model_stable);
  } catch (const InvalidInput& e) {
    throw InvalidInput("--frf " + file + ": " + e.what());
  }
  nlohmann::json out = {{"file", std::filesystem::path(file).filename().string()},
                        {"path", file},
                        {"index", index},
                        {"points", run.num_frequencies()},
                        {"min_hz", hz(m.min_frequency)},
                        {"max_hz", hz(m.max_frequency)},
                        {"resolution_decades", m.resolution_decades},
                        {"max_phase_step_deg", m.max_phase_step_deg},
                        {"gain_crossover_may_lie_outside", m.gain_crossover_may_lie_outside},
                        {"top_phase_deg", m.top_phase_deg},
                        {"winding", m.winding ? nlohmann::json(*m.winding) : nlohmann::json()},
                        {"closed_loop_stable", m.closed_loop_stable.value_or(false)}};
  put_classical(out, m.worst);
  std::vector<const lti::ClassicalMargins*> loops;
  for (const auto& c : m.channels) loops.push_back(&c.classical);
  out.update(all_crossings(loops));
  out["disk"] = disk_json(m.disk);
  out["disk"]["note"] = "grid value: 1 / max over the samples of |(S - T)/2|";
  if (G.num_outputs() > 1) out["multiloop"] = multiloop_json(m.multiloop, true);
  out["message"] = m.message;
  return out;
}

}  // namespace

void register_margins(CLI::App& app) {
  auto* command = app.add_subcommand(
      "margins", "gain, phase and disk margins of L = G K, on the model and measured FRFs (JSON)");
  auto args = std::make_shared<Args>();
  command->add_option("--plant", args->plant, "plant model G (JSON/.mat model file)")->required();
  command
      ->add_option("--controller", args->controller,
                   "controller K, u = K e with e = r - y (continuous, or discrete with Ts)")
      ->required();
  command->add_option("--frf", args->frf,
                      "measured plant FRF (CSV/TSV, UFF 58, .mat); repeat for several runs");
  add_frf_csv_options(*command, args->csv);
  auto* ts = command->add_option("--ts", args->ts,
                                 "sample time of the discrete controller (must match its Ts)");
  auto* delay = command
                    ->add_option("--delay", args->delay,
                                 "computation delay in samples on the controller output")
                    ->check(CLI::Range(0L, 1000L));
  command->add_option("--out,-o", args->out, "output JSON file (default: stdout)");
  command->callback([args, ts, delay] {
    const io::ModelFile plant = load_model(args->plant);
    const io::ModelFile controller = load_model(args->controller);
    const lti::StateSpace& G = plant.model;
    const lti::StateSpace& K = controller.model;
    check_arguments(G, K, *args, ts->count() > 0, delay->count() > 0);
    // Read every run before any computation: a bad file fails fast and writes nothing.
    std::vector<std::pair<std::string, std::vector<lti::FrequencyResponse>>> runs;
    for (const std::string& path : args->frf) runs.emplace_back(path, weights::read_frf_file(path, args->csv));

    const lti::LoopMargins m = lti::loop_margins(model_loop(G, K, *args));
    nlohmann::json out = {
        {"loop", "L = G K, u = K e, e = r - y; S = (I + L)^-1, T = L S"},
        {"plant", args->plant},
        {"controller", args->controller},
        {"sample_time", m.sample_time},
        {"delay_samples", K.is_discrete() ? args->delay : 0},
        {"closed_loop_stable", m.closed_loop_stable},
        {"closed_loop_stability_margin", number_to_json(m.closed_loop_stability_margin)}};
    put_classical(out, m.worst);
    std::vector<const lti::ClassicalMargins*> loops;
    for (const auto& c : m.channels) loops.push_back(&c.classical);
    out.update(all_crossings(loops));
    out["disk"] = disk_json(m.disk);
    out["disk"]["loop"] = m.worst_disk_channel + 1;
    nlohmann::json per_loop = nlohmann::json::array();
    for (std::size_t i = 0; i < m.channels.size(); ++i) {
      const lti::ChannelMargins& c = m.channels[i];
      nlohmann::json loop = {{"loop", i + 1}};
      put_classical(loop, c.classical);
      loop.update(crossings_json(c.classical, static_cast<Index>(i)));
      loop["disk"] = disk_json(c.disk);
      loop["search"] = {{"sweep_points", c.search.sweep_points},
                        {"sweep_min_hz", hz(c.search.sweep_min_frequency)},
                        {"sweep_max_hz", hz(c.search.sweep_max_frequency)},
                        {"eigenvalue_crossings", c.search.eigenvalue_crossings},
                        {"sweep_crossings", c.search.sweep_crossings},
                        {"agree", c.search.agree},
                        {"message", c.search.message}};
      per_loop.push_back(loop);
    }
    out["loops"] = per_loop;
    out["multiloop"] = multiloop_json(m.multiloop, false);
    nlohmann::json run_list = nlohmann::json::array();
    for (const auto& [path, responses] : runs) {
      for (std::size_t j = 0; j < responses.size(); ++j) {
        run_list.push_back(run_json(path, j, responses[j], G, K, *args, m.closed_loop_stable));
      }
    }
    out["runs"] = run_list;
    out["message"] = m.message;
    emit_json(args->out, out);
  });
}

}  // namespace kestrel::cli
