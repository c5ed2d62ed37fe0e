#include "kestrel/lti/sparse_state_space.hpp"

#include <Eigen/SparseLU>
#include <sstream>

namespace kestrel::lti {

namespace {

void require_rows(Index rows, Index expected, std::string_view name, std::string_view what) {
  if (rows == expected) return;
  std::ostringstream os;
  os << "expected " << expected << " " << what << ", got " << rows;
  throw_invalid(name, os.str());
}

}  // namespace

SparseStateSpace::SparseStateSpace(SparseMatrix A, SparseMatrix E, Matrix B, Matrix C, Matrix D,
                                   std::vector<std::string> input_names,
                                   std::vector<std::string> output_names)
    : B_(std::move(B)), C_(std::move(C)), D_(std::move(D)) {
  // Eigen 3.4's SparseMatrix has no move constructor: swap instead of a second copy.
  A_.swap(A);
  E_.swap(E);
  if (A_.rows() != A_.cols()) {
    std::ostringstream os;
    os << "expected a square matrix, got " << A_.rows() << " x " << A_.cols();
    throw_invalid("A", os.str());
  }
  const Index n = A_.rows();
  if (E_.size() == 0 && n > 0) {
    E_.resize(n, n);
    E_.setIdentity();
    identity_e_ = true;
  }
  if (E_.rows() != n || E_.cols() != n) {
    std::ostringstream os;
    os << "expected " << n << " x " << n << " (the size of A), got " << E_.rows() << " x "
       << E_.cols();
    throw_invalid("E", os.str());
  }
  require_rows(B_.rows(), n, "B", "rows (the size of A)");
  require_rows(C_.cols(), n, "C", "columns (the size of A)");
  if (D_.size() == 0) D_ = Matrix::Zero(C_.rows(), B_.cols());
  require_shape(D_, C_.rows(), B_.cols(), "D");
  require_finite(A_, "A");
  require_finite(E_, "E");
  require_finite(B_, "B");
  require_finite(C_, "C");
  require_finite(D_, "D");
  A_.makeCompressed();
  E_.makeCompressed();
  input_names_ = input_names.empty() ? default_names("u", B_.cols()) : std::move(input_names);
  output_names_ = output_names.empty() ? default_names("y", C_.rows()) : std::move(output_names);
  require_rows(static_cast<Index>(input_names_.size()), B_.cols(), "inputs", "names");
  require_rows(static_cast<Index>(output_names_.size()), C_.rows(), "outputs", "names");
}

StateSpace SparseStateSpace::to_dense() const {
  const Index n = num_states();
  if (identity_e_ || n == 0)
    return StateSpace(Matrix(A_), B_, C_, D_, 0.0, input_names_, output_names_);
  Eigen::SparseLU<SparseMatrix> lu(E_);
  if (lu.info() != Eigen::Success) throw_invalid("E", "singular: no standard state-space form");
  const Matrix EA = lu.solve(Matrix(A_));
  const Matrix EB = lu.solve(B_);
  return StateSpace(EA, EB, C_, D_, 0.0, input_names_, output_names_);
}

solvers::SparseRiccatiProblem SparseStateSpace::lqr_problem() const {
  solvers::SparseRiccatiProblem p;
  p.A = A_;
  if (!identity_e_) p.E = E_;
  p.B = B_;
  p.C = C_;
  return p;
}

}  // namespace kestrel::lti
