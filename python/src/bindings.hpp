// Shared pieces of the kestrel Python module: one bind_* per area (one file each), the NumPy
// conversions with Kestrel's error messages, and the __repr__ of the result classes.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <initializer_list>
#include <string>
#include <string_view>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::python {

namespace py = pybind11;

void bind_models(py::module_& m);   // StateSpace, model files, tf2ss, c2d, freqresp
void bind_riccati(py::module_& m);  // care, dare
void bind_hinf(py::module_& m);     // hinfnorm, augw, hinfsyn
void bind_weights(py::module_& m);  // makeweight, performance_weight, fit_w1, certify_weight
void bind_codegen(py::module_& m);  // codegen

// Anything NumPy reads as a real array of at most two dimensions, as python-control reads its
// matrices (np.array(value, ndmin=2)): a scalar is 1 x 1, a 1-D array one row, [] 0 x 0. Throws
// InvalidInput "<name>: ..." for complex or non-numeric data and for more than two dimensions.
Matrix to_matrix(py::handle value, std::string_view name);
// A scalar or a 1-D array; the same errors.
Vector to_vector(py::handle value, std::string_view name);

// "Name(field=value, ...)" of self's attributes, for the result classes' __repr__ (matrices
// are shown by their shape, so that a repr stays one line).
std::string repr_fields(py::handle self, std::string_view class_name,
                        std::initializer_list<const char*> fields);

}  // namespace kestrel::python
