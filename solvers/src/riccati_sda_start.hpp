// Private to kestrel_solvers: the start of the structure-preserving doubling (riccati_sda.cpp):
// the doubling's state, the low-rank factors of Gt and Qt it starts from, the Cayley shift and
// transform (CARE) and the DARE's start.
#pragma once

#include "dense_kernels.hpp"
#include "riccati_backends.hpp"

namespace kestrel::solvers::detail {

// The doubling iteration from (A, G, H); H converges to Y. While `g_factored`, G is empty
// and g holds it; likewise H and h. While `a_factored` (late, with G and H dense), A is empty
// and A = AQ AR (AQ n x r orthonormal, AR r x n).
struct Doubling {
  Matrix A, G, H;
  SymmetricFactor g, h;
  Matrix AQ, AR;
  bool g_factored = false, h_factored = false, a_factored = false;
  // The share of columns the last recompression of g (h) kept: it predicts the next one's.
  double g_kept = 1.0, h_kept = 1.0;
};

// Factored steps pay off while the rank r of G (H) stays at most n / 4 (r at most doubles).
inline bool keep_factored(Index rank, Index n) { return 4 * rank <= n; }

// Y -> H Y, Y -> F M F' Y and Y -> U S U' Y, as the partners of compress_symmetric (the
// arguments must outlive the function returned).
SymmetricApply apply_of(const Matrix& H);
SymmetricApply apply_of(const Matrix& F, const Matrix& M);
SymmetricApply apply_of(const SymmetricFactor& f);

// Gt = Bt R^-1 Bt' of the reduced form (Bt = E^-1 B) when m is small enough to start the
// doubling with G factored; `usable` is false in the G form and for m > n / 4.
struct InputFactor {
  Matrix Bt, Rinv;
  bool usable = false;
};
InputFactor input_factor(const RiccatiData& d);

// Qt = L L' when G starts factored and Qt is positive semidefinite of rank at most n / 4:
// H then starts factored too. `usable` is false otherwise (an indefinite or high-rank Qt
// keeps H dense).
struct StateFactor {
  Matrix L;
  bool usable = false;
};
StateFactor state_factor(const RiccatiData& d, const InputFactor& input);

// The Cayley shift gamma for the CARE (see riccati_sda_start.cpp for the bounds it uses).
double initial_shift(const RiccatiData& d, const InputFactor& input, const StateFactor& state);

// The Cayley-transformed CARE with shift gamma into s, G and H factored where the factors are
// usable; false when At - gamma I or V is too ill conditioned for the transform to keep its
// digits.
bool cayley_transform(const RiccatiData& d, double gamma, const InputFactor& input,
                      const StateFactor& state, Doubling& s);

// The DARE's doubling starts from (At, Gt, Qt), factored where the factors are usable.
void dare_start(const RiccatiData& d, const InputFactor& input, const StateFactor& state,
                Doubling& s);

}  // namespace kestrel::solvers::detail
