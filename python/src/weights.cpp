// Weights: W2 performance weights (weights/performance_weight.hpp: makeweight and the seed's
// first-order form), measured FRFs and their uncertainty radius (weights/frf_readers.hpp,
// weights/uncertainty.hpp) and the certified W1 uncertainty-weight fit (weights/w1_fit.hpp).
// Fields as `kestrel weights perf` ("weight") and the `kestrel weights fit` report.
#include <optional>

#include "bindings.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "kestrel/weights/performance_weight.hpp"
#include "kestrel/weights/uncertainty.hpp"
#include "kestrel/weights/w1_fit.hpp"

namespace kestrel::python {

namespace {

weights::W1Optimizer optimizer_from_string(const std::string& name) {
  if (name == "ipopt") return weights::W1Optimizer::kIpopt;
  if (name == "nlopt") return weights::W1Optimizer::kNlopt;
  if (name == "both") return weights::W1Optimizer::kBoth;
  throw_invalid("optimizer", "expected ipopt, nlopt or both, got \"" + name + "\"");
}

weights::UncertaintyForm form_from_string(const std::string& name) {
  if (name == "additive") return weights::UncertaintyForm::kAdditive;
  if (name == "input") return weights::UncertaintyForm::kInputMultiplicative;
  if (name == "output") return weights::UncertaintyForm::kOutputMultiplicative;
  throw_invalid("form", "expected additive, input or output, got \"" + name + "\"");
}

std::string to_string(weights::UncertaintyStatus status) {
  switch (status) {
    case weights::UncertaintyStatus::kOk:
      return "ok";
    case weights::UncertaintyStatus::kNominalSingular:
      return "nominal_singular";
    case weights::UncertaintyStatus::kUnboundedRandomError:
      return "unbounded_random_error";
  }
  return "unknown";
}

// Measurements on one grid (interpolated onto the common one as `kestrel weights fit` does),
// then the radius about the nominal: a model or, with nominal None, the minimax centre.
weights::UncertaintyRadius radius_of(const std::vector<lti::FrequencyResponse>& measurements,
                                     const std::optional<lti::StateSpace>& nominal,
                                     const std::string& form) {
  weights::UncertaintyOptions options;
  options.form = form_from_string(form);
  const weights::MeasurementSet set = weights::combine_measurements(measurements);
  if (nominal) return weights::uncertainty_radius(set.measurements, *nominal, options);
  return weights::uncertainty_radius(
      set.measurements,
      weights::measurement_centre(set.measurements, weights::CloudCentre::kMinimax), options);
}

}  // namespace

void bind_weights(py::module_& m) {
  using namespace pybind11::literals;
  using weights::PerformanceWeight;
  using weights::W1FitResult;
  using weights::W1OrderRow;
  using weights::WeightCertificate;

  py::class_<PerformanceWeight>(m, "PerformanceWeight", "A W2 weight: model and its gains.")
      .def_readonly("model", &PerformanceWeight::model)
      .def_readonly("dc_gain", &PerformanceWeight::dc_gain)
      .def_readonly("hf_gain", &PerformanceWeight::hf_gain)
      .def_readonly("crossover_frequency", &PerformanceWeight::crossover_frequency, "rad/s")
      .def_readonly("crossover_magnitude", &PerformanceWeight::crossover_magnitude)
      .def_readonly("corner_frequency", &PerformanceWeight::corner_frequency, "rad/s")
      .def_readonly("order", &PerformanceWeight::order)
      .def("magnitude", &weights::performance_weight_magnitude, "w"_a,
           "|W(jw)| from the closed form (independent of the model)")
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "PerformanceWeight",
                           {"dc_gain", "hf_gain", "crossover_frequency", "crossover_magnitude",
                            "corner_frequency", "order"});
      });
  m.def("makeweight", &weights::makeweight, "dc"_a, "crossover"_a, "magnitude"_a, "hf"_a,
        "order"_a = 1,
        "MATLAB's makeweight(dc, [crossover, magnitude], hf, order): Butterworth pattern, "
        "stable and minimum phase; crossover in rad/s.");
  m.def("performance_weight", &weights::first_order_performance_weight, "ms"_a, "wb"_a, "a"_a,
        "W2(s) = (s/Ms + wb) / (s + wb A): Ms > 1, wb > 0 rad/s, 0 < A < 1.");

  m.def(
      "read_frf", [](const std::string& path) { return weights::read_frf_file(path); }, "path"_a,
      "Measured FRFs of a file (CSV/TSV with instrument or MATLAB headers, UFF 58, .mat frd), "
      "as FrequencyResponse objects.");
  using weights::UncertaintyRadius;
  py::class_<UncertaintyRadius>(m, "UncertaintyRadius",
                                "r(w_k) = max over the measurements of the deviation from the "
                                "nominal (additive, or input / output multiplicative).")
      .def_readonly("frequencies", &UncertaintyRadius::frequencies, "rad/s")
      .def_readonly("radius", &UncertaintyRadius::radius)
      .def_readonly("attained_by", &UncertaintyRadius::attained_by)
      .def_readonly("random_error", &UncertaintyRadius::random_error)
      .def_property_readonly("status",
                             [](const UncertaintyRadius& r) { return to_string(r.status); })
      .def_readonly("message", &UncertaintyRadius::message)
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "UncertaintyRadius", {"status", "frequencies", "radius"});
      });
  m.def("uncertainty_radius", &radius_of, "measurements"_a, "nominal"_a = py::none(),
        "form"_a = "additive",
        "Radius of the measurements about a nominal model (None: the minimax centre of the "
        "cloud), the input of fit_w1.");

  py::class_<W1OrderRow>(m, "W1OrderRow", "One order of the W1 fit, certified.")
      .def_readonly("order", &W1OrderRow::order)
      .def_readonly("min_margin_db", &W1OrderRow::min_margin_db)
      .def_readonly("max_excess_db", &W1OrderRow::max_excess_db)
      .def_readonly("max_envelope_excess_db", &W1OrderRow::max_envelope_excess_db)
      .def_readonly("area_db_decade", &W1OrderRow::area_db_decade)
      .def_readonly("seconds", &W1OrderRow::seconds)
      .def_readonly("certified", &W1OrderRow::certified)
      .def_readonly("start_status", &W1OrderRow::start_status)
      .def_readonly("polish_status", &W1OrderRow::polish_status)
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "W1OrderRow", {"order", "max_excess_db", "certified"});
      });
  py::class_<W1FitResult>(m, "W1FitResult",
                          "The W1 weight and its certificate: |W1(jw)| >= the step envelope of "
                          "the radius on the whole band (fields as the weights fit report).")
      .def_readonly("weight", &W1FitResult::weight)
      .def_property_readonly("status",
                             [](const W1FitResult& r) { return std::string(to_string(r.status)); })
      .def_readonly("message", &W1FitResult::message)
      .def_readonly("order", &W1FitResult::order)
      .def_readonly("min_margin_db", &W1FitResult::min_margin_db)
      .def_readonly("max_excess_db", &W1FitResult::max_excess_db)
      .def_readonly("max_excess_frequency", &W1FitResult::max_excess_frequency)
      .def_readonly("excess_lower_bound_db", &W1FitResult::excess_lower_bound_db)
      .def_readonly("max_envelope_excess_db", &W1FitResult::max_envelope_excess_db)
      .def_readonly("mean_excess_db", &W1FitResult::mean_excess_db)
      .def_readonly("area_db_decade", &W1FitResult::area_db_decade)
      .def_readonly("certified", &W1FitResult::certified)
      .def_readonly("tightest_frequency", &W1FitResult::tightest_frequency)
      .def_property_readonly(
          "optimizer", [](const W1FitResult& r) { return std::string(to_string(r.optimizer)); })
      .def_readonly("seconds", &W1FitResult::seconds)
      .def_readonly("gain_raise_db", &W1FitResult::gain_raise_db)
      .def_readonly("orders", &W1FitResult::orders)
      .def_readonly("poles", &W1FitResult::poles)
      .def_readonly("zeros", &W1FitResult::zeros)
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "W1FitResult",
                           {"status", "order", "certified", "max_excess_db", "min_margin_db"});
      });
  m.def(
      "fit_w1",
      [](const py::object& w, const py::object& radius, int order, int max_order,
         int relative_degree, double target_db, const std::string& optimizer, bool scaled_start) {
        weights::W1FitOptions options;
        options.order = order;
        options.max_order = max_order;
        options.relative_degree = relative_degree;
        options.target_excess_db = target_db;
        options.optimizer = optimizer_from_string(optimizer);
        options.scaled_start = scaled_start;
        const Vector frequencies = to_vector(w, "w"), r = to_vector(radius, "radius");
        py::gil_scoped_release release;
        return weights::fit_uncertainty_weight(frequencies, r, options);
      },
      "w"_a, "radius"_a, py::kw_only(), "order"_a = -1, "max_order"_a = 6, "relative_degree"_a = 0,
      "target_db"_a = 6.0, "optimizer"_a = "both", "scaled_start"_a = false,
      "Certified W1 over an uncertainty radius r(w) (w rad/s increasing, r > 0): order -1 picks "
      "the lowest order whose max excess is below target_db.");

  py::class_<WeightCertificate>(m, "WeightCertificate",
                                "|W(jw)| >= max(r_k, r_k+1) on every [w_k, w_k+1], proven.")
      .def_readonly("certified", &WeightCertificate::certified)
      .def_readonly("min_margin_db", &WeightCertificate::min_margin_db)
      .def_readonly("tightest_frequency", &WeightCertificate::tightest_frequency)
      .def_readonly("max_excess_db", &WeightCertificate::max_excess_db)
      .def_readonly("max_excess_frequency", &WeightCertificate::max_excess_frequency)
      .def_readonly("mean_excess_db", &WeightCertificate::mean_excess_db)
      .def_readonly("area_db_decade", &WeightCertificate::area_db_decade)
      .def_readonly("excess_lower_bound_db", &WeightCertificate::excess_lower_bound_db)
      .def_readonly("max_envelope_excess_db", &WeightCertificate::max_envelope_excess_db)
      .def_readonly("failed_intervals", &WeightCertificate::failed_intervals)
      .def_readonly("failed_frequency", &WeightCertificate::failed_frequency)
      .def_readonly("message", &WeightCertificate::message)
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "WeightCertificate",
                           {"certified", "min_margin_db", "max_excess_db", "failed_intervals"});
      });
  m.def(
      "certify_weight",
      [](const lti::StateSpace& W, const py::object& w, const py::object& radius) {
        return weights::certify_weight(W, to_vector(w, "w"), to_vector(radius, "radius"));
      },
      "W"_a, "w"_a, "radius"_a,
      "Certifies any continuous SISO weight against the step envelope of radius on w.");
}

}  // namespace kestrel::python
