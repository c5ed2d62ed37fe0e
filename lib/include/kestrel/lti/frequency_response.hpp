// Frequency response of a state-space model,
//
//   H(s) = C (sI - A)^-1 B + D,  s = jw (continuous) or s = exp(jw Ts) (discrete, w in rad/s),
//
// by the Hessenberg method (Laub 1981/1986, as in SLICOT TB05AD): balance A, reduce it once to
// upper Hessenberg form A = Q H Q', then per frequency one O(n^2) Hessenberg LU with
// adjacent-row partial pivoting and O(n^2 m) triangular solves, plus a one-solve LINPACK-style
// estimate of rcond(sI - H) (Cline-Moler-Stewart-Wilkinson 1979) that flags frequencies near poles.
#pragma once

#include <vector>

#include "kestrel/lti/frequency_response_data.hpp"
#include "kestrel/lti/state_space.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::lti {

struct FrequencyResponseOptions {
  // A frequency is flagged near_pole when rcond_inf(sI - H) < near_pole_rcond (in [0, 1]), H the
  // balanced Hessenberg form of A (see FrequencyResponseEvaluator::evaluate).
  double near_pole_rcond = 1e-12;
  // Diagonal/permutation balancing of A (LAPACK dgebal 'B') before the Hessenberg reduction.
  bool balance = true;
};

// The model/workspace split: the constructor balances and reduces A once (O(n^3)); evaluate()
// then costs O(n^2 (m + 1) + p n m) per point and allocates nothing.
class FrequencyResponseEvaluator {
 public:
  explicit FrequencyResponseEvaluator(const StateSpace& sys, bool balance = true);

  // G = C (sI - A)^-1 B + D at a complex point s (G is resized to p x m on first use).
  // Returns an estimate of rcond_inf(sI - H) = 1 / (||sI - H||_inf ||(sI - H)^-1||_inf) for the
  // balanced Hessenberg H (balancing changes the condition of sI - A, usually for the better):
  // 1 for n = 0, 0 when a pivot is exactly zero. ||(sI - H)^-1||_inf is estimated from below
  // by one extra triangular solve with adaptively chosen unit right-hand side (Cline, Moler,
  // Stewart, Wilkinson 1979), so the returned rcond is never below the true one (up to rounding)
  // and in practice within a small factor of it.
  // Pivots with |re| + |im| below both eps ||sI - H||_inf and eps times the 1-norm of their own
  // row of U (zero included) are replaced by the smaller floor (phase kept), so G is always
  // finite: it is the exact response for sI - H perturbed by at most that much in one entry,
  // which no backward-stable method can resolve anyway. (The row-wise floor keeps the tiny
  // pivots of graded matrices, e.g. H = diag(-1, -1e-300), exact.)
  double evaluate(Complex s, ComplexMatrix& G);

  Index num_states() const { return n_; }
  // Balanced Hessenberg data: H = Q' T^-1 A T Q, B~ = Q' T^-1 B, C~ = C T Q. Stored as
  // H / 2^k, B~ / 2^b, C~ / 2^c (entries of order 1, all exact) and evaluated at s / 2^k, so
  // that data and frequencies anywhere in the double range neither overflow nor underflow in
  // between; G is scaled back by 2^(b + c - k) at the end.
  Matrix hessenberg() const;

 private:
  // LU-factor M = sI - H into (Ur_, Ui_), returning ||M||_inf.
  double factor(Complex s);

  Index n_ = 0, m_ = 0, p_ = 0;
  int frequency_exponent_ = 0;  // k: H_ = H / 2^k
  int gain_exponent_ = 0;       // b + c - k
  Matrix H_;
  Matrix Ht_;  // H', so that row i of H is a contiguous column
  Matrix Br_;  // B~, n x m (real)
  Matrix Ct_;  // C~', n x p (real)
  Matrix D_;
  Vector offdiag_rowsum_;  // sum_{j != i} |H(i, j)|
  // LU factors of sI - H, transposed and split: U(i, j) = Ur_(j, i) + i Ui_(j, i).
  Matrix Ur_, Ui_;
  // n x (m + 1), split: the solutions (sI - H)^-1 B~ and the condition estimator's vector.
  Matrix Xr_, Xi_;
  ComplexVector multiplier_, inverse_pivot_, estimator_rhs_, dot_sums_;
  std::vector<unsigned char> swapped_;
  double pivot_floor_ = 0.0;
  bool exactly_singular_ = false;
};

// Evaluates H at every w (rad/s; finite, >= 0, strictly increasing because the result is a
// FrequencyResponse; any finite w works through FrequencyResponseEvaluator). The result carries
// rcond() and near_pole() per frequency and sys's signal names. n = 0 gives D everywhere.
FrequencyResponse frequency_response(const StateSpace& sys, const Vector& w,
                                     const FrequencyResponseOptions& options = {});

// count points logarithmically spaced from w_min to w_max (0 < w_min < w_max finite, count >= 2);
// the end points are exact.
Vector log_frequency_grid(double w_min, double w_max, Index count);

// A log grid covering the poles' natural frequencies (|lambda| continuous, |log lambda| / Ts
// discrete) with one decade of margin each side; discrete grids end at the Nyquist frequency
// pi/Ts. Without nonzero poles: 1e-2..1e2 rad/s (capped at pi/Ts). count >= 2.
Vector default_frequency_grid(const StateSpace& sys, Index count);

// Bode data per channel: magnitude_db[k](i, j) = 20 log10 |H_ij(w_k)| (-inf for an exact 0) and
// phase_deg[k](i, j) = arg H_ij(w_k) in degrees, unwrapped along frequency (jumps > 180 degrees
// between neighbours removed by multiples of 360; the first point lies in (-180, 180]).
struct BodeData {
  Vector frequencies;
  std::vector<Matrix> magnitude_db;
  std::vector<Matrix> phase_deg;
};
BodeData bode(const FrequencyResponse& response);

// Singular values per frequency (sigma plot): min(ny, nu) x nw, each column descending.
Matrix singular_values(const FrequencyResponse& response);

}  // namespace kestrel::lti
