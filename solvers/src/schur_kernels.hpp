// Private to kestrel_solvers: Schur factorizations and quasi-triangular kernels
// shared by the Sylvester, Lyapunov and (later) Riccati solvers. LAPACK stays
// behind this header so no public header includes lapacke.h.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::solvers::detail {

// A = U T U' with T upper quasi-triangular in LAPACK standard form (dgees).
struct RealSchur {
  Matrix T, U;
  ComplexVector eigenvalues;
  int info = 0;  // dgees INFO: > 0 means the QR algorithm failed
};
RealSchur real_schur(const Matrix& A);

// A = Z T Z^H with T upper triangular (zgees).
struct ComplexSchur {
  ComplexMatrix T, Z;
  int info = 0;
};
ComplexSchur complex_schur(const Matrix& A);

// First-order error bounds of selected eigenvalues of an upper quasi-triangular (Schur form)
// T: eps ||A||_1 / s_i with s_i = |y_i' x_i| (unit left/right eigenvectors) from dtrevc +
// dtrsna; LAPACK Users' Guide section 4.8.1 (EERRBD), norm1 = ||A||_1 of the matrix whose
// Schur form T is. Entries not selected are +inf; complex pairs take the bound of the pair
// (select either member). An eigenvalue with s_i = 0 gets +inf.
Vector eigenvalue_error_bounds(const Matrix& T, const std::vector<bool>& select, double norm1);

// First-order error bounds, in the chordal metric chord(a, b) = |a - b| / sqrt((1 + |a|^2)
// (1 + |b|^2)), of selected eigenvalues of a real generalized Schur form (S, T) (dgges):
// eps ||(A, B)||_F / s_i with s_i the reciprocal condition number of dtgsna (eigenvectors from
// dtgevc); LAPACK Users' Guide section 4.11.1.3. pencil_norm = ||(A, B)||_F of the pencil whose
// Schur form (S, T) is. Complex pairs as in eigenvalue_error_bounds; s_i = 0 gives +inf.
Vector generalized_eigenvalue_error_bounds(const Matrix& S, const Matrix& T,
                                           const std::vector<bool>& select, double pencil_norm);

// Chordal distance of the eigenvalue (alpha_re + i alpha_im) / beta (beta >= 0, as dgges
// returns it; beta = 0 is infinite) from the imaginary axis (unit_circle false) or the unit
// circle: both are great circles of the Riemann sphere (the axis through infinity).
double chordal_boundary_distance(double alpha_re, double alpha_im, double beta, bool unit_circle);

// Diagonal balancing A <- D^-1 A D (dgebal, scaling only, no permutation); returns ||A||_1
// of the balanced matrix.
double balance_in_place(Matrix& A);

// The same balancing, returning the diagonal of D (powers of 2, so D^-1 A D is exact).
Vector balance_scaling(Matrix& A);

// Start index of each diagonal block of an upper quasi-triangular T, plus n at the end.
std::vector<Index> diagonal_blocks(const Matrix& T);

// dtrsyl3: op(TA) Y + Y op(TB) = scale C for quasi-triangular TA, TB; Y overwrites C.
// trans_a/trans_b are 'N' or 'T'. Returns scale (<= 1); info = 1 when LAPACK had to
// perturb nearly common eigenvalues of -op(TA) and op(TB).
double triangular_sylvester(char trans_a, char trans_b, const Matrix& TA, const Matrix& TB,
                            Matrix& C, int& info);

// Stein kernel T1' Y T2 - Y = R (Kitagawa/Barraud column recursion); R is overwritten
// by Y. T1 (m x m) and T2 (n x n) are upper quasi-triangular. Returns false when a
// diagonal block system was singular to working precision and had to be perturbed.
bool triangular_stein_transposed(const Matrix& T1, const Matrix& T2, Matrix& R);

// The same kernel for T Y T' - Y = R (T upper quasi-triangular), by the flip P T' P.
bool triangular_stein_standard(const Matrix& T, Matrix& R);

// Hager/Higham 1-norm estimate of a linear operator on rows x cols matrices, given
// apply(V, adjoint) that overwrites V by Op(V) or Op^T(V) (LAPACK dlacn2).
double estimate_operator_norm1(Index rows, Index cols,
                               const std::function<void(Matrix&, bool)>& apply);

// Seconds since an arbitrary epoch (steady clock), for result timings.
double now_seconds();

}  // namespace kestrel::solvers::detail
