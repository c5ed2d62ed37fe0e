// The LTI model every Kestrel algorithm works on.
//
//   continuous (Ts = 0):  x' = A x + B u,        y = C x + D u
//   discrete   (Ts > 0):  x[k+1] = A x[k] + B u, y = C x + D u
//
// A is n x n, B n x m, C p x n, D p x m. n = 0 is a static gain D and works
// everywhere a dynamic model does.
#pragma once

#include <string>
#include <vector>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::lti {

class StateSpace {
 public:
  // Validates sizes, finiteness and Ts >= 0; throws InvalidInput naming the
  // offending field. Empty name lists get the defaults u1.., y1.., x1...
  StateSpace(Matrix A, Matrix B, Matrix C, Matrix D, double sample_time = 0.0,
             std::vector<std::string> input_names = {}, std::vector<std::string> output_names = {});

  // A static gain y = D u.
  static StateSpace gain(Matrix D, double sample_time = 0.0);

  const Matrix& A() const { return A_; }
  const Matrix& B() const { return B_; }
  const Matrix& C() const { return C_; }
  const Matrix& D() const { return D_; }

  Index num_states() const { return A_.rows(); }
  Index num_inputs() const { return B_.cols(); }
  Index num_outputs() const { return C_.rows(); }

  // Seconds per sample; 0 for continuous time.
  double sample_time() const { return sample_time_; }
  bool is_discrete() const { return sample_time_ > 0.0; }
  bool is_static() const { return A_.rows() == 0; }

  const std::vector<std::string>& input_names() const { return input_names_; }
  const std::vector<std::string>& output_names() const { return output_names_; }
  void set_input_names(std::vector<std::string> names);
  void set_output_names(std::vector<std::string> names);

 private:
  Matrix A_, B_, C_, D_;
  double sample_time_ = 0.0;
  std::vector<std::string> input_names_, output_names_;
};

// Default signal names: prefix1, prefix2, ...
std::vector<std::string> default_names(const std::string& prefix, Index count);

// Throws InvalidInput unless a and b have the same sample time (what names the operation).
void require_same_sample_time(const StateSpace& a, const StateSpace& b, std::string_view what);

}  // namespace kestrel::lti
