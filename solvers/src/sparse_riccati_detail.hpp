// Pieces shared by the low-rank CARE solvers (sparse_riccati.cpp: RADI and the driver;
// sparse_newton_adi.cpp: Newton-ADI; sparse_eigs.cpp: the closed-loop certificate).
#pragma once

#include <string>
#include <vector>

#include "kestrel/solvers/sparse_riccati.hpp"

namespace kestrel::solvers::sparse_detail {

std::string num(double v);  // 3 significant digits, for messages

// The problem with E made explicit (identity when empty) and the products the solvers need.
struct Data {
  const SparseRiccatiProblem& p;
  SparseMatrix E;
  Index n, m, q;  // q: rows of C
  bool has_e;

  explicit Data(const SparseRiccatiProblem& problem);
  template <typename M>
  M e_transpose_times(const M& V) const {
    return has_e ? M(E.transpose() * V) : V;
  }
};

// A real factor F (n x r, r <= columns of G) with F F' = G G' to a relative tolerance (on the
// eigenvalues of G G'): thin QR, then the eigendecomposition of the small R R'.
Matrix compress(const Matrix& G, double relative_tolerance);
// An orthonormal basis of the columns of G, dropping directions they barely span.
Matrix orthonormal_basis(const Matrix& G);

// Shifts from the closed loop A_k = A - B Kt' (Kt = E'XB, n x m) projected onto span(U)
// (orthonormal). R: the residual factor (for the Hamiltonian strategy). Only one member of each
// conjugate pair is listed (Im > 0); an empty list when none was found.
std::vector<Complex> projected_shifts(const Data& d, const Matrix& U, const Matrix& Kt,
                                      const Matrix& R, ShiftStrategy strategy);

// Penzl's min-max heuristic (Penzl 1999, SIAM J. Sci. Comput. 21:1401) on a set of stable
// candidate shifts (one per conjugate pair, Im >= 0): up to `count` shifts, pairs counting two,
// chosen greedily to make max over the candidates of |prod (z - p)/(z + p)| small.
std::vector<Complex> penzl_selection(const std::vector<Complex>& candidates, int count);

// -max Re lambda(A - B K, E) (K: m x n): dense QZ up to options.stability_check_max_n, shift-
// invert Arnoldi (ARPACK) on the KLU factorization above. *how names the method used; NaN
// with the reason in *how when it could not be computed.
double closed_loop_margin(const Data& d, const SparsePencil& pencil, const Matrix& K,
                          const SparseRiccatiOptions& options, std::string* how);

void solve_newton_adi(const Data& d, const SparsePencil& pencil,
                      const SparseRiccatiOptions& options, SparseRiccatiResult& r);

}  // namespace kestrel::solvers::sparse_detail
