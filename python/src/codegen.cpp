// codegen: the C++ source of a discrete state-space controller (codegen/state_space_module.hpp),
// as `kestrel codegen --model` writes it.
#include <filesystem>

#include "bindings.hpp"
#include "kestrel/codegen/state_space_module.hpp"
#include "kestrel/io/atomic_file.hpp"
#include "kestrel/lti/discretization.hpp"

namespace kestrel::python {

void bind_codegen(py::module_& m) {
  using namespace pybind11::literals;
  using codegen::GeneratedModule;

  py::class_<GeneratedModule>(m, "GeneratedModule", "One header and one source, no heap.")
      .def_readonly("header_name", &GeneratedModule::header_name)
      .def_readonly("source_name", &GeneratedModule::source_name)
      .def_readonly("header", &GeneratedModule::header)
      .def_readonly("source", &GeneratedModule::source)
      .def_readonly("data_hash", &GeneratedModule::data_hash, "FNV-1a 64 of the constants")
      .def_readonly("multiply_adds", &GeneratedModule::multiply_adds, "per step")
      .def(
          "write",
          [](const GeneratedModule& module, const std::string& directory) {
            const std::filesystem::path out = directory;
            std::filesystem::create_directories(out);
            io::write_file_atomically(out / module.header_name, module.header);
            io::write_file_atomically(out / module.source_name, module.source);
          },
          "directory"_a, "Writes header and source into directory (atomically, each).")
      .def("__repr__", [](py::handle self) {
        return repr_fields(self, "GeneratedModule",
                           {"header_name", "source_name", "data_hash", "multiply_adds"});
      });

  m.def(
      "codegen",
      [](const lti::StateSpace& sys, const std::string& name, const std::string& name_space,
         const std::string& precision, const py::object& y_min, const py::object& y_max,
         double Ts) {
        codegen::ModuleOptions options;
        options.name = name;
        options.name_space = name_space;
        options.precision = codegen::precision_from_string(precision);
        if (y_min.is_none() != y_max.is_none())
          throw_invalid(y_min.is_none() ? "y_min" : "y_max",
                        "missing (y_min and y_max go together)");
        if (!y_min.is_none()) {
          options.output_min = to_vector(y_min, "y_min");
          options.output_max = to_vector(y_max, "y_max");
        }
        if (Ts > 0.0) {
          if (sys.is_discrete())
            throw_invalid("Ts", "the model is already discrete (Ts = " +
                                    format_double(sys.sample_time()) + ")");
          return codegen::generate_state_space_module(lti::c2d(sys, Ts), options);
        }
        return codegen::generate_state_space_module(sys, options);
      },
      "sys"_a, py::kw_only(), "name"_a = "controller", "namespace"_a = "kestrel_generated",
      "precision"_a = "double", "y_min"_a = py::none(), "y_max"_a = py::none(), "Ts"_a = 0.0,
      "C++ module of a discrete controller x+ = A x + B u, y = sat(C x + D u); Ts > 0 "
      "discretizes a continuous sys with ZOH first (as codegen --model --ts).");
}

}  // namespace kestrel::python
