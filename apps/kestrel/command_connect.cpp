// kestrel connect: blocks joined by named signals (lti/connect.hpp) from a configuration
// (io/connect_config.hpp), written as a model file with channel names and, when the
// configuration gives them, ncon/nmeas for hinfsyn. Prints the states before and after the
// minimal realization.
#include "cli_support.hpp"
#include "kestrel/io/connect_config.hpp"
#include "kestrel/lti/connect.hpp"

namespace kestrel::cli {

namespace {

struct ConnectArgs {
  std::string config, out;
};

void run_connect(const ConnectArgs& args) {
  const io::ConnectConfig config = io::read_connect_config(args.config);
  lti::ConnectResult result = [&] {
    try {
      return lti::connect(config.spec, config.options);
    } catch (const InvalidInput& e) {
      throw InvalidInput(args.config + ": " + e.what());
    }
  }();
  if (config.partition) {
    const lti::StateSpace& P = result.system;
    if (config.partition->ncon > P.num_inputs() || config.partition->nmeas > P.num_outputs())
      throw InvalidInput(args.config + ": ncon, nmeas: expected at most the " +
                         std::to_string(P.num_inputs()) + " inputs and " +
                         std::to_string(P.num_outputs()) + " outputs, got " +
                         std::to_string(config.partition->ncon) + " and " +
                         std::to_string(config.partition->nmeas));
  }
  io::write_model(args.out, result.system, config.partition);
  nlohmann::json summary = {{"out", args.out},
                            {"states_before", result.states_before},
                            {"states_after", result.states_after},
                            {"inputs", result.system.input_names()},
                            {"outputs", result.system.output_names()},
                            {"sample_time", result.system.sample_time()},
                            {"loop_rcond", result.loop_rcond}};
  if (config.partition) {
    summary["ncon"] = config.partition->ncon;
    summary["nmeas"] = config.partition->nmeas;
  }
  emit_json("", summary);
}

}  // namespace

void register_connect(CLI::App& app) {
  auto* command = app.add_subcommand(
      "connect", "interconnect blocks joined by named signals (as MATLAB connect), minimal");
  auto args = std::make_shared<ConnectArgs>();
  command->add_option("--config,-c", args->config, "interconnection (.yaml, .json or .toml)")
      ->required();
  command->add_option("--out,-o", args->out, "output model JSON")->required();
  command->callback([args] { run_connect(*args); });
}

}  // namespace kestrel::cli
