// kestrel: the command line of the Kestrel robust-control toolbox.
//
// Exit status: 0 success; 1 invalid input, a usage error or a failed operation (one line on
// stderr); 2 results without a solution (care, dare: the JSON with its status is still written).
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>
#include <new>

#include "cli_support.hpp"
#include "margins_command.hpp"
#include "kestrel/solvers/memory_policy.hpp"

int main(int argc, char** argv) {
  kestrel::solvers::retain_freed_memory();  // see memory_policy.hpp: page faults at n >= 100
  CLI::App app{"Kestrel: robust-control design toolbox", "kestrel"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "kestrel 0.1.0");
  app.footer(
      "Exit status: 0 success; 1 invalid input, usage error or failure (one line on stderr); "
      "2 no solution (care, dare: the result is still written).");
  app.failure_message([](const CLI::App*, const CLI::Error& e) {
    return "kestrel: " + kestrel::cli::one_line(e.what()) + " (see --help)\n";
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
  kestrel::cli::register_margins(app);
  kestrel::cli::register_hinfsyn(app);
  kestrel::cli::register_weights(app);
  kestrel::cli::register_identify(app);
  kestrel::cli::register_care(app);
  kestrel::cli::register_dare(app);
  kestrel::cli::register_bench(app);
  kestrel::cli::register_dualstage(app);
  kestrel::cli::register_codegen(app);
  kestrel::cli::register_design_pipeline(app);
  kestrel::cli::register_connect(app);
  kestrel::cli::register_augw(app);

  kestrel::cli::install_out_of_memory_handlers(app);
  auto fail = [&](const std::string& message, int status) {
    std::cerr << kestrel::cli::command_line_name(app) << ": " << kestrel::cli::one_line(message)
              << '\n';
    return status;
  };
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every usage error is status 1 like any other bad input.
    return app.exit(e) == 0 ? 0 : 1;
  } catch (const kestrel::cli::NoSolution& e) {
    return fail(e.what(), 2);
  } catch (const std::bad_alloc&) {
    fail("out of memory reading or processing " + kestrel::cli::input_files(app) +
             " (std::bad_alloc)",
         1);
    // Skip the exit handlers: OpenBLAS's shutdown waits for a worker that retries a failed
    // buffer allocation for ever when the address space is exhausted.
    std::cout.flush();
    std::_Exit(1);
  } catch (const std::exception& e) {
    return fail(e.what(), 1);
  } catch (...) {
    return fail("unexpected error processing " + kestrel::cli::input_files(app), 1);
  }
  return 0;
}
