// Private to kestrel_solvers: symplectic diagonal balancing of a Riccati equation.
//
// A state scaling x = D x_s (D diagonal, powers of 2, so exact) maps the equation onto
//   A_s = D^-1 A D, B_s = D^-1 B, E_s = D^-1 E D, Q_s = D Q D, S_s = D S, G_s = D^-1 G D^-1,
// R unchanged, with X = D^-1 X_s D^-1 and K = K_s D^-1. On the Hamiltonian (or symplectic
// pencil) it is the similarity diag(D, D^-1), which keeps its structure. D is chosen as
// dgebal chooses its scaling (Osborne's iteration, radix 2), but on the pairs of rows and
// columns (i, n+i) that one d_i scales together, so that the balanced Hamiltonian has
// comparable row and column norms (Benner 2000, "Symplectic balancing of Hamiltonian
// matrices"; SB02RD's SCALE = 'G' does the same for its Hamiltonian).
//
// Why it matters: on data whose states live on very different scales X spans many decades
// (1e10 beside 1e-5); every backend is backward stable only normwise, so the small entries
// of X (and through them the gain) carry errors of eps ||X||, which no normwise residual
// sees. Balanced, X_s has entries of comparable size and normwise accuracy is entrywise.
#pragma once

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"
#include "kestrel/solvers/riccati.hpp"

namespace kestrel::solvers::detail {

// The diagonal of D (powers of 2) for the reduced data At, Gt, Qt (n x n). All ones when
// the data are already balanced to within the radix, or when n == 0.
Vector symplectic_balancing(const Matrix& At, const Matrix& Gt, const Matrix& Qt);

// True when D differs from the identity by more than the threshold below which balancing
// is not worth a second normalization (a spread of at most 2^kBalanceMinSpreadBits).
bool balancing_is_worthwhile(const Vector& d);
inline constexpr int kBalanceMinSpreadBits = 4;

// The equation in the balanced coordinates x = D x_s (see above).
RiccatiProblem balanced_problem(const RiccatiProblem& problem, const Vector& d);

}  // namespace kestrel::solvers::detail
