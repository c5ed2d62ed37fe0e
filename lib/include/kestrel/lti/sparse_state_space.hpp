// Large sparse descriptor models, continuous time:
//
//   E x' = A x + B u,   y = C x + D u,
//
// A, E sparse n x n (E may be singular for frequency response, not for the Riccati solvers),
// B n x m, C p x n, D p x m dense with m, p << n. Read from MATLAB .mat or Matrix Market files
// (io/sparse_model.hpp); the dense StateSpace covers everything small.
#pragma once

#include <string>
#include <vector>

#include "kestrel/lti/state_space.hpp"
#include "kestrel/solvers/sparse_pencil.hpp"
#include "kestrel/solvers/sparse_riccati.hpp"

namespace kestrel::lti {

class SparseStateSpace {
 public:
  // Validates sizes and finiteness; throws InvalidInput naming the field. An empty E
  // (0 x 0) means the identity; an empty D means zero. Empty name lists get u1.., y1...
  SparseStateSpace(SparseMatrix A, SparseMatrix E, Matrix B, Matrix C, Matrix D = Matrix(),
                   std::vector<std::string> input_names = {},
                   std::vector<std::string> output_names = {});

  const SparseMatrix& A() const { return A_; }
  // The descriptor matrix; the identity when the model was built with an empty E.
  const SparseMatrix& E() const { return E_; }
  bool has_identity_e() const { return identity_e_; }
  const Matrix& B() const { return B_; }
  const Matrix& C() const { return C_; }
  const Matrix& D() const { return D_; }

  Index num_states() const { return A_.rows(); }
  Index num_inputs() const { return B_.cols(); }
  Index num_outputs() const { return C_.rows(); }
  const std::vector<std::string>& input_names() const { return input_names_; }
  const std::vector<std::string>& output_names() const { return output_names_; }

  // The standard state-space form (E^-1 A, E^-1 B, C, D), dense: small models only.
  // Throws InvalidInput when E is singular.
  StateSpace to_dense() const;

  // The LQR equation A'XE + E'XA - E'XBB'XE + C'C = 0 of this model (D ignored).
  solvers::SparseRiccatiProblem lqr_problem() const;

 private:
  SparseMatrix A_, E_;
  Matrix B_, C_, D_;
  bool identity_e_ = false;
  std::vector<std::string> input_names_, output_names_;
};

}  // namespace kestrel::lti
