// The kestrel Python module (docs/python.md): NumPy arrays in and out, results as classes with
// the field names of the CLI's JSON, InvalidInput as ValueError with the same message.
#include "bindings.hpp"

namespace kestrel::python {

namespace {

// The NumPy array of value as float64, or InvalidInput naming the argument.
py::array real_array(py::handle value, std::string_view name) {
  const py::module_ numpy = py::module_::import("numpy");
  py::object array;
  try {
    array = numpy.attr("asarray")(value);
  } catch (const py::error_already_set& e) {
    throw_invalid(name, std::string("expected an array of real numbers (") + e.what() + ")");
  }
  const std::string kind = py::str(array.attr("dtype").attr("kind"));
  if (kind == "c") throw_invalid(name, "expected real numbers, got a complex array");
  if (kind != "b" && kind != "i" && kind != "u" && kind != "f")
    throw_invalid(name, "expected an array of real numbers, got dtype " +
                            std::string(py::str(array.attr("dtype"))));
  return py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(array);
}

}  // namespace

Matrix to_matrix(py::handle value, std::string_view name) {
  const py::array array = real_array(value, name);
  if (array.ndim() > 2)
    throw_invalid(name,
                  "expected a 2-D array, got " + std::to_string(array.ndim()) + " dimensions");
  // [] (size 0, one dimension) is the empty matrix, 0 x 0.
  const bool empty_list = array.ndim() == 1 && array.shape(0) == 0;
  const Index rows = array.ndim() == 2 ? array.shape(0) : empty_list ? 0 : 1;
  const Index cols = array.ndim() == 0 ? 1 : array.shape(array.ndim() - 1);
  const auto* data = static_cast<const double*>(array.data());
  Matrix M(rows, cols);
  for (Index i = 0; i < rows; ++i)
    for (Index j = 0; j < cols; ++j) M(i, j) = data[i * cols + j];  // C order
  return M;
}

Vector to_vector(py::handle value, std::string_view name) {
  const py::array array = real_array(value, name);
  if (array.ndim() > 1)
    throw_invalid(name,
                  "expected a 1-D array, got " + std::to_string(array.ndim()) + " dimensions");
  const Index size = array.ndim() == 0 ? 1 : array.shape(0);
  const auto* data = static_cast<const double*>(array.data());
  return Eigen::Map<const Vector>(data, size);
}

std::string repr_fields(py::handle self, std::string_view class_name,
                        std::initializer_list<const char*> fields) {
  std::string text = std::string(class_name) + "(";
  bool first = true;
  for (const char* field : fields) {
    const py::object value = self.attr(field);
    std::string shown;
    if (py::isinstance<py::array>(value)) {
      shown = "<array " + py::str(value.attr("shape")).cast<std::string>() + ">";
    } else {
      shown = py::repr(value);
    }
    text += (first ? "" : ", ") + std::string(field) + "=" + shown;
    first = false;
  }
  return text + ")";
}

}  // namespace kestrel::python

PYBIND11_MODULE(kestrel, m) {
  namespace py = pybind11;
  m.doc() =
      "Kestrel robust-control toolbox: state-space models, frequency response, Riccati "
      "equations with certificates, H-inf norm and synthesis, weights and code generation "
      "(docs/python.md). Conventions as python-control: hinfsyn(P, nmeas, ncon), u = K y.";
  m.attr("__version__") = KESTREL_VERSION;
  // Kestrel's boundary errors: ValueError with the C++ message (field, expected, got).
  py::register_exception_translator([](std::exception_ptr pointer) {
    try {
      if (pointer) std::rethrow_exception(pointer);
    } catch (const kestrel::InvalidInput& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  kestrel::python::bind_models(m);
  kestrel::python::bind_riccati(m);
  kestrel::python::bind_hinf(m);
  kestrel::python::bind_weights(m);
  kestrel::python::bind_codegen(m);
}
