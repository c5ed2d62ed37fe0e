// kestrel norm: system norms (H2 now; H-inf joins with the H-inf work).
#include <cmath>

#include "cli_support.hpp"
#include "kestrel/lti/norms.hpp"

namespace kestrel::cli {

void register_norm(CLI::App& app) {
  auto* command = app.add_subcommand("norm", "system norms (JSON)");
  struct Args {
    std::string model, out;
    bool h2 = false;
  };
  auto args = std::make_shared<Args>();
  add_model_option(*command, args->model);
  command->add_flag("--h2", args->h2, "H2 norm (Gramian / Lyapunov based)")->required();
  command->add_option("--out,-o", args->out, "output JSON file (default: stdout)");
  command->callback([args] {
    const io::ModelFile file = load_model(args->model);
    const lti::NormResult h2 = lti::h2_norm(file.model);
    nlohmann::json result = {{"status", solvers::to_string(h2.status)},
                             {"message", h2.message},
                             {"relative_residual", h2.relative_residual},
                             {"seconds", h2.seconds}};
    // JSON has no infinity: an unbounded norm is the string "inf", as formats.md specifies.
    result["h2"] = number_to_json(h2.value);
    emit_json(args->out, result);
    // An unstable model has the answer inf; any other non-ok status has no answer (NaN).
    if (!h2.ok() && h2.status != solvers::Status::unstable) {
      throw NoSolution(std::string(solvers::to_string(h2.status)) + ": " + h2.message);
    }
  });
}

}  // namespace kestrel::cli
