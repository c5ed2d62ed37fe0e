// care / dare: dense algebraic Riccati equations with their certificates (solvers/riccati.hpp).
// The result's fields are those of `kestrel care` JSON (docs/formats.md).
#include "kestrel/solvers/riccati.hpp"

#include "bindings.hpp"

namespace kestrel::python {

namespace {

using solvers::RiccatiResult;

// Optional matrices: None is empty (S = 0, E = I, no G form); R = None is the identity, as
// python-control's care(A, B, Q) has it.
Matrix optional_matrix(const py::object& value, std::string_view name) {
  return value.is_none() ? Matrix() : to_matrix(value, name);
}

RiccatiResult solve(bool discrete, const py::object& A, const py::object& B, const py::object& Q,
                    const py::object& R, const py::object& S, const py::object& E,
                    const py::object& G, const std::string& method, bool refine) {
  solvers::RiccatiProblem problem;
  problem.A = to_matrix(A, "A");
  problem.B = optional_matrix(B, "B");
  problem.Q = to_matrix(Q, "Q");
  problem.R = optional_matrix(R, "R");
  problem.S = optional_matrix(S, "S");
  problem.E = optional_matrix(E, "E");
  problem.G = optional_matrix(G, "G");
  if (B.is_none() && G.is_none()) throw_invalid("B", "missing (give B, or G for the G form)");
  if (R.is_none() && G.is_none()) problem.R = Matrix::Identity(problem.B.cols(), problem.B.cols());
  solvers::RiccatiOptions options;
  options.method = solvers::riccati_method_from_string(method);
  options.refine = refine;
  RiccatiResult result;
  {
    py::gil_scoped_release release;
    result =
        discrete ? solvers::solve_dare(problem, options) : solvers::solve_care(problem, options);
  }
  // As the CLI: invalid input is an error (one message naming the argument); a numerical
  // outcome is the status of the result.
  if (result.status == solvers::Status::invalid_input) throw InvalidInput(result.message);
  return result;
}

}  // namespace

void bind_riccati(py::module_& m) {
  using namespace pybind11::literals;
  py::class_<RiccatiResult>(m, "RiccatiResult",
                            "Stabilizing solution X, gain K and the certificate (fields as the "
                            "care / dare JSON; status \"ok\" or the numerical outcome).")
      .def_property_readonly(
          "status",
          [](const RiccatiResult& r) { return std::string(solvers::to_string(r.status)); })
      .def_readonly("message", &RiccatiResult::message)
      .def_readonly("X", &RiccatiResult::X)
      .def_readonly("K", &RiccatiResult::K)
      .def_readonly("relative_residual", &RiccatiResult::relative_residual)
      .def_readonly("componentwise_residual", &RiccatiResult::componentwise_residual)
      .def_readonly("rcond", &RiccatiResult::rcond)
      .def_readonly("forward_error_bound", &RiccatiResult::forward_error_bound)
      .def_readonly("gain_error_bound", &RiccatiResult::gain_error_bound)
      .def_readonly("balanced", &RiccatiResult::balanced)
      .def_readonly("closed_loop_margin", &RiccatiResult::closed_loop_margin)
      .def_readonly("symmetry_defect", &RiccatiResult::symmetry_defect)
      .def_readonly("method", &RiccatiResult::method)
      .def_readonly("iterations", &RiccatiResult::iterations)
      .def_readonly("seconds", &RiccatiResult::seconds)
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "RiccatiResult",
                           {"status", "X", "relative_residual", "rcond", "forward_error_bound",
                            "closed_loop_margin", "method"});
      });

  const char* care_doc =
      "0 = Q + A'XE + E'XA - (E'XB + S) R^-1 (B'XE + S'), stabilizing X, K = R^-1 (B'XE + S') "
      "(u = -K x). R = None: identity; S, E = None: 0, I; G given (B = None): the G form "
      "Q + A'XE + E'XA - E'XGXE = 0. method: auto, schur, gschur, newton, sign, sda.";
  const char* dare_doc =
      "A'XA - E'XE - (A'XB + S)(R + B'XB)^-1 (B'XA + S') + Q = 0, stabilizing X, "
      "K = (R + B'XB)^-1 (B'XA + S') (u = -K x). R = None: identity.";
  m.def(
      "care",
      [](const py::object& A, const py::object& B, const py::object& Q, const py::object& R,
         const py::object& S, const py::object& E, const py::object& G, const std::string& method,
         bool refine) { return solve(false, A, B, Q, R, S, E, G, method, refine); },
      "A"_a, "B"_a, "Q"_a, "R"_a = py::none(), "S"_a = py::none(), "E"_a = py::none(),
      py::kw_only(), "G"_a = py::none(), "method"_a = "auto", "refine"_a = false, care_doc);
  m.def(
      "dare",
      [](const py::object& A, const py::object& B, const py::object& Q, const py::object& R,
         const py::object& S, const py::object& E, const std::string& method,
         bool refine) { return solve(true, A, B, Q, R, S, E, py::none(), method, refine); },
      "A"_a, "B"_a, "Q"_a, "R"_a = py::none(), "S"_a = py::none(), "E"_a = py::none(),
      py::kw_only(), "method"_a = "auto", "refine"_a = false, dare_doc);
}

}  // namespace kestrel::python
