// kestrel dualstage design: the seed paper's dual-stage H-inf design from a configuration
// (default: the bundled one, weights fitted from data/frf/), written to an output directory.
#include <filesystem>
#include <iostream>

#include "cli_support.hpp"
#include "kestrel/benchmarks/data_dir.hpp"
#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/design_io.hpp"
#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/io/atomic_file.hpp"

namespace kestrel::cli {

namespace {

void register_design(CLI::App& group) {
  auto* command = group.add_subcommand(
      "design",
      "weights (certified W1 fits of the measured FRFs, W2 of (23)), augmented plant (21), "
      "H-inf gain by gamma-iteration, closed-loop and robustness checks");
  struct Args {
    std::string config, out, write_config;
  };
  auto args = std::make_shared<Args>();
  command->add_option("--config,-c", args->config,
                      "design configuration, JSON, YAML or TOML by extension (default: the bundled "
                      "data/dualstage/default.json)");
  command->add_option("--out,-o", args->out, "output directory")->required();
  command->add_option("--write-config", args->write_config,
                      "also write the full configuration used (every default filled in) here");
  command->callback([args] {
    const std::filesystem::path config_path =
        args->config.empty()
            ? benchmarks::bundled_data_dir() / "dualstage" / "default.json"
            : std::filesystem::path(args->config);
    const dualstage::DesignConfig config = dualstage::read_config(config_path);
    const dualstage::DesignReport report = dualstage::design_dualstage(config);
    const nlohmann::json summary = dualstage::design_summary(report);

    // Everything is computed before the first file is written; each file is atomic.
    const std::filesystem::path out = args->out;
    dualstage::write_design_directory(out, report, summary);
    if (!args->write_config.empty())
      io::write_file_atomically(args->write_config,
                                dualstage::config_to_json(config).dump(2) + "\n");
    const auto& robust = report.robustness;
    if (!robust.stable_on_measured)
      std::cerr << "WARNING: the loop is unstable on the measured model\n";
    if (!(robust.measured_discrete_radius < 1.0))
      std::cerr << "WARNING: the sampled loop on the measured model is unstable at Ts = "
                << report.design.control_period << " s (radius " << robust.measured_discrete_radius
                << ")\n";
    if (!robust.frf_check_passed) std::cerr << "WARNING: the FRF winding check failed\n";
    const auto& loop = report.closed_loop;
    std::cout << config_path.string() << ": gamma_opt " << report.design.gamma_opt << ", gamma "
              << report.design.gamma << "; rho (" << report.rho_gimbal << ", " << report.rho_lens
              << ")"
              << "; bandwidths " << loop.coarse_bandwidth_hz << " Hz coarse, "
              << loop.overall_bandwidth_hz << " Hz overall; " << report.robustness.message
              << "\nwrote " << (out / "design.json").string() << "\n";
  });
}

}  // namespace

void register_dualstage(CLI::App& app) {
  auto* group = app.add_subcommand(
      "dualstage", "the dual-stage inertially stabilized platform (Song et al. 2018)");
  group->require_subcommand(1);
  register_design(*group);
  register_dualstage_simulate(*group);
  register_dualstage_montecarlo(*group);
}

}  // namespace kestrel::cli
