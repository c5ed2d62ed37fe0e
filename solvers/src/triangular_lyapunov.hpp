// Private to kestrel_solvers: the quasi-triangular Lyapunov equation with a symmetric
// right-hand side, as Bartels-Stewart leaves it after the Schur form of A.
#pragma once

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::solvers::detail {

// Solves T'X + X T = scale C (transposed = true) or T X + X T' = scale C (false) for
// symmetric C and X, T upper quasi-triangular in LAPACK standard form; X overwrites C and
// the scale (<= 1, as dtrsyl3 returns it) is returned; info = 1 when nearly opposite
// eigenvalues were perturbed.
//
// Recursive blocked (Jonsson & Kagstrom 2002): with T = [T11 T12; 0 T22] split between
// diagonal blocks, the transposed form solves X11 from T11, then the off-diagonal block
// T11'X12 + X12 T22 = C12 - X11 T12 (dtrsyl3), then X22 from T22 with
// C22 - T12'X12 - X12'T12 (dsyr2k). Symmetry halves the work of one dtrsyl3 on the whole
// matrix, and most of the rest is level-3 BLAS: about 2x faster at n = 400. Should any block
// need scale < 1 or a perturbation, the whole equation is solved by one dtrsyl3 instead, so
// the scale and info contract is dtrsyl3's.
double triangular_lyapunov(bool transposed, const Matrix& T, Matrix& C, int& info);

}  // namespace kestrel::solvers::detail
