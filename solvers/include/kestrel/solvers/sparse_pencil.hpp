// Shifted sparse solves with a matrix pencil, (A + s E) X = Y and (A + s E)^H X = Y, for real
// or complex s, by KLU (Davis-Palamadai Natarajan 2010; SuiteSparse, LGPL): BTF + AMD ordering
// of the union pattern of A and E once (symbolic), then one numeric LU per shift.
//
// The model/workspace split: SparsePencil is the constant description (pattern, values, symbolic
// analysis) and may be shared by threads; each PencilFactorization owns its numeric factors and
// KLU workspace, so threads factor and solve concurrently, each with its own factorization.
#pragma once

#include <Eigen/SparseCore>
#include <memory>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel {

// Column-major, int indices: the layout KLU reads without a copy.
using SparseMatrix = Eigen::SparseMatrix<double>;

// Rejects NaN and Inf among the stored entries, naming the first offending one.
void require_finite(const SparseMatrix& M, std::string_view name);

}  // namespace kestrel

namespace kestrel::solvers {

class PencilFactorization;

class SparsePencil {
 public:
  // A, E: n x n, finite; an empty E (0 x 0) means the identity. Throws InvalidInput.
  SparsePencil(const SparseMatrix& A, const SparseMatrix& E);
  ~SparsePencil();
  SparsePencil(const SparsePencil&) = delete;
  SparsePencil& operator=(const SparsePencil&) = delete;

  Index size() const { return n_; }
  Index nonzeros() const { return static_cast<Index>(a_values_.size()); }

  // LU of A + s E (real arithmetic when s is real). Never throws for numerical failure: a
  // singular matrix gives a factorization whose ok() is false. Thread-safe.
  PencilFactorization factor(Complex s) const;
  // LU of E alone (A ignored): whether E is nonsingular.
  PencilFactorization factor_e() const;

 private:
  friend class PencilFactorization;
  PencilFactorization factor_values(Complex alpha, Complex beta) const;

  Index n_ = 0;
  std::vector<int> column_starts_, row_indices_;  // CSC pattern of |A| + |E|
  std::vector<double> a_values_, e_values_;       // A and E on that pattern (0 where absent)
  struct Symbolic;
  std::unique_ptr<Symbolic> symbolic_;
};

class PencilFactorization {
 public:
  PencilFactorization(PencilFactorization&&) noexcept;
  PencilFactorization& operator=(PencilFactorization&&) noexcept;
  ~PencilFactorization();

  // False when KLU found the matrix singular (or ran out of memory); message() says which.
  bool ok() const { return ok_; }
  const std::string& message() const { return message_; }
  bool is_complex() const { return complex_; }
  // min |U_ii| / max |U_ii| (KLU's cheap estimate; 0 when singular).
  double pivot_ratio() const { return pivot_ratio_; }
  // Reciprocal 1-norm condition estimate (Hager-Higham, KLU condest: a few extra solves).
  double rcond() const;

  // In place: Y <- M^-1 Y (solve) or M^-H Y (solve_adjoint), M = alpha A + beta E as factored.
  // A real Y needs a real factorization.
  void solve(ComplexMatrix& Y) const;
  void solve_adjoint(ComplexMatrix& Y) const;
  void solve(Matrix& Y) const;
  void solve_adjoint(Matrix& Y) const;

 private:
  friend class SparsePencil;
  PencilFactorization() = default;
  void solve_impl(double* data, Index columns, bool adjoint) const;

  const SparsePencil* pencil_ = nullptr;
  bool ok_ = false, complex_ = false;
  double pivot_ratio_ = 0.0;
  std::string message_;
  std::vector<double> values_;  // the factored matrix (interleaved re, im when complex)
  struct Numeric;
  std::unique_ptr<Numeric> numeric_;
};

}  // namespace kestrel::solvers
