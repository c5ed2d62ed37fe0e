#include "kestrel/io/sparse_model.hpp"

#include <matio.h>

#include <cmath>
#include <memory>
#include <string>

#include "kestrel/io/matrix_market.hpp"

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
SparseMatrix mat_variable(mat_t* file, const char* name, const std::string& source,
                          bool required, bool* found) {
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

}  // namespace

bool is_sparse_model_path(const std::filesystem::path& path) {
  return path.extension() == ".mat" || std::filesystem::exists(with_suffix(path, ".A"));
}

lti::SparseStateSpace read_sparse_model(const std::filesystem::path& path) {
  if (path.extension() == ".mat") {
    if (!std::filesystem::exists(path)) fail(path.string(), "no such file");
    return read_mat(path);
  }
  if (std::filesystem::exists(with_suffix(path, ".A"))) return read_matrix_market_set(path);
  fail(path.string(), "not a sparse model: expected a .mat file or Matrix Market files " +
                          path.string() + ".A, .B, .C [, .E, .D]");
}

}  // namespace kestrel::io
