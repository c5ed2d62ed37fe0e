// kestrel weights perf | fit: performance (W2) and uncertainty (W1) weights.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "cli_support.hpp"
#include "kestrel/design/report.hpp"
#include "kestrel/weights/closed_loop_cost.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "kestrel/weights/frf_sanity.hpp"
#include "kestrel/weights/performance_weight.hpp"
#include "kestrel/weights/uncertainty.hpp"
#include "kestrel/weights/w1_fit.hpp"
#include "kestrel/weights/w1_plot_data.hpp"
#include "weights_plot.hpp"

namespace kestrel::cli {

namespace {

void register_perf(CLI::App& weights) {
  auto* command = weights.add_subcommand(
      "perf",
      "W2: the seed form (s/Ms + wb)/(s + wb A) from --ms --wb --a, or makeweight-style from "
      "--dc --crossover --magnitude --hf [--order N]");
  struct Args {
    double ms = 0, wb = 0, a = 0, dc = 0, crossover = 0, magnitude = 0, hf = 0;
    int order = 1;
    std::string out;
  };
  auto args = std::make_shared<Args>();
  auto* ms = command->add_option("--ms", args->ms, "peak sensitivity Ms (> 1); seed paper: 1.5");
  auto* wb = command->add_option("--wb", args->wb, "bandwidth wb, rad/s; seed paper: 50.24");
  auto* a = command->add_option("--a", args->a, "DC sensitivity A (< 1); seed paper: 0.01");
  auto* dc = command->add_option("--dc", args->dc, "makeweight: DC gain");
  auto* crossover =
      command->add_option("--crossover", args->crossover, "makeweight: crossover frequency, rad/s");
  auto* magnitude =
      command->add_option("--magnitude", args->magnitude, "makeweight: |W| at the crossover");
  auto* hf = command->add_option("--hf", args->hf, "makeweight: high-frequency gain");
  auto* order =
      command->add_option("--order", args->order, "makeweight: order (Butterworth pattern)");
  ms->needs(wb, a);
  wb->needs(ms, a);
  a->needs(ms, wb);
  for (CLI::Option* o : {dc, crossover, magnitude, hf}) {
    o->needs(dc, crossover)->needs(magnitude, hf)->excludes(ms);
  }
  order->needs(dc);
  command->add_option("--out,-o", args->out, "output model JSON (default: stdout)");
  command->callback([args, ms, dc] {
    if (ms->count() == 0 && dc->count() == 0) {
      throw_invalid("weights perf",
                    "give either --ms --wb --a or --dc --crossover --magnitude --hf");
    }
    const weights::PerformanceWeight w =
        ms->count() ? weights::first_order_performance_weight(args->ms, args->wb, args->a)
                    : weights::makeweight(args->dc, args->crossover, args->magnitude, args->hf,
                                          args->order);
    nlohmann::json document = io::model_to_json(w.model);
    document["weight"] = {{"dc_gain", w.dc_gain},
                          {"hf_gain", w.hf_gain},
                          {"crossover_frequency", w.crossover_frequency},
                          {"crossover_magnitude", w.crossover_magnitude},
                          {"corner_frequency", w.corner_frequency},
                          {"order", w.order}};
    emit_json(args->out, document);
  });
}

void register_fit(CLI::App& weights) {
  auto* command = weights.add_subcommand(
      "fit", "W1: certified additive/multiplicative uncertainty weight from measured FRFs");
  struct Args {
    std::vector<std::string> frf;
    std::string nominal, centre, form = "additive", optimizer = "both", out, report, plot,
                                 controller;
    bool positive_feedback = false, scaled_start = false;
    int order = -1, max_order = 6, averages = 0, relative_degree = 0;
    double target_db = 6.0, error_multiplier = 1.0;
    bool inflate = false;
    weights::FrfCsvOptions csv;  // --freq-col ... (add_frf_csv_options)
  };
  auto args = std::make_shared<Args>();
  command->add_option("--frf", args->frf, "measured FRF files (CSV/TSV, UFF 58, .mat); repeat")
      ->required();
  add_frf_csv_options(*command, args->csv);
  auto* nominal = command->add_option("--nominal", args->nominal, "nominal model JSON");
  auto* centre =
      command
          ->add_option("--centre", args->centre,
                       "no nominal model: the centre of the measurement cloud is the nominal "
                       "(minimax: smallest enclosing circle per frequency; mean)")
          ->check(CLI::IsMember({"minimax", "mean"}))
          ->excludes(nominal);
  nominal->excludes(centre);
  command->add_option("--form", args->form, "uncertainty form")
      ->check(CLI::IsMember({"additive", "input", "output"}));
  auto* order =
      command->add_option("--order", args->order, "fixed weight order")->check(CLI::Range(0, 20));
  command->add_option("--max-order", args->max_order, "highest order tried (automatic order)")
      ->check(CLI::Range(0, 20))
      ->excludes(order);
  command
      ->add_option("--relative-degree", args->relative_degree,
                   "poles minus zeros of W1 (default 0: biproper, D != 0 as H-inf design needs)")
      ->check(CLI::Range(0, 20));
  command->add_option("--target-db", args->target_db,
                      "automatic order: lowest order whose max excess is below this (dB)");
  command
      ->add_option("--optimizer", args->optimizer,
                   "ipopt (convex start only), nlopt (polish only), or both")
      ->check(CLI::IsMember({"ipopt", "nlopt", "both"}));
  command->add_flag("--scaled-start", args->scaled_start,
                    "Ipopt start with the coefficients scaled to the radius (for radii spanning "
                    "~100 dB or more, where the unscaled start stops at its iteration limit)");
  command->add_flag("--inflate", args->inflate,
                    "inflate the radius by the FRF random error from coherence (needs --averages)");
  command->add_option("--averages", args->averages, "number of averages behind each FRF");
  command->add_option("--error-multiplier", args->error_multiplier,
                      "--inflate: the random error is added this many times (default 1)");
  command->add_option("--out,-o", args->out, "weight model JSON (default: stdout)");
  command->add_option("--report", args->report, "fit report JSON");
  command->add_option("--plot", args->plot,
                      "Bode magnitude plot (SVG, gnuplot): r, the step envelope, |W1| and the "
                      "tightest point");
  auto* controller = command->add_option(
      "--controller", args->controller,
      "controller model JSON: report the closed-loop cost ||W1 M||inf against max_k r_k "
      "|M(jw_k)| (M = K S, or T_i / T for --form input / output), needs --nominal");
  controller->needs(nominal);
  command
      ->add_flag("--positive-feedback", args->positive_feedback,
                 "the controller acts as u = K y (as kestrel hinfsyn writes it), not u = -K y")
      ->needs(controller);
  command->callback([args] {
    if (args->nominal.empty() && args->centre.empty())
      throw_invalid("weights fit", "give --nominal MODEL.json or --centre minimax|mean");
    // Before the fit: a missing gnuplot must not cost the fit's time, nor leave half the outputs.
    const std::string gnuplot = args->plot.empty() ? "" : design::find_gnuplot();
    if (!args->plot.empty() && gnuplot.empty())
      throw std::runtime_error(
          "--plot: gnuplot is not on PATH (Debian: apt-get install gnuplot-nox)");
    std::vector<lti::FrequencyResponse> measurements;
    std::vector<std::string> sources;  // the file of each measurement, for the hints
    for (const auto& path : args->frf) {
      for (auto& m : weights::read_frf_file(path, args->csv)) {
        measurements.push_back(std::move(m));
        sources.push_back(path);
      }
    }
    const weights::MeasurementSet set = weights::combine_measurements(measurements);
    weights::UncertaintyOptions radius_options;
    radius_options.form = args->form == "additive" ? weights::UncertaintyForm::kAdditive
                          : args->form == "input"  ? weights::UncertaintyForm::kInputMultiplicative
                                                  : weights::UncertaintyForm::kOutputMultiplicative;
    radius_options.inflate_by_random_error = args->inflate;
    radius_options.averages = args->averages;
    radius_options.error_multiplier = args->error_multiplier;
    const lti::StateSpace nominal_model = args->nominal.empty()
                                              ? lti::StateSpace::gain(Matrix::Zero(1, 1))
                                              : load_model(args->nominal).model;
    if (!args->nominal.empty()) {
      for (std::size_t i = 0; i < measurements.size(); ++i)
        for (const std::string& hint :
             weights::frf_sanity_hints(measurements[i], nominal_model, sources[i]))
          std::cerr << "WARNING: " << hint << "\n";
    }
    const lti::StateSpace controller_model = args->controller.empty()
                                                 ? lti::StateSpace::gain(Matrix::Zero(1, 1))
                                                 : load_model(args->controller).model;
    const weights::UncertaintyRadius radius =
        args->centre.empty()
            ? weights::uncertainty_radius(set.measurements, nominal_model, radius_options)
            : weights::uncertainty_radius(
                  set.measurements,
                  weights::measurement_centre(
                      set.measurements, args->centre == "mean" ? weights::CloudCentre::kMean
                                                               : weights::CloudCentre::kMinimax),
                  radius_options);
    if (radius.status != weights::UncertaintyStatus::kOk) throw std::runtime_error(radius.message);

    weights::W1FitOptions fit_options;
    fit_options.order = args->order;
    fit_options.max_order = args->max_order;
    fit_options.target_excess_db = args->target_db;
    fit_options.scaled_start = args->scaled_start;
    fit_options.relative_degree = args->relative_degree;
    fit_options.optimizer = args->optimizer == "ipopt"   ? weights::W1Optimizer::kIpopt
                            : args->optimizer == "nlopt" ? weights::W1Optimizer::kNlopt
                                                         : weights::W1Optimizer::kBoth;
    // Progress on stderr once the fit has run for more than 1 s: one line per order.
    const auto fit_start = std::chrono::steady_clock::now();
    fit_options.on_order = [fit_start](const weights::W1OrderRow& row) {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - fit_start).count();
      if (elapsed <= 1.0) return;
      std::fprintf(stderr, "kestrel weights fit: order %d: max excess %.3f dB%s (%.1f s)\n",
                   row.order, row.max_excess_db, row.certified ? "" : " (not certified)", elapsed);
    };
    const weights::W1FitResult fit =
        weights::fit_uncertainty_weight(radius.frequencies, radius.radius, fit_options);
    if (!fit.certified) {
      throw std::runtime_error("the fitted weight is not certified: " + fit.message);
    }
    if (fit.status == weights::W1FitStatus::kTargetNotReached)
      std::fprintf(stderr, "kestrel weights fit: target_not_reached: %s\n", fit.message.c_str());
    nlohmann::json report = weights::to_json(fit);
    report["measurements"] = set.measurements.size();
    report["grid"] = set.message;
    report["form"] = args->form;
    report["nominal"] = args->centre.empty() ? args->nominal : "centre (" + args->centre + ")";
    if (!args->controller.empty()) {
      const weights::ClosedLoopCost cost =
          weights::closed_loop_cost(nominal_model, controller_model, fit.weight, radius.frequencies,
                                    radius.radius, radius_options.form, args->positive_feedback);
      const auto finite_or_null = [](double x) {
        return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);
      };
      report["closed_loop"] = {{"controller", args->controller},
                               {"transfer", cost.transfer},
                               {"positive_feedback", args->positive_feedback},
                               {"stable", cost.closed_loop_stable},
                               {"raw_radius_peak", cost.raw_peak},
                               {"raw_radius_peak_frequency", cost.raw_peak_frequency},
                               {"fit_grid_peak", cost.fit_grid_peak},
                               {"fit_hinf", finite_or_null(cost.fit_hinf)},
                               {"fit_peak_frequency", finite_or_null(cost.fit_peak_frequency)},
                               {"cost_db", finite_or_null(cost.cost_db)},
                               {"message", cost.message}};
    }
    // Plot, report, then the weight: a caller that finds the weight finds the others too.
    if (!args->plot.empty()) {
      const weights::W1PlotData data = weights::w1_plot_data(fit.weight, radius.frequencies,
                                                             radius.radius, fit.tightest_frequency);
      write_w1_plot(args->plot, data, fit, gnuplot);
    }
    if (!args->report.empty()) emit_json(args->report, report);
    emit_json(args->out, io::model_to_json(fit.weight));
  });
}

}  // namespace

void register_weights(CLI::App& app) {
  auto* weights =
      app.add_subcommand("weights", "weights for H-inf design (W2 performance, W1 uncertainty)");
  weights->require_subcommand(1);
  register_perf(*weights);
  register_fit(*weights);
}

}  // namespace kestrel::cli
