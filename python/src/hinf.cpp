// hinfnorm (lti/hinf_norm.hpp), augw (lti/mixed_sensitivity.hpp) and hinfsyn
// (lti/hinf_synthesis.hpp, DGKF output feedback) with python-control's conventions:
// K, CL, gamma = hinfsyn(P, nmeas, ncon), u = K y. Fields as `kestrel hinfnorm` / `kestrel
// hinfsyn` JSON; a JSON null (not computed) is NaN here.
#include <limits>
#include <optional>

#include "bindings.hpp"
#include "kestrel/lti/hinf_norm.hpp"
#include "kestrel/lti/hinf_synthesis.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/mixed_sensitivity.hpp"

namespace kestrel::python {

namespace {

using lti::StateSpace;

// The hinfsyn JSON document as a class. Iterates as (K, CL, gamma) like python-control.
struct SynthesisResult {
  std::string status, message, mode = "output_feedback";
  double gamma_opt = lti::kNotComputed, gamma = lti::kNotComputed;
  std::optional<StateSpace> controller;   // None unless status is "ok" (u = K y)
  std::optional<StateSpace> closed_loop;  // F_l(P, K): w -> z, None with the controller
  double closed_loop_hinf = lti::kNotComputed, closed_loop_max_real_pole = lti::kNotComputed;
  double regularization = 0.0;
  std::vector<lti::AssumptionCheck> assumptions;
  std::vector<lti::GammaTest> log;
};

// "auto" (-1), an eps > 0, or None (0), as `kestrel hinfsyn --regularize`.
double regularization(const py::object& value) {
  if (value.is_none()) return 0.0;
  if (py::isinstance<py::str>(value)) {
    const std::string text = py::str(value);
    if (text == "auto") return -1.0;
    throw_invalid("regularize", "expected \"auto\", an eps > 0 or None, got \"" + text + "\"");
  }
  const double eps = value.cast<double>();
  if (!(eps > 0.0) || !std::isfinite(eps))
    throw_invalid("regularize", "expected \"auto\", an eps > 0 or None, got " + format_double(eps));
  return eps;
}

SynthesisResult hinfsyn(const StateSpace& P, Index nmeas, Index ncon, double rel_tol,
                        double suboptimal, double gamma_max, const py::object& regularize) {
  lti::HinfSynthesisOptions options;
  options.relative_tolerance = rel_tol;
  options.suboptimality = suboptimal;
  options.gamma_max = gamma_max;
  options.regularization = regularization(regularize);
  lti::OutputFeedbackResult r;
  {
    py::gil_scoped_release release;
    r = lti::hinf_output_feedback(P, nmeas, ncon, options);
  }
  if (r.status == lti::HinfSynthesisStatus::invalid_input) throw InvalidInput(r.message);
  SynthesisResult out;
  out.status = lti::to_string(r.status);
  out.message = r.message;
  out.gamma_opt = r.gamma_opt;
  out.gamma = r.gamma;
  if (r.ok()) {
    out.controller = r.controller;
    out.closed_loop = lti::lft_lower(P, r.controller, nmeas, ncon);
  }
  out.closed_loop_hinf = r.closed_loop_hinf;
  out.closed_loop_max_real_pole = r.closed_loop_max_real_pole;
  out.regularization = r.regularization;
  out.assumptions = r.assumptions;
  out.log = r.log;
  return out;
}

}  // namespace

void bind_hinf(py::module_& m) {
  using namespace pybind11::literals;

  py::class_<lti::HinfNormIteration>(m, "HinfNormIteration", "One level of the iteration.")
      .def_readonly("gamma", &lti::HinfNormIteration::gamma)
      .def_readonly("lower_bound", &lti::HinfNormIteration::lower_bound)
      .def_readonly("axis_frequencies", &lti::HinfNormIteration::frequencies, "rad/s")
      .def_readonly("used_qz", &lti::HinfNormIteration::used_qz)
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "HinfNormIteration",
                           {"gamma", "lower_bound", "axis_frequencies", "used_qz"});
      });
  py::class_<lti::HinfNormResult>(m, "HinfNormResult",
                                  "lower_bound <= ||G||_inf <= upper_bound, certified (status "
                                  "ok); norm = inf for an unstable system.")
      .def_property_readonly("status",
                             [](const lti::HinfNormResult& r) { return lti::to_string(r.status); })
      .def_readonly("message", &lti::HinfNormResult::message)
      .def_readonly("norm", &lti::HinfNormResult::norm)
      .def_readonly("peak_frequency", &lti::HinfNormResult::peak_frequency, "rad/s")
      .def_readonly("lower_bound", &lti::HinfNormResult::lower_bound)
      .def_readonly("upper_bound", &lti::HinfNormResult::upper_bound)
      .def_readonly("iterations", &lti::HinfNormResult::iterations)
      .def_readonly("log", &lti::HinfNormResult::log)
      .def("__repr__", [](py::handle self) {
        return repr_fields(
            self, "HinfNormResult",
            {"status", "norm", "peak_frequency", "lower_bound", "upper_bound", "iterations"});
      });
  m.def(
      "hinfnorm",
      [](const StateSpace& sys, double rel_tol, bool allow_unstable) {
        lti::HinfNormOptions options;
        options.relative_tolerance = rel_tol;
        options.allow_unstable = allow_unstable;
        py::gil_scoped_release release;
        return lti::hinf_norm(sys, options);
      },
      "sys"_a, "rel_tol"_a = 1e-10, "allow_unstable"_a = false,
      "H-inf norm (L-inf with allow_unstable) by the Bruinsma-Steinbuch iteration, with "
      "certified bounds and the peak frequency.");

  m.def(
      "augw",
      [](const StateSpace& G, const std::optional<StateSpace>& w1,
         const std::optional<StateSpace>& w2, const std::optional<StateSpace>& w3) {
        if (!w1) throw_invalid("w1", "missing (Kestrel's augw needs the W1 S channel)");
        const lti::AugmentedPlant plant = lti::augw(G, *w1, w2, w3);
        return plant.plant;
      },
      "G"_a, "w1"_a = py::none(), "w2"_a = py::none(), "w3"_a = py::none(),
      "Mixed-sensitivity plant [W1 S; W2 K S; W3 T] as python-control's augw: inputs [w; u], "
      "outputs [z1; z2; z3; e], e = w - G u; hinfsyn(P, nmeas=p, ncon=m).");

  py::class_<lti::AssumptionCheck>(m, "AssumptionCheck")
      .def_readonly("name", &lti::AssumptionCheck::name)
      .def_readonly("holds", &lti::AssumptionCheck::holds)
      .def_readonly("detail", &lti::AssumptionCheck::detail)
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "AssumptionCheck", {"name", "holds", "detail"});
      });
  py::class_<lti::GammaTest>(m, "GammaTest", "One gamma of the iteration and the test deciding it.")
      .def_readonly("gamma", &lti::GammaTest::gamma)
      .def_readonly("feasible", &lti::GammaTest::feasible)
      .def_readonly("failed_test", &lti::GammaTest::failed_test)
      .def_readonly("detail", &lti::GammaTest::detail)
      .def_readonly("x_min_eigenvalue", &lti::GammaTest::x_min_eigenvalue)
      .def_readonly("y_min_eigenvalue", &lti::GammaTest::y_min_eigenvalue)
      .def_readonly("spectral_radius", &lti::GammaTest::spectral_radius)
      .def_readonly("x_residual", &lti::GammaTest::x_residual)
      .def_readonly("y_residual", &lti::GammaTest::y_residual)
      .def_readonly("closed_loop_margin", &lti::GammaTest::closed_loop_margin)
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "GammaTest", {"gamma", "feasible", "failed_test"});
      });
  py::class_<SynthesisResult>(m, "HinfsynResult",
                              "The hinfsyn JSON fields, plus closed_loop; unpacks as "
                              "K, CL, gamma = hinfsyn(P, nmeas, ncon).")
      .def_readonly("status", &SynthesisResult::status)
      .def_readonly("message", &SynthesisResult::message)
      .def_readonly("mode", &SynthesisResult::mode)
      .def_readonly("gamma_opt", &SynthesisResult::gamma_opt)
      .def_readonly("gamma", &SynthesisResult::gamma)
      .def_readonly("controller", &SynthesisResult::controller)
      .def_readonly("closed_loop", &SynthesisResult::closed_loop)
      .def_readonly("closed_loop_hinf", &SynthesisResult::closed_loop_hinf)
      .def_readonly("closed_loop_max_real_pole", &SynthesisResult::closed_loop_max_real_pole)
      .def_readonly("regularization", &SynthesisResult::regularization)
      .def_readonly("assumptions", &SynthesisResult::assumptions)
      .def_readonly("log", &SynthesisResult::log)
      .def("__iter__",
           [](py::handle self) {
             return py::iter(py::make_tuple(self.attr("controller"), self.attr("closed_loop"),
                                            self.attr("gamma")));
           })
      .def("__len__", [](const SynthesisResult&) { return 3; })
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "HinfsynResult",
                           {"status", "gamma_opt", "gamma", "closed_loop_hinf", "message"});
      });
  m.def("hinfsyn", &hinfsyn, "P"_a, "nmeas"_a, "ncon"_a, py::kw_only(), "rel_tol"_a = 1e-6,
        "suboptimal"_a = 0.0, "gamma_max"_a = 0.0, "regularize"_a = py::none(),
        "H-inf output feedback (DGKF) by gamma iteration. P: inputs [w; u] (the last ncon are "
        "u), outputs [z; y] (the last nmeas are y). The controller is verified independently "
        "(closed loop stable, ||T_zw|| <= gamma (1 + tol)); status \"ok\" or why not.");
}

}  // namespace kestrel::python
