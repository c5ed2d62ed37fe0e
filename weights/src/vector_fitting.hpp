// Vector fitting kernel (private to weights/): the relaxed pole relocation, the residues and the
// real modal realization of one SISO response in a normalized frequency variable. The public
// contract and the maths are in kestrel/weights/identification.hpp.
#pragma once

#include <vector>

#include "kestrel/lti/state_space.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::weights::detail {

// Poles in real form: real ones, and complex pairs by their member with Im > 0.
struct PoleSet {
  std::vector<double> real;
  std::vector<Complex> pairs;
  int order() const { return static_cast<int>(real.size() + 2 * pairs.size()); }
};

struct VectorFitProblem {
  ComplexVector s;  // K points j w_k / w_ref
  ComplexVector f;  // K data values
  Vector weight;    // K weights > 0
  bool direct_term = true;
};

struct VectorFit {
  PoleSet poles;
  // Residues in the real basis: one per real pole, (c', c'') per pair (r = c' + j c''), in the
  // order real poles then pairs; and the direct term.
  Vector residues;
  double direct = 0.0;
  int iterations = 0;
  bool converged = false;
  double pole_change = 0.0;
};

// Starting poles of the given order for the data (see identification.hpp).
PoleSet initial_poles(const VectorFitProblem& problem, int order);

// Relocates the poles until their relative change is <= tolerance or max_iterations, fitting the
// residues at each iterate; returns the iterate of smallest weighted error (with the iteration
// count, the last pole change and whether the poles converged).
VectorFit vector_fit(const VectorFitProblem& problem, PoleSet start, int max_iterations,
                     double tolerance);

// The fitted rational function at the points s.
ComplexVector evaluate(const VectorFit& fit, const ComplexVector& s);

// ||q (fit(s) - f)||_2, the weighted least-squares objective.
double weighted_error(const VectorFitProblem& problem, const VectorFit& fit);

// x' = A x + B u, y = C x + D u with A block diagonal (a, or [Re a, Im a; -Im a, Re a]).
lti::StateSpace modal_realization(const VectorFit& fit);

}  // namespace kestrel::weights::detail
