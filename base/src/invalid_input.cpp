#include "kestrel/base/invalid_input.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace kestrel {

void throw_invalid(std::string_view name, std::string_view what) {
  std::string message(name);
  message += ": ";
  message += what;
  throw InvalidInput(message);
}

void require_shape(const Matrix& M, Index rows, Index cols, std::string_view name) {
  if (M.rows() == rows && M.cols() == cols) return;
  std::ostringstream os;
  os << "expected " << rows << " x " << cols << ", got " << M.rows() << " x " << M.cols();
  throw_invalid(name, os.str());
}

void require_square(const Matrix& M, std::string_view name) {
  if (M.rows() == M.cols()) return;
  std::ostringstream os;
  os << "expected a square matrix, got " << M.rows() << " x " << M.cols();
  throw_invalid(name, os.str());
}

namespace {
template <typename MatrixType>
void require_finite_impl(const MatrixType& M, std::string_view name) {
  for (Index j = 0; j < M.cols(); ++j) {
    for (Index i = 0; i < M.rows(); ++i) {
      if (!std::isfinite(std::abs(M(i, j)))) {
        std::ostringstream os;
        os << "entry (" << i << ", " << j << ") is not finite (NaN or Inf)";
        throw_invalid(name, os.str());
      }
    }
  }
}
}  // namespace

void require_finite(const Matrix& M, std::string_view name) { require_finite_impl(M, name); }
void require_finite(const ComplexMatrix& M, std::string_view name) { require_finite_impl(M, name); }

void require_symmetric(const Matrix& M, std::string_view name, double relative_tolerance) {
  require_square(M, name);
  const double scale = std::max(M.norm(), 1e-300);
  const double defect = (M - M.transpose()).norm() / scale;
  if (defect <= relative_tolerance) return;
  std::ostringstream os;
  os << "expected a symmetric matrix, ||M - M'||_F / ||M||_F = " << defect << " > "
     << relative_tolerance;
  throw_invalid(name, os.str());
}

}  // namespace kestrel
