// kestrel augw: the mixed-sensitivity plant [W1 S; W2 K S; W3 T] of MATLAB's augw
// (lti/mixed_sensitivity.hpp), written with ncon/nmeas so that hinfsyn reads it directly.
#include "cli_support.hpp"
#include "kestrel/lti/mixed_sensitivity.hpp"

namespace kestrel::cli {

namespace {

struct AugwArgs {
  std::string plant, w1, w2, w3, out;
};

void run_augw(const AugwArgs& args) {
  const lti::StateSpace G = load_model(args.plant).model;
  const lti::StateSpace W1 = load_model(args.w1).model;
  std::optional<lti::StateSpace> W2, W3;
  if (!args.w2.empty()) W2 = load_model(args.w2).model;
  if (!args.w3.empty()) W3 = load_model(args.w3).model;
  const lti::AugmentedPlant P = lti::augw(G, W1, W2, W3);
  io::write_model(args.out, P.plant, io::PlantPartition{P.ncon, P.nmeas});
  emit_json("", {{"out", args.out},
                 {"states", P.plant.num_states()},
                 {"inputs", P.plant.input_names()},
                 {"outputs", P.plant.output_names()},
                 {"ncon", P.ncon},
                 {"nmeas", P.nmeas}});
}

}  // namespace

void register_augw(CLI::App& app) {
  auto* command = app.add_subcommand(
      "augw", "mixed-sensitivity plant [W1 S; W2 K S; W3 T] for hinfsyn (as MATLAB augw)");
  auto args = std::make_shared<AugwArgs>();
  command->add_option("--plant,-g", args->plant, "plant G model (.json or .mat)")->required();
  command->add_option("--w1", args->w1, "weight on the error e = w - G u")->required();
  command->add_option("--w2", args->w2, "weight on the control u (optional)");
  command->add_option("--w3", args->w3, "weight on the output G u (optional)");
  command->add_option("--out,-o", args->out, "output plant JSON (with ncon, nmeas)")->required();
  command->callback([args] { run_augw(*args); });
}

}  // namespace kestrel::cli
