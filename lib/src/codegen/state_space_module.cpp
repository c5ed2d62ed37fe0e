#include "kestrel/codegen/state_space_module.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <limits>
#include <regex>
#include <sstream>
#include <string_view>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::codegen {
namespace {

bool is_identifier(const std::string& text) {
  static const std::regex pattern("[A-Za-z_][A-Za-z0-9_]{0,62}");
  return std::regex_match(text, pattern);
}

// The C++20 keywords and alternative tokens ([lex.key], [lex.digraph]): none can name a
// namespace or begin a declaration.
bool is_keyword(std::string_view word) {
  static constexpr std::array<std::string_view, 92> kKeywords = {
      "alignas",       "alignof",     "and",
      "and_eq",        "asm",         "auto",
      "bitand",        "bitor",       "bool",
      "break",         "case",        "catch",
      "char",          "char8_t",     "char16_t",
      "char32_t",      "class",       "compl",
      "concept",       "const",       "consteval",
      "constexpr",     "constinit",   "const_cast",
      "continue",      "co_await",    "co_return",
      "co_yield",      "decltype",    "default",
      "delete",        "do",          "double",
      "dynamic_cast",  "else",        "enum",
      "explicit",      "export",      "extern",
      "false",         "float",       "for",
      "friend",        "goto",        "if",
      "inline",        "int",         "long",
      "mutable",       "namespace",   "new",
      "noexcept",      "not",         "not_eq",
      "nullptr",       "operator",    "or",
      "or_eq",         "private",     "protected",
      "public",        "register",    "reinterpret_cast",
      "requires",      "return",      "short",
      "signed",        "sizeof",      "static",
      "static_assert", "static_cast", "struct",
      "switch",        "template",    "this",
      "thread_local",  "throw",       "true",
      "try",           "typedef",     "typeid",
      "typename",      "union",       "unsigned",
      "using",         "virtual",     "void",
      "volatile",      "wchar_t",     "while",
      "xor",           "xor_eq"};
  return std::find(kKeywords.begin(), kKeywords.end(), word) != kKeywords.end();
}

// Why `word` cannot name a generated entity, or "" when it can. Reserved to the implementation
// ([lex.name]): a double underscore anywhere, an underscore and a capital first, an underscore
// first in the global namespace (where the first namespace, or the symbols without one, live).
std::string identifier_problem(const std::string& word, bool global_scope) {
  if (!is_identifier(word))
    return "expected a C identifier (letters, digits and '_', not a digit first, at most 63), got "
           "'" +
           word + "'";
  if (is_keyword(word)) return "'" + word + "' is a C++ keyword";
  if (word.find("__") != std::string::npos)
    return "'" + word + "' contains '__' (reserved to the C++ implementation)";
  if (word[0] == '_' && word.size() > 1 && std::isupper(static_cast<unsigned char>(word[1])))
    return "'" + word + "' starts with '_' and a capital (reserved to the C++ implementation)";
  if (word[0] == '_' && global_scope)
    return "'" + word + "' starts with '_' (reserved in the global namespace)";
  return "";
}

void validate(const lti::StateSpace& sys, const ModuleOptions& options) {
  if (!sys.is_discrete())
    throw InvalidInput(
        "model: expected a discrete model (Ts > 0); discretize it first (lti::c2d, or kestrel "
        "codegen --ts)");
  validate_names(options);
  // StateSpace itself rejects non-finite matrices.
  const Index p = sys.num_outputs();
  if (options.output_min.size() != options.output_max.size() ||
      (options.output_min.size() != 0 && options.output_min.size() != p))
    throw InvalidInput("output limits: expected " + std::to_string(p) +
                       " minimum and maximum values, got " +
                       std::to_string(options.output_min.size()) + " and " +
                       std::to_string(options.output_max.size()));
  for (Index i = 0; i < options.output_min.size(); ++i)
    if (std::isnan(options.output_min(i)) || std::isnan(options.output_max(i)) ||
        !(options.output_min(i) <= options.output_max(i)))
      throw InvalidInput("output limits: output " + std::to_string(i) + " needs min <= max, got [" +
                         format_constant(options.output_min(i), Precision::float64) + ", " +
                         format_constant(options.output_max(i), Precision::float64) + "]");
}

std::string limit_list(const Vector& v, Precision precision) {
  std::string out = "{";
  for (Index i = 0; i < v.size(); ++i) {
    if (i > 0) out += ", ";
    if (std::isinf(v(i))) {
      out += v(i) < 0 ? "-" : "";
      out += precision == Precision::float32 ? "HUGE_VALF" : "HUGE_VAL";
    } else {
      out += format_constant(v(i), precision);
    }
  }
  return out + "}";
}

std::string size_or_one(Index count) { return std::to_string(count > 0 ? count : 1); }

}  // namespace

// A brace list of the matrix in row-major order; an empty matrix is {0} (arrays have size >= 1).
std::string row_major_list(const Matrix& M, Precision precision) {
  std::string out = "{";
  if (M.size() == 0) return out + format_constant(0.0, precision) + "}";
  for (Index i = 0; i < M.rows(); ++i)
    for (Index j = 0; j < M.cols(); ++j) {
      if (i + j > 0) out += ", ";
      out += format_constant(M(i, j), precision);
    }
  return out + "}";
}

void validate_names(const ModuleOptions& options) {
  // The name prefixes every symbol as name + "_params": a trailing '_' would make "__".
  std::string problem = identifier_problem(options.name, options.name_space.empty());
  if (problem.empty() && options.name.back() == '_')
    problem = "'" + options.name + "' ends with '_' (the symbols " + options.name +
              "_params ... would contain '__')";
  if (!problem.empty()) throw InvalidInput("name: " + problem);
  if (options.name_space.empty()) return;
  std::size_t start = 0;
  for (bool outermost = true;; outermost = false) {
    const std::size_t end = options.name_space.find("::", start);
    const std::string part =
        options.name_space.substr(start, end == std::string::npos ? end : end - start);
    problem = identifier_problem(part, outermost);
    if (problem.empty() && outermost && part == "std")
      problem = "'std' is reserved to the C++ standard library";
    if (!problem.empty())
      throw InvalidInput("namespace: identifiers separated by '::' expected in '" +
                         options.name_space + "': " + problem);
    if (end == std::string::npos) break;
    start = end + 2;
  }
}

std::uint64_t fnv1a_hash(const std::string& text) {
  std::uint64_t hash = 14695981039346656037ull;
  for (unsigned char c : text) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return hash;
}

Precision precision_from_string(const std::string& name) {
  if (name == "double") return Precision::float64;
  if (name == "float") return Precision::float32;
  throw InvalidInput("precision: expected double or float, got '" + name + "'");
}

std::string format_constant(double value, Precision precision) {
  char buffer[64];
  if (precision == Precision::float32) {
    std::snprintf(buffer, sizeof buffer, "%.9g", static_cast<double>(static_cast<float>(value)));
    std::string text = buffer;
    if (text.find_first_of(".eEn") == std::string::npos) text += ".0";  // "3" -> "3.0f"
    return text + "f";
  }
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  std::string text = buffer;
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

GeneratedModule generate_state_space_module(const lti::StateSpace& sys,
                                            const ModuleOptions& options) {
  validate(sys, options);
  const Index n = sys.num_states(), m = sys.num_inputs(), p = sys.num_outputs();
  const Precision precision = options.precision;
  const bool clip = options.output_min.size() > 0;
  const std::string& N = options.name;
  const std::string real = precision == Precision::float32 ? "float" : "double";
  const std::string zero = format_constant(0.0, precision);

  std::string constants = "    " + row_major_list(sys.A(), precision) + ",\n    " +
                          row_major_list(sys.B(), precision) + ",\n    " +
                          row_major_list(sys.C(), precision) + ",\n    " +
                          row_major_list(sys.D(), precision);
  if (clip)
    constants += ",\n    " + limit_list(options.output_min, precision) + ",\n    " +
                 limit_list(options.output_max, precision);
  GeneratedModule module;
  module.header_name = N + ".hpp";
  module.source_name = N + ".cpp";
  module.data_hash = fnv1a_hash(constants);
  module.multiply_adds = static_cast<long>(n * (n + m) + p * (n + m));
  char hash[32];
  std::snprintf(hash, sizeof hash, "0x%016" PRIx64, module.data_hash);

  const std::string open_ns =
      options.name_space.empty() ? "" : "namespace " + options.name_space + " {\n\n";
  const std::string close_ns =
      options.name_space.empty() ? "" : "\n}  // namespace " + options.name_space + "\n";

  std::ostringstream h;
  h << "// " << N << ": discrete state-space controller generated by " << options.generator_version
    << " (kestrel codegen). Do not edit.\n"
    << "// " << n << " states, " << m << " inputs, " << p
    << " outputs, Ts = " << format_constant(sys.sample_time(), Precision::float64) << " s.\n"
    << "// Data hash (FNV-1a 64 of the printed constants): " << hash << "\n"
    << "// Per step: " << module.multiply_adds << " multiply-adds, " << (clip ? p : 0) << " clips, "
    << (m + n + p) << " std::isfinite calls (the only libm use).\n"
    << "// No heap, exceptions, stdio, recursion or static state; compile with -ffp-contract=off\n"
    << "// to reproduce kestrel::codegen::reference_step bit for bit.\n"
    << "#pragma once\n\n"
    << open_ns;
  if (precision == Precision::float32)
    h << "static_assert(sizeof(float) == 4, \"" << N << ": float must be IEEE single\");\n\n";
  h << "using " << N << "_real = " << real << ";\n"
    << "constexpr int " << N << "_num_states = " << n << ";\n"
    << "constexpr int " << N << "_num_inputs = " << m << ";\n"
    << "constexpr int " << N << "_num_outputs = " << p << ";\n"
    << "constexpr double " << N
    << "_sample_time = " << format_constant(sys.sample_time(), Precision::float64) << ";\n"
    << "constexpr long " << N << "_multiply_adds = " << module.multiply_adds << ";  // per step\n\n"
    << "enum class " << N
    << "_status : int { ok = 0, non_finite_input = 1, non_finite_result = 2 };\n\n"
    << "// Row-major matrices of x+ = A x + B u, y = "
    << (clip ? "clip(C x + D u, y_min, y_max)" : "C x + D u") << ".\n"
    << "struct " << N << "_params {\n"
    << "  " << real << " A[" << size_or_one(n * n) << "];\n"
    << "  " << real << " B[" << size_or_one(n * m) << "];\n"
    << "  " << real << " C[" << size_or_one(p * n) << "];\n"
    << "  " << real << " D[" << size_or_one(p * m) << "];\n";
  if (clip)
    h << "  " << real << " y_min[" << size_or_one(p) << "];\n"
      << "  " << real << " y_max[" << size_or_one(p) << "];\n";
  h << "};\n\n"
    << "// Caller-owned: one per controller instance.\n"
    << "struct " << N << "_state {\n"
    << "  " << real << " x[" << size_or_one(n) << "];\n"
    << "  " << real << " y_last[" << size_or_one(p) << "];  // last safe output, held on a fault\n"
    << "};\n\n"
    << "extern const " << N << "_params " << N << "_default_params;\n\n"
    << "void " << N << "_init(const " << N << "_params& params, " << N << "_state& state);\n"
    << "void " << N << "_reset(const " << N << "_params& params, " << N << "_state& state);\n"
    << "// u: " << m << " inputs, y: " << p
    << " outputs. On a non-finite input or result, y is the\n"
    << "// last safe output and the state is unchanged.\n"
    << N << "_status " << N << "_step(const " << N << "_params& params, " << N
    << "_state& state, const " << real << "* u, " << real << "* y);\n"
    << close_ns;

  auto clip_code = [&](const std::string& var, const std::string& index) {
    if (!clip) return std::string();
    return "    if (" + var + " < params.y_min[" + index + "]) {\n      " + var +
           " = params.y_min[" + index + "];\n    } else if (" + var + " > params.y_max[" + index +
           "]) {\n      " + var + " = params.y_max[" + index + "];\n    }\n";
  };
  std::ostringstream c;
  c << "// " << N << ": generated by " << options.generator_version
    << " (kestrel codegen). Do not edit. Data hash " << hash << ".\n"
    << "#include \"" << module.header_name << "\"\n\n"
    << "#include <cmath>\n\n"
    << open_ns << "namespace {\n\n"
    << "constexpr int kN = " << n << ", kM = " << m << ", kP = " << p << ";\n\n"
    << "}  // namespace\n\n"
    << "const " << N << "_params " << N << "_default_params = {\n"
    << constants << "};\n\n"
    << "void " << N << "_init(const " << N << "_params& params, " << N << "_state& state) {\n"
    << "  for (int i = 0; i < kN; ++i) state.x[i] = " << zero << ";\n"
    << "  for (int i = 0; i < kP; ++i) {\n"
    << "    " << real << " value = " << zero << ";\n"
    << clip_code("value", "i") << "    state.y_last[i] = value;\n"
    << "  }\n"
    << (clip ? "" : "  (void)params;\n") << "}\n\n"
    << "void " << N << "_reset(const " << N << "_params& params, " << N << "_state& state) { " << N
    << "_init(params, state); }\n\n"
    << N << "_status " << N << "_step(const " << N << "_params& params, " << N
    << "_state& state, const " << real << "* u, " << real << "* y) {\n"
    << "  for (int j = 0; j < kM; ++j) {\n"
    << "    if (!std::isfinite(u[j])) {\n"
    << "      for (int i = 0; i < kP; ++i) y[i] = state.y_last[i];\n"
    << "      return " << N << "_status::non_finite_input;\n"
    << "    }\n"
    << "  }\n"
    << "  " << real << " y_new[" << size_or_one(p) << "];\n"
    << "  " << real << " x_new[" << size_or_one(n) << "];\n"
    << "  bool finite = true;\n"
    << "  for (int i = 0; i < kP; ++i) {\n"
    << "    " << real << " acc = " << zero << ";\n"
    << "    for (int j = 0; j < kN; ++j) acc += params.C[i * kN + j] * state.x[j];\n"
    << "    for (int j = 0; j < kM; ++j) acc += params.D[i * kM + j] * u[j];\n"
    << clip_code("acc", "i") << "    finite = finite && std::isfinite(acc);\n"
    << "    y_new[i] = acc;\n"
    << "  }\n"
    << "  for (int i = 0; i < kN; ++i) {\n"
    << "    " << real << " acc = " << zero << ";\n"
    << "    for (int j = 0; j < kN; ++j) acc += params.A[i * kN + j] * state.x[j];\n"
    << "    for (int j = 0; j < kM; ++j) acc += params.B[i * kM + j] * u[j];\n"
    << "    finite = finite && std::isfinite(acc);\n"
    << "    x_new[i] = acc;\n"
    << "  }\n"
    << "  if (!finite) {\n"
    << "    for (int i = 0; i < kP; ++i) y[i] = state.y_last[i];\n"
    << "    return " << N << "_status::non_finite_result;\n"
    << "  }\n"
    << "  for (int i = 0; i < kN; ++i) state.x[i] = x_new[i];\n"
    << "  for (int i = 0; i < kP; ++i) {\n"
    << "    state.y_last[i] = y_new[i];\n"
    << "    y[i] = y_new[i];\n"
    << "  }\n"
    << "  return " << N << "_status::ok;\n"
    << "}\n"
    << close_ns;
  module.header = h.str();
  module.source = c.str();
  return module;
}

template <typename T>
ReferenceModule<T> make_reference_module(const lti::StateSpace& sys, const ModuleOptions& options) {
  validate(sys, options);
  ReferenceModule<T> module;
  module.n = sys.num_states();
  module.m = sys.num_inputs();
  module.p = sys.num_outputs();
  auto flat = [](const Matrix& M) {
    std::vector<T> out;
    for (Index i = 0; i < M.rows(); ++i)
      for (Index j = 0; j < M.cols(); ++j) out.push_back(static_cast<T>(M(i, j)));
    return out;
  };
  module.A = flat(sys.A());
  module.B = flat(sys.B());
  module.C = flat(sys.C());
  module.D = flat(sys.D());
  const auto inf = std::numeric_limits<T>::infinity();
  module.y_min.assign(static_cast<std::size_t>(module.p), -inf);
  module.y_max.assign(static_cast<std::size_t>(module.p), inf);
  for (Index i = 0; i < options.output_min.size(); ++i) {
    module.y_min[static_cast<std::size_t>(i)] = static_cast<T>(options.output_min(i));
    module.y_max[static_cast<std::size_t>(i)] = static_cast<T>(options.output_max(i));
  }
  module.x.assign(static_cast<std::size_t>(module.n), T(0));
  module.y_last.assign(static_cast<std::size_t>(module.p), T(0));
  for (std::size_t i = 0; i < module.y_last.size(); ++i)
    module.y_last[i] = std::min(std::max(T(0), module.y_min[i]), module.y_max[i]);
  return module;
}

template <typename T>
int reference_step(ReferenceModule<T>& r, const T* u, T* y) {
  const auto n = static_cast<std::size_t>(r.n), m = static_cast<std::size_t>(r.m),
             p = static_cast<std::size_t>(r.p);
  for (std::size_t j = 0; j < m; ++j)
    if (!std::isfinite(u[j])) {
      for (std::size_t i = 0; i < p; ++i) y[i] = r.y_last[i];
      return 1;
    }
  std::vector<T> y_new(p), x_new(n);
  bool finite = true;
  for (std::size_t i = 0; i < p; ++i) {
    T acc = T(0);
    for (std::size_t j = 0; j < n; ++j) acc += r.C[i * n + j] * r.x[j];
    for (std::size_t j = 0; j < m; ++j) acc += r.D[i * m + j] * u[j];
    if (acc < r.y_min[i]) {
      acc = r.y_min[i];
    } else if (acc > r.y_max[i]) {
      acc = r.y_max[i];
    }
    finite = finite && std::isfinite(acc);
    y_new[i] = acc;
  }
  for (std::size_t i = 0; i < n; ++i) {
    T acc = T(0);
    for (std::size_t j = 0; j < n; ++j) acc += r.A[i * n + j] * r.x[j];
    for (std::size_t j = 0; j < m; ++j) acc += r.B[i * m + j] * u[j];
    finite = finite && std::isfinite(acc);
    x_new[i] = acc;
  }
  if (!finite) {
    for (std::size_t i = 0; i < p; ++i) y[i] = r.y_last[i];
    return 2;
  }
  r.x = x_new;
  r.y_last = y_new;
  for (std::size_t i = 0; i < p; ++i) y[i] = y_new[i];
  return 0;
}

template ReferenceModule<double> make_reference_module<double>(const lti::StateSpace&,
                                                               const ModuleOptions&);
template ReferenceModule<float> make_reference_module<float>(const lti::StateSpace&,
                                                             const ModuleOptions&);
template int reference_step<double>(ReferenceModule<double>&, const double*, double*);
template int reference_step<float>(ReferenceModule<float>&, const float*, float*);

}  // namespace kestrel::codegen
