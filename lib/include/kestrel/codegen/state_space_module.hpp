// C++ source for a discrete state-space controller x+ = A x + B u, y = sat(C x + D u): one
// header and one source that need only <cmath> (std::isfinite) and no heap, exceptions, stdio,
// recursion or static state, so that several instances coexist (docs/algorithms.md section 8).
//
// Generated API, for name "ctl" and real type T (double or float):
//   struct ctl_params { T A[n*n], B[n*m], C[p*n], D[p*m], y_min[p], y_max[p]; };  row-major
//   extern const ctl_params ctl_default_params;      the model's constants (in flash)
//   struct ctl_state { T x[n]; T y_last[p]; };       caller-owned
//   void ctl_init(const ctl_params&, ctl_state&);    x = 0, y_last = sat(0)
//   void ctl_reset(const ctl_params&, ctl_state&);   the same
//   ctl_status ctl_step(const ctl_params&, ctl_state&, const T u[m], T y[p]);
// step: if an input is NaN/Inf, or the new output or state would be, y = y_last, the state is
// kept and the status says which (non_finite_input, non_finite_result); else ok.
// Operation order (what reference_step reproduces bit for bit; compile with
// -ffp-contract=off): y_i = ((C_i0 x_0 + C_i1 x_1) + ...) + D_i0 u_0 + ..., accumulated from 0,
// then clipped; x+ the same with A and B.
// Constants are printed with %.17g (double) or %.9g + "f" (float): both round-trip exactly.
// Generation is deterministic: no timestamps; the header records the generator version and an
// FNV-1a 64 hash of the printed constants.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "kestrel/lti/state_space.hpp"

namespace kestrel::codegen {

enum class Precision { float64, float32 };
// "double" / "float"; throws InvalidInput otherwise.
Precision precision_from_string(const std::string& name);

struct ModuleOptions {
  std::string name = "controller";               // identifier: prefix of every generated symbol
  std::string name_space = "kestrel_generated";  // C++ namespace ("" = global)
  Precision precision = Precision::float64;
  Vector output_min, output_max;  // size p or empty (= no clipping); -inf/+inf allowed
  std::string generator_version = "kestrel 0.1.0";
};

struct GeneratedModule {
  std::string header_name, source_name;  // name.hpp, name.cpp
  std::string header, source;
  std::uint64_t data_hash = 0;
  long multiply_adds = 0;  // per step: n (n + m) + p (n + m)
};

// Throws InvalidInput for a continuous model, a name that is not a C identifier, non-finite
// matrices, or output limits of the wrong size or with min > max.
GeneratedModule generate_state_space_module(const lti::StateSpace& discrete,
                                            const ModuleOptions& options);

// Throws InvalidInput unless options.name and each "::"-separated part of options.name_space
// (empty: none) is an identifier that is no C++20 keyword or alternative token and not reserved
// (no "__", no "_" + capital first, no "_" first at global scope, no outermost "std"), and the
// name does not end with "_" (it prefixes "_params", ...).
void validate_names(const ModuleOptions& options);

// "{a, b, ...}" of M in row-major order with format_constant; an empty M gives "{0}" (the
// generated arrays have at least one element).
std::string row_major_list(const Matrix& M, Precision precision);

// FNV-1a 64 of text: the data hash recorded in generated headers.
std::uint64_t fnv1a_hash(const std::string& text);

// Shortest text that reads back to the same value in C++: %.17g (double), %.9g "f" (float).
std::string format_constant(double value, Precision precision);

// The generated step, in the library, for verification: the same operations in the same order
// on the model's coefficients rounded to T. Returns false (and leaves state, y_last) like the
// module when an input or result is not finite.
template <typename T>
struct ReferenceModule {
  Index n = 0, m = 0, p = 0;
  std::vector<T> A, B, C, D, y_min, y_max;
  std::vector<T> x, y_last;
};
template <typename T>
ReferenceModule<T> make_reference_module(const lti::StateSpace& discrete,
                                         const ModuleOptions& options);
// 0 ok, 1 non-finite input, 2 non-finite result (the generated status values).
template <typename T>
int reference_step(ReferenceModule<T>& module, const T* u, T* y);

}  // namespace kestrel::codegen
