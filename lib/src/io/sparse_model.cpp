#include "kestrel/io/sparse_model.hpp"

#include <matio.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/mat_file.hpp"
#include "kestrel/io/matrix_market.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel::io {

namespace {

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw InvalidInput(where + ": " + what);
}

// A real double variable, sparse or full, as a sparse matrix.
SparseMatrix mat_variable(MatReader& file, const char* name, bool required, bool* found) {
  const MatVariable v = file.read(name);
  *found = v != nullptr;
  const std::string where = file.source() + ": variable '" + name + "'";
  if (!v) {
    if (required) fail(file.source(), std::string("no variable '") + name + "'");
    return SparseMatrix();
  }
  if (v->rank != 2) fail(where, "expected a matrix, got rank " + std::to_string(v->rank));
  if (v->isComplex) fail(where, "expected a real matrix, got a complex one");
  const auto rows = static_cast<Index>(v->dims[0]), cols = static_cast<Index>(v->dims[1]);
  if (v->class_type == MAT_C_SPARSE) {
    const auto* s = static_cast<const mat_sparse_t*>(v->data);
    if (s == nullptr || v->data_type != MAT_T_DOUBLE) fail(where, "expected double sparse data");
    if (static_cast<Index>(s->njc) != cols + 1) fail(where, "malformed column pointers");
    SparseMatrix M(rows, cols);
    const auto* values = static_cast<const double*>(s->data);
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(s->ndata);
    for (Index j = 0; j < cols; ++j) {
      for (auto k = s->jc[j]; k < s->jc[j + 1]; ++k) {
        if (k >= s->nir || k >= s->ndata ||
            static_cast<Index>(s->ir[k]) >= rows)
          fail(where, "malformed sparse data in column " + std::to_string(j + 1));
        if (!std::isfinite(values[k]))
          fail(where, "entry (" + std::to_string(s->ir[k] + 1) + ", " + std::to_string(j + 1) +
                          ") is not finite");
        triplets.emplace_back(static_cast<Index>(s->ir[k]), j, values[k]);
      }
    }
    M.setFromTriplets(triplets.begin(), triplets.end());
    return M;
  }
  if (v->class_type != MAT_C_DOUBLE) fail(where, "expected a double matrix, sparse or full");
  if (v->data == nullptr && rows * cols > 0) fail(where, "no data");
  const Eigen::Map<const Matrix> full(static_cast<const double*>(v->data), rows, cols);
  if (!full.allFinite()) fail(where, "has entries that are not finite (NaN or Inf)");
  return full.sparseView(0.0, 0.0);
}

// B, C and D are held dense: a sparse B or C whose free dimension (inputs, outputs) no data
// carry could ask for far more memory than the file's size. Allowed: 16 bytes of dense matrix
// per byte of input, plus 64 MiB.
void limit_dense_copies(const SparseMatrix& B, const SparseMatrix& C, const SparseMatrix& D,
                        std::uintmax_t input_bytes, const std::string& source) {
  const long double dense = 8.0L * (static_cast<long double>(B.rows()) * B.cols() +
                                    static_cast<long double>(C.rows()) * C.cols() +
                                    static_cast<long double>(D.rows()) * D.cols());
  const long double allowed = 16.0L * input_bytes + 64.0L * (1 << 20);
  if (dense > allowed)
    fail(source, "B (" + std::to_string(B.rows()) + " x " + std::to_string(B.cols()) + "), C (" +
                     std::to_string(C.rows()) + " x " + std::to_string(C.cols()) + ") and D (" +
                     std::to_string(D.rows()) + " x " + std::to_string(D.cols()) +
                     ") held dense would take " + std::to_string(static_cast<long long>(dense / (1 << 20))) +
                     " MiB, more than 16 times the input's size: dimensions without data");
}

lti::SparseStateSpace read_mat(const std::filesystem::path& path) {
  MatReader file(path);
  const std::string& source = file.source();
  bool found = false, has_d = false;
  SparseMatrix A = mat_variable(file, "A", true, &found);
  SparseMatrix B = mat_variable(file, "B", true, &found);
  SparseMatrix C = mat_variable(file, "C", true, &found);
  SparseMatrix E = mat_variable(file, "E", false, &found);
  SparseMatrix D = mat_variable(file, "D", false, &has_d);
  limit_dense_copies(B, C, D, file.file_size(), source);
  try {
    return lti::SparseStateSpace(A, E, Matrix(B), Matrix(C),
                                 has_d ? Matrix(D) : Matrix());
  } catch (const InvalidInput& e) {
    fail(source, e.what());
  }
}

std::filesystem::path with_suffix(const std::filesystem::path& base, const char* suffix) {
  return base.string() + suffix;
}

std::uintmax_t size_of(const std::filesystem::path& file) {
  std::error_code error;
  const std::uintmax_t size = std::filesystem::file_size(file, error);
  return error ? 0 : size;
}

lti::SparseStateSpace read_matrix_market_set(const std::filesystem::path& base) {
  std::uintmax_t input_bytes = 0;
  auto read = [&](const char* suffix, bool required) {
    const std::filesystem::path file = with_suffix(base, suffix);
    if (!std::filesystem::exists(file)) {
      if (required) fail(base.string(), "missing " + file.string());
      return SparseMatrix();
    }
    input_bytes += size_of(file);
    return read_matrix_market(file);
  };
  SparseMatrix A = read(".A", true), B = read(".B", true), C = read(".C", true);
  SparseMatrix E = read(".E", false), D = read(".D", false);
  limit_dense_copies(B, C, D, input_bytes, base.string());
  try {
    return lti::SparseStateSpace(A, E, Matrix(B), Matrix(C),
                                 D.size() ? Matrix(D) : Matrix());
  } catch (const InvalidInput& e) {
    fail(base.string(), e.what());
  }
}

// The JSON descriptor model of docs/formats.md: each of A, E, B, C, D either inline ("A": rows)
// or in a Matrix Market file ("A_mtx": "a.mtx", relative to the JSON file's folder).
lti::SparseStateSpace read_json_model(const std::filesystem::path& path) {
  const std::string source = path.string();
  nlohmann::json document;
  try {
    document = parse_json(read_file(path));
  } catch (const InvalidInput& e) {
    fail(source, e.what());
  }
  if (!document.is_object()) fail(source, "expected a JSON object with A or A_mtx, B, C");
  static const char* const known[] = {"A",     "E",     "B",      "C",       "D",    "A_mtx",
                                      "E_mtx", "B_mtx", "C_mtx",  "D_mtx",   "Ts",   "n",
                                      "m",     "p",     "inputs", "outputs", "name", "description"};
  for (const auto& item : document.items())
    if (std::find(std::begin(known), std::end(known), item.key()) == std::end(known))
      fail(source, "unknown field \"" + item.key() + "\"");
  if (document.contains("Ts") && !(document["Ts"].is_number() && document["Ts"] == 0))
    fail(source, "Ts: expected 0 (sparse models are continuous time)");
  const std::filesystem::path folder = path.parent_path();
  std::uintmax_t input_bytes = size_of(path);
  auto matrix = [&](const std::string& name, bool required, bool* found) -> SparseMatrix {
    const std::string file_key = name + "_mtx";
    const bool inline_given = document.contains(name), file_given = document.contains(file_key);
    *found = inline_given || file_given;
    if (inline_given && file_given)
      fail(source, name + ": expected either \"" + name + "\" or \"" + file_key + "\", not both");
    if (!*found) {
      if (required) fail(source, "missing field \"" + name + "\" (or \"" + file_key + "\")");
      return SparseMatrix();
    }
    try {
      if (inline_given) return matrix_from_json(document[name], name).sparseView(0.0, 0.0);
      if (!document[file_key].is_string()) throw_invalid(file_key, "expected a file name (string)");
      const std::filesystem::path file = folder / document[file_key].get<std::string>();
      if (!std::filesystem::exists(file)) throw_invalid(file_key, "no such file " + file.string());
      input_bytes += size_of(file);
      return read_matrix_market(file);
    } catch (const InvalidInput& e) {
      fail(source, e.what());
    }
  };
  bool found = false, has_d = false;
  SparseMatrix A = matrix("A", true, &found), E = matrix("E", false, &found);
  SparseMatrix B = matrix("B", true, &found), C = matrix("C", true, &found);
  SparseMatrix D = matrix("D", false, &has_d);
  limit_dense_copies(B, C, D, input_bytes, source);
  auto names = [&](const char* field) {
    std::vector<std::string> list;
    if (!document.contains(field)) return list;
    const auto& value = document[field];
    if (!value.is_array()) fail(source, std::string(field) + ": expected an array of strings");
    for (const auto& entry : value) {
      if (!entry.is_string()) fail(source, std::string(field) + ": expected an array of strings");
      list.push_back(entry.get<std::string>());
    }
    return list;
  };
  try {
    return lti::SparseStateSpace(A, E, Matrix(B), Matrix(C),
                                 has_d ? Matrix(D) : Matrix(), names("inputs"), names("outputs"));
  } catch (const InvalidInput& e) {
    fail(source, e.what());
  }
}

}  // namespace

bool is_sparse_model_path(const std::filesystem::path& path) {
  if (path.extension() == ".mat" || std::filesystem::exists(with_suffix(path, ".A"))) return true;
  if (path.extension() != ".json" || !std::filesystem::exists(path)) return false;
  // A JSON model is sparse when it points to Matrix Market files.
  try {
    const nlohmann::json document = parse_json(read_file(path));
    return document.is_object() && (document.contains("A_mtx") || document.contains("E_mtx"));
  } catch (const std::exception&) {
    return false;
  }
}

lti::SparseStateSpace read_sparse_model(const std::filesystem::path& path) {
  if (path.extension() == ".mat") {
    if (!std::filesystem::exists(path)) fail(path.string(), "no such file");
    return read_mat(path);
  }
  if (path.extension() == ".json") {
    if (!std::filesystem::exists(path)) fail(path.string(), "no such file");
    return read_json_model(path);
  }
  if (std::filesystem::exists(with_suffix(path, ".A"))) return read_matrix_market_set(path);
  fail(path.string(),
       "not a sparse model: expected a .mat file, a JSON model or Matrix Market files " +
           path.string() + ".A, .B, .C [, .E, .D]");
}

}  // namespace kestrel::io
