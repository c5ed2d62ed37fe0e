#include "kestrel/solvers/sparse_pencil.hpp"

#include <klu.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace kestrel {

void require_finite(const SparseMatrix& M, std::string_view name) {
  for (Index j = 0; j < M.outerSize(); ++j)
    for (SparseMatrix::InnerIterator it(M, j); it; ++it)
      if (!std::isfinite(it.value())) {
        std::ostringstream os;
        os << "entry (" << it.row() + 1 << ", " << it.col() + 1 << ") is not finite (" << it.value()
           << ")";
        throw_invalid(name, os.str());
      }
}

}  // namespace kestrel

namespace kestrel::solvers {

struct SparsePencil::Symbolic {
  klu_common common{};
  klu_symbolic* symbolic = nullptr;
};

struct PencilFactorization::Numeric {
  klu_common common{};
  klu_numeric* numeric = nullptr;
};

SparsePencil::SparsePencil(const SparseMatrix& A, const SparseMatrix& E_in)
    : symbolic_(std::make_unique<Symbolic>()) {
  if (A.rows() != A.cols()) {
    std::ostringstream os;
    os << "expected a square matrix, got " << A.rows() << " x " << A.cols();
    throw_invalid("A", os.str());
  }
  n_ = A.rows();
  SparseMatrix E = E_in;
  if (E.size() == 0 && n_ > 0) {
    E.resize(n_, n_);
    E.setIdentity();
  }
  if (E.rows() != n_ || E.cols() != n_) {
    std::ostringstream os;
    os << "expected " << n_ << " x " << n_ << " (the size of A), got " << E.rows() << " x "
       << E.cols();
    throw_invalid("E", os.str());
  }
  require_finite(A, "A");
  require_finite(E, "E");
  SparseMatrix a = A, e = E;
  a.makeCompressed();
  e.makeCompressed();
  // Union pattern, column by column, through a row marker.
  std::vector<int> position(static_cast<std::size_t>(n_), -1);
  column_starts_.assign(static_cast<std::size_t>(n_) + 1, 0);
  row_indices_.reserve(static_cast<std::size_t>(a.nonZeros() + e.nonZeros()));
  a_values_.reserve(row_indices_.capacity());
  e_values_.reserve(row_indices_.capacity());
  for (Index j = 0; j < n_; ++j) {
    const int start = static_cast<int>(row_indices_.size());
    auto add = [&](const SparseMatrix& M, bool is_a) {
      for (SparseMatrix::InnerIterator it(M, j); it; ++it) {
        int& p = position[static_cast<std::size_t>(it.row())];
        if (p < start) {
          p = static_cast<int>(row_indices_.size());
          row_indices_.push_back(static_cast<int>(it.row()));
          a_values_.push_back(0.0);
          e_values_.push_back(0.0);
        }
        (is_a ? a_values_ : e_values_)[static_cast<std::size_t>(p)] += it.value();
      }
    };
    add(a, true);
    add(e, false);
    column_starts_[static_cast<std::size_t>(j) + 1] = static_cast<int>(row_indices_.size());
  }
  // KLU wants sorted row indices within each column.
  for (Index j = 0; j < n_; ++j) {
    const auto begin = static_cast<std::size_t>(column_starts_[static_cast<std::size_t>(j)]);
    const auto end = static_cast<std::size_t>(column_starts_[static_cast<std::size_t>(j) + 1]);
    std::vector<std::size_t> order(end - begin);
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = begin + k;
    std::sort(order.begin(), order.end(),
              [&](std::size_t x, std::size_t y) { return row_indices_[x] < row_indices_[y]; });
    std::vector<int> rows(order.size());
    std::vector<double> av(order.size()), ev(order.size());
    for (std::size_t k = 0; k < order.size(); ++k) {
      rows[k] = row_indices_[order[k]];
      av[k] = a_values_[order[k]];
      ev[k] = e_values_[order[k]];
    }
    std::copy(rows.begin(), rows.end(), row_indices_.begin() + static_cast<std::ptrdiff_t>(begin));
    std::copy(av.begin(), av.end(), a_values_.begin() + static_cast<std::ptrdiff_t>(begin));
    std::copy(ev.begin(), ev.end(), e_values_.begin() + static_cast<std::ptrdiff_t>(begin));
  }
  klu_defaults(&symbolic_->common);
  if (n_ > 0) {
    symbolic_->symbolic = klu_analyze(static_cast<int>(n_), column_starts_.data(),
                                      row_indices_.data(), &symbolic_->common);
    if (symbolic_->symbolic == nullptr)
      throw std::runtime_error("KLU symbolic analysis failed (status " +
                               std::to_string(symbolic_->common.status) + ")");
  }
}

SparsePencil::~SparsePencil() {
  if (symbolic_ && symbolic_->symbolic) klu_free_symbolic(&symbolic_->symbolic, &symbolic_->common);
}

PencilFactorization SparsePencil::factor(Complex s) const { return factor_values(1.0, s); }
PencilFactorization SparsePencil::factor_e() const { return factor_values(0.0, 1.0); }

PencilFactorization SparsePencil::factor_values(Complex alpha, Complex beta) const {
  PencilFactorization f;
  f.pencil_ = this;
  f.numeric_ = std::make_unique<PencilFactorization::Numeric>();
  klu_defaults(&f.numeric_->common);
  f.complex_ = alpha.imag() != 0.0 || beta.imag() != 0.0;
  const std::size_t nnz = a_values_.size();
  if (n_ == 0) {
    f.ok_ = true;
    f.pivot_ratio_ = 1.0;
    return f;
  }
  if (f.complex_) {
    f.values_.resize(2 * nnz);
    for (std::size_t k = 0; k < nnz; ++k) {
      const Complex v = alpha * a_values_[k] + beta * e_values_[k];
      f.values_[2 * k] = v.real();
      f.values_[2 * k + 1] = v.imag();
    }
  } else {
    f.values_.resize(nnz);
    for (std::size_t k = 0; k < nnz; ++k)
      f.values_[k] = alpha.real() * a_values_[k] + beta.real() * e_values_[k];
  }
  // KLU's API takes non-const pointers but does not modify its inputs.
  int* Ap = const_cast<int*>(column_starts_.data());
  int* Ai = const_cast<int*>(row_indices_.data());
  klu_common& common = f.numeric_->common;
  f.numeric_->numeric = f.complex_
                            ? klu_z_factor(Ap, Ai, f.values_.data(), symbolic_->symbolic, &common)
                            : klu_factor(Ap, Ai, f.values_.data(), symbolic_->symbolic, &common);
  if (f.numeric_->numeric == nullptr || common.status == KLU_SINGULAR) {
    f.ok_ = false;
    f.message_ = common.status == KLU_SINGULAR
                     ? "singular (KLU found a zero pivot in column " +
                           std::to_string(common.singular_col + 1) + ")"
                     : "KLU factorization failed (status " + std::to_string(common.status) + ")";
    return f;
  }
  f.complex_ ? klu_z_rcond(symbolic_->symbolic, f.numeric_->numeric, &common)
             : klu_rcond(symbolic_->symbolic, f.numeric_->numeric, &common);
  f.pivot_ratio_ = common.rcond;
  f.ok_ = true;
  return f;
}

PencilFactorization::PencilFactorization(PencilFactorization&&) noexcept = default;
PencilFactorization& PencilFactorization::operator=(PencilFactorization&&) noexcept = default;

PencilFactorization::~PencilFactorization() {
  if (numeric_ && numeric_->numeric) klu_free_numeric(&numeric_->numeric, &numeric_->common);
}

double PencilFactorization::rcond() const {
  if (!ok_) return 0.0;
  if (pencil_->n_ == 0) return 1.0;
  int* Ap = const_cast<int*>(pencil_->column_starts_.data());
  double* Ax = const_cast<double*>(values_.data());
  klu_common& common = numeric_->common;
  const int done =
      complex_ ? klu_z_condest(Ap, Ax, pencil_->symbolic_->symbolic, numeric_->numeric, &common)
               : klu_condest(Ap, Ax, pencil_->symbolic_->symbolic, numeric_->numeric, &common);
  if (!done || !(common.condest > 0.0)) return 0.0;
  return 1.0 / common.condest;
}

void PencilFactorization::solve_impl(double* data, Index columns, bool adjoint) const {
  if (!ok_) throw std::logic_error("PencilFactorization: solve with a failed factorization");
  const int n = static_cast<int>(pencil_->n_);
  if (n == 0 || columns == 0) return;
  klu_symbolic* symbolic = pencil_->symbolic_->symbolic;
  klu_common& common = numeric_->common;
  const int nrhs = static_cast<int>(columns);
  if (complex_) {
    adjoint ? klu_z_tsolve(symbolic, numeric_->numeric, n, nrhs, data, 1, &common)
            : klu_z_solve(symbolic, numeric_->numeric, n, nrhs, data, &common);
  } else {
    adjoint ? klu_tsolve(symbolic, numeric_->numeric, n, nrhs, data, &common)
            : klu_solve(symbolic, numeric_->numeric, n, nrhs, data, &common);
  }
}

void PencilFactorization::solve(ComplexMatrix& Y) const {
  if (Y.rows() != pencil_->n_) throw_invalid("Y", "row count differs from the pencil's size");
  if (complex_) {
    solve_impl(reinterpret_cast<double*>(Y.data()), Y.cols(), false);
    return;
  }
  Matrix parts(Y.rows(), 2 * Y.cols());
  parts << Y.real(), Y.imag();
  solve_impl(parts.data(), parts.cols(), false);
  Y.real() = parts.leftCols(Y.cols());
  Y.imag() = parts.rightCols(Y.cols());
}

void PencilFactorization::solve_adjoint(ComplexMatrix& Y) const {
  if (Y.rows() != pencil_->n_) throw_invalid("Y", "row count differs from the pencil's size");
  if (complex_) {
    solve_impl(reinterpret_cast<double*>(Y.data()), Y.cols(), true);
    return;
  }
  Matrix parts(Y.rows(), 2 * Y.cols());
  parts << Y.real(), Y.imag();
  solve_impl(parts.data(), parts.cols(), true);
  Y.real() = parts.leftCols(Y.cols());
  Y.imag() = parts.rightCols(Y.cols());
}

void PencilFactorization::solve(Matrix& Y) const {
  if (complex_) throw std::logic_error("PencilFactorization: real right-hand side, complex factor");
  if (Y.rows() != pencil_->n_) throw_invalid("Y", "row count differs from the pencil's size");
  solve_impl(Y.data(), Y.cols(), false);
}

void PencilFactorization::solve_adjoint(Matrix& Y) const {
  if (complex_) throw std::logic_error("PencilFactorization: real right-hand side, complex factor");
  if (Y.rows() != pencil_->n_) throw_invalid("Y", "row count differs from the pencil's size");
  solve_impl(Y.data(), Y.cols(), true);
}

}  // namespace kestrel::solvers
