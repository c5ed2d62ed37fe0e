// kestrel codegen --model: a discrete (or --ts discretized) state-space controller as a
// self-contained C++ module (kestrel/codegen/state_space_module.hpp).
#include <filesystem>
#include <iostream>

#include "cli_support.hpp"
#include "kestrel/codegen/state_space_module.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/lti/discretization.hpp"

namespace kestrel::cli {

void register_codegen(CLI::App& app) {
  auto* command = app.add_subcommand(
      "codegen", "controller source: one header + one source, no heap, no exceptions, no stdio");
  struct Args {
    std::string model, out, name = "controller", name_space = "kestrel_generated",
                            precision = "double", y_min, y_max;
    double sample_time = 0.0;
  };
  auto args = std::make_shared<Args>();
  add_model_option(*command, args->model);
  command->add_option("--out,-o", args->out, "output directory")->required();
  command->add_option("--name", args->name, "symbol prefix and file name (C identifier)");
  command->add_option("--namespace", args->name_space, "C++ namespace (\"\" for none)");
  command->add_option("--precision", args->precision, "real type")
      ->check(CLI::IsMember({"double", "float"}));
  command->add_option("--ts", args->sample_time,
                      "discretize a continuous model with ZOH at this sample time [s]");
  auto* y_min = command->add_option("--y-min", args->y_min, "output lower limits, comma-separated");
  auto* y_max = command->add_option("--y-max", args->y_max, "output upper limits, comma-separated");
  y_min->needs(y_max);
  y_max->needs(y_min);
  command->callback([args] {
    lti::StateSpace sys = load_model(args->model).model;
    if (args->sample_time > 0.0) {
      if (sys.is_discrete())
        throw_invalid("--ts", "the model is already discrete (Ts = " +
                                  std::to_string(sys.sample_time()) + ")");
      sys = lti::c2d(sys, args->sample_time);
    }
    codegen::ModuleOptions options;
    options.name = args->name;
    options.name_space = args->name_space;
    options.precision = codegen::precision_from_string(args->precision);
    if (!args->y_min.empty()) {
      options.output_min = parse_vector(args->y_min, "--y-min");
      options.output_max = parse_vector(args->y_max, "--y-max");
    }
    const codegen::GeneratedModule module = codegen::generate_state_space_module(sys, options);
    const std::filesystem::path out = args->out;
    std::filesystem::create_directories(out);
    io::write_file_atomically(out / module.header_name, module.header);
    io::write_file_atomically(out / module.source_name, module.source);
    std::cout << "wrote " << (out / module.header_name).string() << " and "
              << (out / module.source_name).string() << " (" << module.multiply_adds
              << " multiply-adds per step)\n";
  });
}

}  // namespace kestrel::cli
