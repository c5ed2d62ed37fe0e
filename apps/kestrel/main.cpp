// kestrel: the command line of the Kestrel robust-control toolbox.
//
// Exit status: 0 success, 1 invalid input or a failed operation (one line on stderr),
// 2 usage errors from the parser and results without a solution (care, dare: the JSON with
// its status is still written).
#include <CLI/CLI.hpp>
#include <iostream>

#include "cli_support.hpp"
#include "kestrel/solvers/memory_policy.hpp"

namespace {

std::string one_line(std::string text) {
  for (char& c : text)
    if (c == '\n') c = ' ';
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  kestrel::solvers::retain_freed_memory();  // see memory_policy.hpp: page faults at n >= 100
  CLI::App app{"Kestrel: robust-control design toolbox", "kestrel"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "kestrel 0.1.0");
  app.failure_message([](const CLI::App*, const CLI::Error& e) {
    return "kestrel: " + one_line(e.what()) + " (see --help)\n";
  });
  kestrel::cli::register_info(app);
  kestrel::cli::register_poles(app);
  kestrel::cli::register_zeros(app);
  kestrel::cli::register_freqresp(app);
  kestrel::cli::register_c2d(app);
  kestrel::cli::register_d2c(app);
  kestrel::cli::register_norm(app);
  kestrel::cli::register_lsim(app);
  kestrel::cli::register_step(app);
  kestrel::cli::register_hinfnorm(app);
  kestrel::cli::register_hinfsyn(app);
  kestrel::cli::register_weights(app);
  kestrel::cli::register_care(app);
  kestrel::cli::register_dare(app);
  kestrel::cli::register_bench(app);
  kestrel::cli::register_dualstage(app);
  kestrel::cli::register_codegen(app);
  kestrel::cli::register_design_pipeline(app);

  std::string command = "kestrel";
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const kestrel::cli::NoSolution& e) {
    for (const CLI::App* sub : app.get_subcommands()) command += " " + sub->get_name();
    std::cerr << command << ": " << one_line(e.what()) << '\n';
    return 2;
  } catch (const std::exception& e) {
    for (const CLI::App* sub : app.get_subcommands()) command += " " + sub->get_name();
    std::cerr << command << ": " << one_line(e.what()) << '\n';
    return 1;
  }
  return 0;
}
