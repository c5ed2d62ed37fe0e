// Models: StateSpace, Kestrel model files (JSON, COMPleib, .mat), tf2ss, c2d, freqresp.
#include <complex>
#include <optional>

#include "bindings.hpp"
#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/discretization.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/transfer_function.hpp"

namespace kestrel::python {

namespace {

using lti::StateSpace;

// python-control's ss(A, B, C, D, dt); D = 0 (a scalar) stands for the p x m zero matrix.
StateSpace make_state_space(const py::object& A, const py::object& B, const py::object& C,
                            const py::object& D, double dt, std::vector<std::string> inputs,
                            std::vector<std::string> outputs) {
  Matrix a = to_matrix(A, "A"), b = to_matrix(B, "B"), c = to_matrix(C, "C"), d = to_matrix(D, "D");
  if (py::array(py::module_::import("numpy").attr("asarray")(D)).ndim() == 0 && d(0, 0) == 0.0)
    d = Matrix::Zero(c.rows(), b.cols());
  return StateSpace(std::move(a), std::move(b), std::move(c), std::move(d), dt, std::move(inputs),
                    std::move(outputs));
}

// The generalized-plant partition: both or neither.
std::optional<io::PlantPartition> partition(std::optional<Index> ncon, std::optional<Index> nmeas) {
  if (!ncon && !nmeas) return std::nullopt;
  if (!ncon) throw_invalid("ncon", "missing (required when nmeas is given)");
  if (!nmeas) throw_invalid("nmeas", "missing (required when ncon is given)");
  if (*ncon < 0) throw_invalid("ncon", "expected >= 0, got " + std::to_string(*ncon));
  if (*nmeas < 0) throw_invalid("nmeas", "expected >= 0, got " + std::to_string(*nmeas));
  return io::PlantPartition{*ncon, *nmeas};
}

// The model JSON, checked by the reader itself so that nothing is written that would not read.
nlohmann::json checked_model_json(const StateSpace& sys, std::optional<Index> ncon,
                                  std::optional<Index> nmeas) {
  const nlohmann::json document = io::model_to_json(sys, partition(ncon, nmeas));
  io::model_from_json(document);
  return document;
}

py::array_t<Complex> response_array(const lti::FrequencyResponse& response) {
  const Index p = response.num_outputs(), m = response.num_inputs(),
              nw = response.num_frequencies();
  py::array_t<Complex> out({p, m, nw});
  auto view = out.mutable_unchecked<3>();
  for (Index k = 0; k < nw; ++k)
    for (Index i = 0; i < p; ++i)
      for (Index j = 0; j < m; ++j) view(i, j, k) = response.at(k)(i, j);
  return out;
}

// FRF data from NumPy: response[i, j, k] = H_ij(w_k), or a 1-D array of nw for SISO.
lti::FrequencyResponse make_frequency_response(const py::object& frequencies,
                                               const py::object& response) {
  const Vector w = to_vector(frequencies, "frequencies");
  py::array data;
  try {
    data = py::array_t<Complex, py::array::c_style | py::array::forcecast>::ensure(
        py::module_::import("numpy").attr("asarray")(response, "complex128"));
  } catch (const py::error_already_set& e) {
    throw_invalid("response", std::string("expected complex numbers (") + e.what() + ")");
  }
  if (!data || (data.ndim() != 1 && data.ndim() != 3))
    throw_invalid("response", "expected a complex array p x m x nw (or nw), got " +
                                  (data ? std::to_string(data.ndim()) + " dimensions"
                                        : std::string("no numeric array")));
  const Index p = data.ndim() == 3 ? data.shape(0) : 1, m = data.ndim() == 3 ? data.shape(1) : 1;
  const Index nw = data.shape(data.ndim() - 1);
  if (nw != w.size())
    throw_invalid("response", "expected " + std::to_string(w.size()) +
                                  " frequencies in the last dimension, got " + std::to_string(nw));
  const auto* values = static_cast<const Complex*>(data.data());
  std::vector<ComplexMatrix> samples(static_cast<std::size_t>(nw), ComplexMatrix(p, m));
  for (Index i = 0; i < p; ++i)
    for (Index j = 0; j < m; ++j)
      for (Index k = 0; k < nw; ++k)
        samples[static_cast<std::size_t>(k)](i, j) = values[(i * m + j) * nw + k];
  return lti::FrequencyResponse(w, std::move(samples));
}

}  // namespace

void bind_models(py::module_& m) {
  using namespace pybind11::literals;

  py::class_<StateSpace>(m, "StateSpace",
                         "x' = A x + B u, y = C x + D u (dt = 0), or x[k+1] = A x[k] + B u[k] "
                         "(dt > 0 seconds per sample). Fields as the model JSON: A, B, C, D, Ts, "
                         "n, m, p, inputs, outputs.")
      .def(py::init(&make_state_space), "A"_a, "B"_a, "C"_a, "D"_a, "dt"_a = 0.0,
           "inputs"_a = std::vector<std::string>{}, "outputs"_a = std::vector<std::string>{},
           "Validates sizes, finiteness and dt >= 0 (ValueError naming the matrix).")
      .def_static(
          "gain",
          [](const py::object& D, double dt) { return StateSpace::gain(to_matrix(D, "D"), dt); },
          "D"_a, "dt"_a = 0.0, "The static gain y = D u.")
      .def_property_readonly("A", &StateSpace::A)
      .def_property_readonly("B", &StateSpace::B)
      .def_property_readonly("C", &StateSpace::C)
      .def_property_readonly("D", &StateSpace::D)
      .def_property_readonly("Ts", &StateSpace::sample_time, "seconds per sample; 0: continuous")
      .def_property_readonly("dt", &StateSpace::sample_time, "python-control's name of Ts")
      .def_property_readonly("n", &StateSpace::num_states)
      .def_property_readonly("m", &StateSpace::num_inputs)
      .def_property_readonly("p", &StateSpace::num_outputs)
      .def_property_readonly("nstates", &StateSpace::num_states)
      .def_property_readonly("ninputs", &StateSpace::num_inputs)
      .def_property_readonly("noutputs", &StateSpace::num_outputs)
      .def_property_readonly("inputs", &StateSpace::input_names)
      .def_property_readonly("outputs", &StateSpace::output_names)
      .def("isdtime", &StateSpace::is_discrete)
      .def("poles", [](const StateSpace& sys) { return ComplexVector(lti::poles(sys)); })
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "StateSpace", {"n", "m", "p", "Ts", "inputs", "outputs"});
      });

  py::class_<io::ModelFile>(m, "ModelFile", "A model file as read: the model and its partition.")
      .def_readonly("model", &io::ModelFile::model)
      .def_property_readonly("ncon",
                             [](const io::ModelFile& f) -> std::optional<Index> {
                               if (!f.partition) return std::nullopt;
                               return f.partition->ncon;
                             })
      .def_property_readonly("nmeas",
                             [](const io::ModelFile& f) -> std::optional<Index> {
                               if (!f.partition) return std::nullopt;
                               return f.partition->nmeas;
                             })
      .def_readonly("format", &io::ModelFile::format, "\"kestrel\", \"compleib\" or \"mat\"")
      .def_readonly("name", &io::ModelFile::name)
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "ModelFile", {"model", "ncon", "nmeas", "format", "name"});
      });

  m.def(
      "read_model", [](const std::string& path) { return io::read_model(path); }, "path"_a,
      "Reads a Kestrel model JSON, a COMPleib plant or a MATLAB .mat model (by extension).");
  m.def(
      "write_model",
      [](const std::string& path, const StateSpace& sys, std::optional<Index> ncon,
         std::optional<Index> nmeas) {
        checked_model_json(sys, ncon, nmeas);  // the reader's checks, before anything is written
        io::write_model(path, sys, partition(ncon, nmeas));
      },
      "path"_a, "sys"_a, "ncon"_a = py::none(), "nmeas"_a = py::none(),
      "Writes the Kestrel model JSON atomically (ncon/nmeas: a generalized plant).");
  m.def(
      "model_json",
      [](const StateSpace& sys, std::optional<Index> ncon, std::optional<Index> nmeas) {
        return checked_model_json(sys, ncon, nmeas).dump(1);
      },
      "sys"_a, "ncon"_a = py::none(), "nmeas"_a = py::none(), "The model JSON text.");
  m.def(
      "model_from_json",
      [](const std::string& text) { return io::model_from_json(io::parse_json(text)); }, "text"_a,
      "Parses model JSON text (Kestrel or COMPleib) into a ModelFile.");

  m.def(
      "tf2ss",
      [](const py::object& num, const py::object& den, double dt) {
        return lti::transfer_function(to_vector(num, "num"), to_vector(den, "den"), dt);
      },
      "num"_a, "den"_a, "dt"_a = 0.0,
      "SISO (b0 s^n + ... + bn) / (a0 s^n + ... + an), descending powers, as a StateSpace.");
  m.def(
      "c2d",
      [](const StateSpace& sys, double Ts, const std::string& method) {
        if (method != "zoh" && method != "foh" && method != "tustin")
          throw_invalid("method", "expected zoh, foh or tustin, got \"" + method + "\"");
        const auto kind = method == "zoh"   ? lti::DiscretizationMethod::kZoh
                          : method == "foh" ? lti::DiscretizationMethod::kFoh
                                            : lti::DiscretizationMethod::kTustin;
        return lti::c2d(sys, Ts, kind);
      },
      "sys"_a, "Ts"_a, "method"_a = "zoh", "Discretizes a continuous model (zoh, foh, tustin).");

  py::class_<lti::FrequencyResponse>(m, "FrequencyResponse",
                                     "H(jw) (or H(e^{jw Ts})): response[i, j, k] = H_ij(w_k) as "
                                     "python-control's fresp; near_pole and rcond per frequency.")
      .def(py::init(&make_frequency_response), "frequencies"_a, "response"_a,
           "Data (a measured FRF): frequencies rad/s increasing, response complex p x m x nw "
           "(or nw for SISO).")
      .def_property_readonly("frequencies", &lti::FrequencyResponse::frequencies, "rad/s")
      .def_property_readonly("omega", &lti::FrequencyResponse::frequencies, "the same, rad/s")
      .def_property_readonly("response", &response_array, "complex, p x m x nw")
      .def_property_readonly("near_pole",
                             [](const lti::FrequencyResponse& r) {
                               return std::vector<bool>(r.near_pole().begin(), r.near_pole().end());
                             })
      .def_property_readonly("rcond", &lti::FrequencyResponse::rcond,
                             "rcond(s I - H) per frequency (H: balanced Hessenberg form of A)")
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "FrequencyResponse", {"frequencies", "response"});
      });

  m.def(
      "freqresp",
      [](const StateSpace& sys, const py::object& w) {
        return lti::frequency_response(sys, to_vector(w, "w"));
      },
      "sys"_a, "w"_a,
      "C (sI - A)^-1 B + D at s = jw (discrete: e^{jw Ts}); w in rad/s, >= 0, increasing.");
}

}  // namespace kestrel::python
