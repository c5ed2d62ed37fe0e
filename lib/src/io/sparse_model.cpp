#include "kestrel/io/sparse_model.hpp"

#include <matio.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "kestrel/io/atomic_file.hpp"
#include "kestrel/io/matrix_market.hpp"
#include "kestrel/io/model_json.hpp"

namespace kestrel::io {

namespace {

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw InvalidInput(where + ": " + what);
}

struct MatFileCloser {
  void operator()(mat_t* m) const {
    if (m) Mat_Close(m);
  }
};
struct MatVarFree {
  void operator()(matvar_t* v) const {
    if (v) Mat_VarFree(v);
  }
};

// A real double variable, sparse or full, as a sparse matrix.
SparseMatrix mat_variable(mat_t* file, const char* name, const std::string& source, bool required,
                          bool* found) {
  std::unique_ptr<matvar_t, MatVarFree> v(Mat_VarRead(file, name));
  *found = v != nullptr;
  const std::string where = source + ": variable '" + name + "'";
  if (!v) {
    if (required) fail(source, std::string("no variable '") + name + "'");
    return SparseMatrix();
  }
  if (v->rank != 2) fail(where, "expected a matrix, got rank " + std::to_string(v->rank));
  if (v->isComplex) fail(where, "expected a real matrix, got a complex one");
  const auto rows = static_cast<Index>(v->dims[0]), cols = static_cast<Index>(v->dims[1]);
  SparseMatrix M(rows, cols);
  if (v->class_type == MAT_C_SPARSE) {
    const auto* s = static_cast<const mat_sparse_t*>(v->data);
    if (s == nullptr || v->data_type != MAT_T_DOUBLE) fail(where, "expected double sparse data");
    if (static_cast<Index>(s->njc) != cols + 1) fail(where, "malformed column pointers");
    const auto* values = static_cast<const double*>(s->data);
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(s->ndata);
    for (Index j = 0; j < cols; ++j) {
      for (auto k = s->jc[j]; k < s->jc[j + 1]; ++k) {
        if (k >= s->nir || k >= s->ndata || static_cast<Index>(s->ir[k]) >= rows)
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

lti::SparseStateSpace read_mat(const std::filesystem::path& path) {
  const std::string source = path.string();
  std::unique_ptr<mat_t, MatFileCloser> file(Mat_Open(source.c_str(), MAT_ACC_RDONLY));
  if (!file) fail(source, "cannot open as a MATLAB .mat file (v5 or v7.3)");
  bool found = false, has_d = false;
  SparseMatrix A = mat_variable(file.get(), "A", source, true, &found);
  SparseMatrix B = mat_variable(file.get(), "B", source, true, &found);
  SparseMatrix C = mat_variable(file.get(), "C", source, true, &found);
  SparseMatrix E = mat_variable(file.get(), "E", source, false, &found);
  SparseMatrix D = mat_variable(file.get(), "D", source, false, &has_d);
  try {
    return lti::SparseStateSpace(std::move(A), std::move(E), Matrix(B), Matrix(C),
                                 has_d ? Matrix(D) : Matrix());
  } catch (const InvalidInput& e) {
    fail(source, e.what());
  }
}

std::filesystem::path with_suffix(const std::filesystem::path& base, const char* suffix) {
  return base.string() + suffix;
}

lti::SparseStateSpace read_matrix_market_set(const std::filesystem::path& base) {
  auto read = [&](const char* suffix, bool required) {
    const std::filesystem::path file = with_suffix(base, suffix);
    if (!std::filesystem::exists(file)) {
      if (required) fail(base.string(), "missing " + file.string());
      return SparseMatrix();
    }
    return read_matrix_market(file);
  };
  SparseMatrix A = read(".A", true), B = read(".B", true), C = read(".C", true);
  SparseMatrix E = read(".E", false), D = read(".D", false);
  try {
    return lti::SparseStateSpace(std::move(A), std::move(E), Matrix(B), Matrix(C),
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
      return read_matrix_market(file);
    } catch (const InvalidInput& e) {
      fail(source, e.what());
    }
  };
  bool found = false, has_d = false;
  SparseMatrix A = matrix("A", true, &found), E = matrix("E", false, &found);
  SparseMatrix B = matrix("B", true, &found), C = matrix("C", true, &found);
  SparseMatrix D = matrix("D", false, &has_d);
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
    return lti::SparseStateSpace(std::move(A), std::move(E), Matrix(B), Matrix(C),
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
