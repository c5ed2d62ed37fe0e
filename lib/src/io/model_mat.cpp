#include "kestrel/io/model_mat.hpp"

#include <matio.h>

#include <cmath>
#include <string>
#include <vector>

#include "kestrel/io/mat_file.hpp"

namespace kestrel::io {

namespace {

std::string shape_text(Index rows, Index cols) {
  return std::to_string(rows) + " x " + std::to_string(cols);
}

std::string listed(const std::vector<std::string>& names) {
  if (names.empty()) return "none";
  std::string text;
  for (const auto& name : names) text += (text.empty() ? "" : ", ") + name;
  return text;
}

// A real double full matrix, or nothing when the file has no variable of that name.
std::optional<Matrix> read_matrix(MatReader& file, const std::string& name) {
  const MatVariable v = file.read(name);
  if (!v) return std::nullopt;
  const std::string where = file.source() + ": variable '" + name + "'";
  if (v->rank != 2) throw InvalidInput(where + ": expected a matrix, got rank " +
                                       std::to_string(v->rank));
  if (v->class_type != MAT_C_DOUBLE || v->isComplex)
    throw InvalidInput(where + ": expected a real double (full) matrix");
  const auto rows = static_cast<Index>(v->dims[0]), cols = static_cast<Index>(v->dims[1]);
  if (v->data == nullptr && rows * cols > 0) throw InvalidInput(where + ": no data");
  if (rows * cols == 0) return Matrix(rows, cols);
  Matrix M = Eigen::Map<const Matrix>(static_cast<const double*>(v->data), rows, cols);
  if (!M.allFinite()) throw InvalidInput(where + ": has entries that are not finite (NaN or Inf)");
  return M;
}

// An empty matrix takes the shape the others imply (MATLAB saves [] as 0 x 0).
Matrix shaped(Matrix M, Index rows, Index cols, const std::string& where,
              const std::string& expected) {
  if (M.size() == 0 && rows * cols == 0) return Matrix(rows, cols);
  if (M.rows() != rows || M.cols() != cols)
    throw InvalidInput(where + ": expected " + shape_text(rows, cols) + " (" + expected +
                       "), got " + shape_text(M.rows(), M.cols()));
  return M;
}

}  // namespace

ModelFile read_model_mat(const std::filesystem::path& path) {
  MatReader file(path);
  const std::string& source = file.source();
  std::optional<Matrix> found[4];
  const char* names[4] = {"A", "B", "C", "D"};
  for (int k = 0; k < 4; ++k) {
    found[k] = read_matrix(file, names[k]);
    if (!found[k])
      throw InvalidInput(source + ": no variable '" + names[k] +
                         "' (a model needs A, B, C, D and optionally Ts; variables found: " +
                         listed(file.variable_names()) + ")");
  }
  const Matrix& A = *found[0];
  const Matrix& B = *found[1];
  const Matrix& C = *found[2];
  const Matrix& D = *found[3];
  auto where = [&](const char* name) { return source + ": variable '" + name + "'"; };
  if (A.rows() != A.cols())
    throw InvalidInput(where("A") + ": expected a square matrix, got " +
                       shape_text(A.rows(), A.cols()));
  const Index n = A.rows();
  const Index m = B.size() > 0 ? B.cols() : D.cols();
  const Index p = C.size() > 0 ? C.rows() : D.rows();
  Matrix Bs = shaped(B, n, m, where("B"), "rows: the order of A; columns: the inputs");
  Matrix Cs = shaped(C, p, n, where("C"), "rows: the outputs; columns: the order of A");
  Matrix Ds = shaped(D, p, m, where("D"), "outputs x inputs, from B and C");

  double sample_time = 0.0;
  if (const std::optional<Matrix> ts = read_matrix(file, "Ts")) {
    if (ts->size() != 1)
      throw InvalidInput(where("Ts") + ": expected a scalar, got " +
                         shape_text(ts->rows(), ts->cols()));
    sample_time = (*ts)(0, 0);
    if (sample_time < 0.0)
      throw InvalidInput(where("Ts") + ": expected 0 (continuous) or a sample time > 0, got " +
                         format_double(sample_time) +
                         " (MATLAB's -1, unspecified, has no meaning here)");
  }
  try {
    return ModelFile{lti::StateSpace(A, std::move(Bs), std::move(Cs), std::move(Ds), sample_time),
                     std::nullopt, "mat", ""};
  } catch (const InvalidInput& e) {
    throw InvalidInput(source + ": " + e.what());
  }
}

}  // namespace kestrel::io
