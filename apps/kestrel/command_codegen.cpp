// kestrel codegen --design | --model: the dual-stage runtime controller of a design.json
// (kestrel/dualstage/controller_codegen.hpp), or any discrete (or --ts discretized) state-space
// controller (kestrel/codegen/state_space_module.hpp), as a self-contained C++ module.
#include <filesystem>
#include <iostream>

#include "cli_support.hpp"
#include "kestrel/codegen/state_space_module.hpp"
#include "kestrel/dualstage/controller_codegen.hpp"
#include "kestrel/dualstage/design_io.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/lti/discretization.hpp"

namespace kestrel::cli {

namespace {

struct CodegenArgs {
  std::string model, design, compensation = "adaptive", out, name = "controller",
                             name_space = "kestrel_generated", precision = "double", y_min, y_max;
  double sample_time = 0.0;
};

codegen::GeneratedModule model_module(const CodegenArgs& args, codegen::ModuleOptions options) {
  lti::StateSpace sys = load_model(args.model).model;
  if (args.sample_time > 0.0) {
    if (sys.is_discrete())
      throw_invalid(
          "--ts", "the model is already discrete (Ts = " + std::to_string(sys.sample_time()) + ")");
    sys = lti::c2d(sys, args.sample_time);
  }
  if (!args.y_min.empty()) {
    options.output_min = parse_vector(args.y_min, "--y-min");
    options.output_max = parse_vector(args.y_max, "--y-max");
  }
  return codegen::generate_state_space_module(sys, options);
}

codegen::GeneratedModule design_module(const CodegenArgs& args,
                                       const codegen::ModuleOptions& options) {
  if (args.sample_time > 0.0 || !args.y_min.empty())
    throw_invalid("--design", "--ts, --y-min and --y-max apply to --model only");
  dualstage::ControllerOptions controller;
  controller.compensation = dualstage::compensation_from_string(args.compensation);
  return dualstage::generate_controller_module(
      dualstage::make_controller(dualstage::read_design(args.design), controller), options);
}

}  // namespace

void register_codegen(CLI::App& app) {
  auto* command = app.add_subcommand(
      "codegen", "controller source: one header + one source, no heap, no exceptions, no stdio");
  auto args = std::make_shared<CodegenArgs>();
  auto* model = command->add_option("--model", args->model, "state-space controller JSON");
  auto* design = command->add_option("--design", args->design,
                                     "dual-stage design.json (kestrel dualstage design)");
  model->excludes(design);
  command->add_option("--compensation", args->compensation, "dual-stage: model compensation")
      ->check(CLI::IsMember({"adaptive", "nominal_linear", "none"}));
  command->add_option("--out,-o", args->out, "output directory")->required();
  command->add_option("--name", args->name,
                      "symbol prefix and file name (an identifier, not a C++ keyword)");
  command->add_option("--namespace", args->name_space, "C++ namespace (\"\" for none)");
  command->add_option("--precision", args->precision, "real type")
      ->check(CLI::IsMember({"double", "float"}));
  command->add_option("--ts", args->sample_time,
                      "--model: discretize a continuous model with ZOH at this sample time [s]");
  auto* y_min = command->add_option("--y-min", args->y_min, "--model: output lower limits, a,b,..");
  auto* y_max = command->add_option("--y-max", args->y_max, "--model: output upper limits, a,b,..");
  y_min->needs(y_max);
  y_max->needs(y_min);
  command->callback([args] {
    codegen::ModuleOptions options;
    options.name = args->name;
    options.name_space = args->name_space;
    options.precision = codegen::precision_from_string(args->precision);
    if (args->design.empty() && args->model.empty())
      throw_invalid("codegen", "give --design design.json or --model controller.json");
    const codegen::GeneratedModule module =
        args->design.empty() ? model_module(*args, options) : design_module(*args, options);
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
