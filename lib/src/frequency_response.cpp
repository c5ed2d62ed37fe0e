#include "kestrel/lti/frequency_response.hpp"

#include <lapacke.h>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "power_of_two_scaling.hpp"

namespace kestrel::lti {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// |re| + |im|: the cheap modulus LAPACK uses for pivot comparisons.
inline double abs1(Complex z) { return std::abs(z.real()) + std::abs(z.imag()); }

lapack_int to_lapack(Index value) { return static_cast<lapack_int>(value); }

// |z| by the plain formula, falling back to hypot only where z*z' could over- or underflow.
inline double modulus(Complex z) {
  const double squared = z.real() * z.real() + z.imag() * z.imag();
  if (squared > 1e-290 && squared < 1e290) return std::sqrt(squared);
  return std::hypot(z.real(), z.imag());
}

// 1 / u without overflow in |u|^2 (u != 0).
inline Complex reciprocal(Complex u) {
  const double scale = std::max(std::abs(u.real()), std::abs(u.imag()));
  const double a = u.real() / scale, b = u.imag() / scale;
  const double d = (a * a + b * b) * scale;
  return {a / d, -b / d};
}

// Hot loops on split real/imaginary arrays: every operation is a real, unit-stride loop the
// compiler vectorizes, built twice (AVX2 and baseline x86-64) and picked at load time.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define KESTREL_HOT [[gnu::target_clones("avx2", "default")]]
#else
#define KESTREL_HOT
#endif

// Row k + 1 of the elimination without a swap: y = -h - l x on [begin, end).
KESTREL_HOT void eliminate_below(double lr, double li, const double* __restrict xr,
                                 const double* __restrict xi, const double* __restrict h,
                                 double* __restrict yr, double* __restrict yi, Index begin,
                                 Index end) {
  for (Index j = begin; j < end; ++j) {
    yr[j] = -h[j] - (lr * xr[j] - li * xi[j]);
    yi[j] = -(lr * xi[j] + li * xr[j]);
  }
}

// With a swap the pivot row is the real row -h: y = x + l h, then x = -h.
KESTREL_HOT void eliminate_swapped(double lr, double li, double* __restrict xr,
                                   double* __restrict xi, const double* __restrict h,
                                   double* __restrict yr, double* __restrict yi, Index begin,
                                   Index end) {
  for (Index j = begin; j < end; ++j) {
    yr[j] = xr[j] + lr * h[j];
    yi[j] = xi[j] + li * h[j];
    xr[j] = -h[j];
    xi[j] = 0.0;
  }
}

// sum_j u_j x_j on [begin, end), u = ur + i ui, x = xr + i xi.
Complex dot_scalar(const double* ur, const double* ui, const double* xr, const double* xi,
                   Index begin, Index end) {
  double re = 0.0, im = 0.0;
  for (Index j = begin; j < end; ++j) {
    re += ur[j] * xr[j] - ui[j] * xi[j];
    im += ur[j] * xi[j] + ui[j] * xr[j];
  }
  return {re, im};
}

#if defined(__x86_64__) && defined(__GNUC__)
// __builtin_cpu_init first: these pointers are set during static initialization.
bool cpu_has(bool fma) {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && (!fma || __builtin_cpu_supports("fma"));
}

// The same with AVX2, two independent 4-wide accumulator pairs (the compiler will not split a
// floating-point reduction by itself).
[[gnu::target("avx2")]] Complex dot_avx2(const double* ur, const double* ui, const double* xr,
                                         const double* xi, Index begin, Index end) {
  __m256d re0 = _mm256_setzero_pd(), im0 = _mm256_setzero_pd();
  __m256d re1 = _mm256_setzero_pd(), im1 = _mm256_setzero_pd();
  Index j = begin;
  for (; j + 8 <= end; j += 8) {
    const __m256d a0 = _mm256_loadu_pd(ur + j), b0 = _mm256_loadu_pd(ui + j);
    const __m256d c0 = _mm256_loadu_pd(xr + j), d0 = _mm256_loadu_pd(xi + j);
    const __m256d a1 = _mm256_loadu_pd(ur + j + 4), b1 = _mm256_loadu_pd(ui + j + 4);
    const __m256d c1 = _mm256_loadu_pd(xr + j + 4), d1 = _mm256_loadu_pd(xi + j + 4);
    re0 = _mm256_add_pd(re0, _mm256_sub_pd(_mm256_mul_pd(a0, c0), _mm256_mul_pd(b0, d0)));
    im0 = _mm256_add_pd(im0, _mm256_add_pd(_mm256_mul_pd(a0, d0), _mm256_mul_pd(b0, c0)));
    re1 = _mm256_add_pd(re1, _mm256_sub_pd(_mm256_mul_pd(a1, c1), _mm256_mul_pd(b1, d1)));
    im1 = _mm256_add_pd(im1, _mm256_add_pd(_mm256_mul_pd(a1, d1), _mm256_mul_pd(b1, c1)));
  }
  alignas(32) double re[4], im[4];
  _mm256_store_pd(re, _mm256_add_pd(re0, re1));
  _mm256_store_pd(im, _mm256_add_pd(im0, im1));
  const Complex tail = dot_scalar(ur, ui, xr, xi, j, end);
  return {(re[0] + re[1]) + (re[2] + re[3]) + tail.real(),
          (im[0] + im[1]) + (im[2] + im[3]) + tail.imag()};
}

// Three right-hand sides at once: u is loaded once per block (the back substitution reads each
// row of U for every column of X).
[[gnu::target("avx2,fma")]] void dot3_avx2(const double* ur, const double* ui,
                                           const double* const* xr, const double* const* xi,
                                           Index begin, Index end, Complex* out) {
  __m256d re[3], im[3];
  for (int r = 0; r < 3; ++r) re[r] = im[r] = _mm256_setzero_pd();
  Index j = begin;
  for (; j + 4 <= end; j += 4) {
    const __m256d a = _mm256_loadu_pd(ur + j), b = _mm256_loadu_pd(ui + j);
    for (int r = 0; r < 3; ++r) {
      const __m256d c = _mm256_loadu_pd(xr[r] + j), d = _mm256_loadu_pd(xi[r] + j);
      re[r] = _mm256_fmadd_pd(a, c, _mm256_fnmadd_pd(b, d, re[r]));  // re += a c - b d
      im[r] = _mm256_fmadd_pd(a, d, _mm256_fmadd_pd(b, c, im[r]));   // im += a d + b c
    }
  }
  for (int r = 0; r < 3; ++r) {
    alignas(32) double sr[4], si[4];
    _mm256_store_pd(sr, re[r]);
    _mm256_store_pd(si, im[r]);
    const Complex tail = dot_scalar(ur, ui, xr[r], xi[r], j, end);
    out[r] = {(sr[0] + sr[1]) + (sr[2] + sr[3]) + tail.real(),
              (si[0] + si[1]) + (si[2] + si[3]) + tail.imag()};
  }
}

void dot3_scalar(const double* ur, const double* ui, const double* const* xr,
                 const double* const* xi, Index begin, Index end, Complex* out) {
  for (int r = 0; r < 3; ++r) out[r] = dot_scalar(ur, ui, xr[r], xi[r], begin, end);
}

using Dot3Kernel = void (*)(const double*, const double*, const double* const*,
                            const double* const*, Index, Index, Complex*);
const Dot3Kernel dot3 = cpu_has(true) ? dot3_avx2 : dot3_scalar;

using DotKernel = Complex (*)(const double*, const double*, const double*, const double*, Index,
                              Index);
const DotKernel dot = cpu_has(false) ? dot_avx2 : dot_scalar;
#else
constexpr auto dot = dot_scalar;
constexpr auto dot3 = dot3_scalar;
#endif

}  // namespace

FrequencyResponseEvaluator::FrequencyResponseEvaluator(const StateSpace& sys, bool balance)
    : n_(sys.num_states()), m_(sys.num_inputs()), p_(sys.num_outputs()), D_(sys.D()) {
  Matrix A = sys.A();
  // B and C to unit entries (exact); G = D + 2^gain_exponent_ C' (s' I - H')^-1 B' below.
  const int b = max_exponent(sys.B()), c = max_exponent(sys.C());
  Matrix B = scaled_by_power_of_two(sys.B(), -b);
  Matrix C = scaled_by_power_of_two(sys.C(), -c);
  if (n_ > 0) {
    const lapack_int n = to_lapack(n_);
    lapack_int ilo = 1, ihi = n;
    Vector scale(n_);
    LAPACKE_dgebal(LAPACK_COL_MAJOR, balance ? 'B' : 'N', n, A.data(), n, &ilo, &ihi, scale.data());
    if (balance) {
      // A_bal = T^-1 A T with T = P D (dgebak applied to I); each column of T has one nonzero,
      // T e_j = d_j e_r, so B_bal(j, :) = B(r, :) / d_j and C_bal(:, j) = d_j C(:, r).
      Matrix T = Matrix::Identity(n_, n_);
      LAPACKE_dgebak(LAPACK_COL_MAJOR, 'B', 'R', n, ilo, ihi, scale.data(), n, T.data(), n);
      Matrix Bb(n_, m_), Cb(p_, n_);
      for (Index j = 0; j < n_; ++j) {
        Index r = 0;
        while (T(r, j) == 0.0) ++r;
        Bb.row(j) = B.row(r) / T(r, j);
        Cb.col(j) = C.col(r) * T(r, j);
      }
      B = std::move(Bb);
      C = std::move(Cb);
    }
    // A_bal = Q H Q'; B~ = Q' B_bal, C~ = C_bal Q (Householder reflectors applied, Q not formed).
    Vector tau(std::max<Index>(n_ - 1, 1));
    LAPACKE_dgehrd(LAPACK_COL_MAJOR, n, ilo, ihi, A.data(), n, tau.data());
    if (m_ > 0) {
      LAPACKE_dormhr(LAPACK_COL_MAJOR, 'L', 'T', n, to_lapack(m_), ilo, ihi, A.data(), n,
                     tau.data(), B.data(), n);
    }
    if (p_ > 0) {
      LAPACKE_dormhr(LAPACK_COL_MAJOR, 'R', 'N', to_lapack(p_), n, ilo, ihi, A.data(), n,
                     tau.data(), C.data(), to_lapack(p_));
    }
    for (Index j = 0; j < n_; ++j)
      for (Index i = j + 2; i < n_; ++i) A(i, j) = 0.0;
    // H' = H / 2^k with its largest entry of order 1 (unless that would push the smallest
    // nonzero one out of the normal range), s' = s / 2^k per point: sI - H = 2^k (s'I - H').
    // Unscaled, A = -1e308 at w = 1e308 gave 1 / (s - a) = 0 (|s - a|^2 overflowed).
    frequency_exponent_ = std::min(
        max_exponent(A), min_nonzero_exponent(A) - (std::numeric_limits<double>::min_exponent - 1));
    A = scaled_by_power_of_two(A, -frequency_exponent_);
  }
  gain_exponent_ = b + c - frequency_exponent_;
  H_ = std::move(A);
  Ht_ = H_.transpose();
  offdiag_rowsum_ = H_.cwiseAbs().rowwise().sum() - H_.diagonal().cwiseAbs();
  Br_ = B;
  Ct_ = C.transpose();
  Ur_.resize(n_, n_);
  Ui_.resize(n_, n_);
  Xr_.resize(n_, m_ + 1);
  Xi_.resize(n_, m_ + 1);
  dot_sums_.resize(m_ + 1);
  multiplier_.resize(n_);
  inverse_pivot_.resize(n_);
  estimator_rhs_.resize(n_);
  swapped_.assign(static_cast<std::size_t>(n_), 0);
}

double FrequencyResponseEvaluator::factor(Complex s) {
  const Index n = n_;
  // ||sI - H||_inf from the precomputed off-diagonal row sums.
  double anorm = 0.0;
  for (Index i = 0; i < n; ++i) anorm = std::max(anorm, offdiag_rowsum_(i) + modulus(s - H_(i, i)));
  pivot_floor_ = kEps * (anorm > 0.0 ? anorm : 1.0);
  exactly_singular_ = false;
  // row_norm: sum of |U(k, j)|, j > k, for the pivot's own row (computed only when needed).
  auto fix_pivot = [this](double& re, double& im, const auto& row_norm) {
    if (re == 0.0 && im == 0.0) exactly_singular_ = true;
    const double size = std::abs(re) + std::abs(im);
    if (size >= pivot_floor_) return;
    // Below eps ||sI - H|| but above the rounding of its own row: resolved (a graded matrix,
    // H = diag(-1, -1e-300), keeps its tiny pivot to full relative accuracy).
    const double floor = std::min(pivot_floor_, kEps * (size + row_norm()));
    if (size > 0.0 && size >= floor) return;
    const double target = floor > 0.0 ? floor : pivot_floor_;
    if (size > 0.0) {
      re *= target / size;
      im *= target / size;
    } else {
      re = target;
    }
  };
  const auto sum_abs = [n](const double* re, const double* im, Index begin) {
    double sum = 0.0;
    for (Index j = begin; j < n; ++j) sum += std::abs(re[j]) + (im ? std::abs(im[j]) : 0.0);
    return sum;
  };

  // Gaussian elimination on M = sI - H; row i of M is column i of (Ur_, Ui_). In a Hessenberg
  // matrix only row k + 1 has an entry below u_kk, so partial pivoting compares two rows, and
  // row k + 1 is formed from H (real) in the same pass that eliminates it: O(n^2) in all.
  double* r0 = Ur_.col(0).data();
  double* i0 = Ui_.col(0).data();
  const double* h0 = Ht_.col(0).data();
  for (Index j = 0; j < n; ++j) {
    r0[j] = -h0[j];
    i0[j] = 0.0;
  }
  r0[0] += s.real();
  i0[0] += s.imag();
  for (Index k = 0; k + 1 < n; ++k) {
    double* xr = Ur_.col(k).data();
    double* xi = Ui_.col(k).data();
    double* yr = Ur_.col(k + 1).data();
    double* yi = Ui_.col(k + 1).data();
    const double* h = Ht_.col(k + 1).data();  // h[j] = H(k + 1, j)
    const double below = -h[k];               // M(k + 1, k)
    const Complex diagonal = s - h[k + 1];    // M(k + 1, k + 1)
    const bool swap = std::abs(below) > std::abs(xr[k]) + std::abs(xi[k]);
    swapped_[static_cast<std::size_t>(k)] = swap ? 1 : 0;
    Complex l;
    if (!swap) {
      fix_pivot(xr[k], xi[k], [&] { return sum_abs(xr, xi, k + 1); });
      l = below * reciprocal(Complex(xr[k], xi[k]));
      const Complex next = diagonal - l * Complex(xr[k + 1], xi[k + 1]);
      yr[k + 1] = next.real();
      yi[k + 1] = next.imag();
      eliminate_below(l.real(), l.imag(), xr, xi, h, yr, yi, k + 2, n);
    } else {
      const Complex old_pivot(xr[k], xi[k]), old_next(xr[k + 1], xi[k + 1]);
      xr[k] = below;
      xi[k] = 0.0;
      // The pivot row is row k + 1 of sI - H: (-h[k], s - h[k + 1], -h[k + 2], ...).
      fix_pivot(xr[k], xi[k], [&] { return modulus(diagonal) + sum_abs(h, nullptr, k + 2); });
      l = old_pivot * reciprocal(Complex(xr[k], xi[k]));
      xr[k + 1] = diagonal.real();
      xi[k + 1] = diagonal.imag();
      const Complex next = old_next - l * diagonal;
      yr[k + 1] = next.real();
      yi[k + 1] = next.imag();
      eliminate_swapped(l.real(), l.imag(), xr, xi, h, yr, yi, k + 2, n);
    }
    multiplier_(k) = l;
  }
  fix_pivot(Ur_(n - 1, n - 1), Ui_(n - 1, n - 1), [] { return 0.0; });
  for (Index i = 0; i < n; ++i) inverse_pivot_(i) = reciprocal(Complex(Ur_(i, i), Ui_(i, i)));
  return anorm;
}

double FrequencyResponseEvaluator::evaluate(Complex s, ComplexMatrix& G) {
  if (G.rows() != p_ || G.cols() != m_) G.resize(p_, m_);
  if (n_ == 0) {
    G = D_.cast<Complex>();
    return 1.0;
  }
  const Index n = n_, m = m_;
  s = {std::ldexp(s.real(), -frequency_exponent_), std::ldexp(s.imag(), -frequency_exponent_)};
  if (!std::isfinite(s.real()) || !std::isfinite(s.imag())) {
    // |s| / 2^k > 1.8e308: s is too far above the scale of A for one scaled LU.
    throw_invalid("s", "|s| / ||A|| exceeds the double range (|s| 2^-" +
                           std::to_string(frequency_exponent_) +
                           " overflows); the response is C B / s to working precision there");
  }
  const double anorm = factor(s);
  // Columns 0..m-1 of X = Xr_ + i Xi_: (sI - H)^-1 B~. Column m: the estimator y = U^-1 d, |d_i| =
  // 1 chosen during the back substitution so that |y_i| grows as fast as possible (Cline, Moler,
  // Stewart and Wilkinson 1979); then ||M^-1||_inf >= ||y||_inf / ||E^-1 d||_inf, M = E^-1 U.
  Xr_.leftCols(m) = Br_;
  Xi_.leftCols(m).setZero();
  Xr_.col(m).setZero();
  Xi_.col(m).setZero();
  for (Index k = 0; k + 1 < n; ++k) {
    if (swapped_[static_cast<std::size_t>(k)]) {
      Xr_.row(k).head(m).swap(Xr_.row(k + 1).head(m));
      Xi_.row(k).head(m).swap(Xi_.row(k + 1).head(m));
    }
    const double lr = multiplier_(k).real(), li = multiplier_(k).imag();
    for (Index r = 0; r < m; ++r) {
      const double xr = Xr_(k, r), xi = Xi_(k, r);
      Xr_(k + 1, r) -= lr * xr - li * xi;
      Xi_(k + 1, r) -= lr * xi + li * xr;
    }
  }
  Complex* sums = dot_sums_.data();
  for (Index i = n - 1; i >= 0; --i) {
    const double* ur = Ur_.col(i).data();  // ur[j] + i ui[j] = U(i, j)
    const double* ui = Ui_.col(i).data();
    Index r = 0;
    for (; r + 3 <= m + 1; r += 3) {
      const double* xr[3] = {Xr_.col(r).data(), Xr_.col(r + 1).data(), Xr_.col(r + 2).data()};
      const double* xi[3] = {Xi_.col(r).data(), Xi_.col(r + 1).data(), Xi_.col(r + 2).data()};
      dot3(ur, ui, xr, xi, i + 1, n, sums + r);
    }
    for (; r <= m; ++r) sums[r] = dot(ur, ui, Xr_.col(r).data(), Xi_.col(r).data(), i + 1, n);
    for (r = 0; r <= m; ++r) {
      Complex value = Complex(Xr_(i, r), Xi_(i, r)) - sums[r];
      if (r == m) {
        const double size = modulus(value);
        const Complex d = size > 0.0 ? value / size : Complex(1.0);
        estimator_rhs_(i) = d;
        value += d;
      }
      value *= inverse_pivot_(i);
      Xr_(i, r) = value.real();
      Xi_(i, r) = value.imag();
    }
  }
  // G = C~ X + D, C~ real: dot products, no temporaries.
  for (Index j = 0; j < m; ++j) {
    for (Index i = 0; i < p_; ++i) {
      const double re = Ct_.col(i).dot(Xr_.col(j)), im = Ct_.col(i).dot(Xi_.col(j));
      G(i, j) = gain_exponent_ == 0 ? Complex(D_(i, j) + re, im)
                                    : Complex(D_(i, j) + std::ldexp(re, gain_exponent_),
                                              std::ldexp(im, gain_exponent_));
    }
  }
  if (exactly_singular_ || anorm == 0.0) return 0.0;
  // b = E^-1 d = E_0^-1 ... E_{n-2}^-1 d, E_k^-1 = P_k L_k^-1.
  for (Index k = n - 2; k >= 0; --k) {
    estimator_rhs_(k + 1) += multiplier_(k) * estimator_rhs_(k);
    if (swapped_[static_cast<std::size_t>(k)]) std::swap(estimator_rhs_(k), estimator_rhs_(k + 1));
  }
  const double b_norm = estimator_rhs_.cwiseAbs().maxCoeff();
  // hypot: |y_i|^2 underflows for |y_i| < 1e-154 (|s| far above ||H||).
  double y_norm = 0.0;
  for (Index i = 0; i < n; ++i) y_norm = std::max(y_norm, std::hypot(Xr_(i, m), Xi_(i, m)));
  const double inverse_norm = y_norm / b_norm;
  if (!(inverse_norm > 0.0) || !std::isfinite(inverse_norm)) return 0.0;
  return std::clamp(1.0 / (anorm * inverse_norm), 0.0, 1.0);
}

Matrix FrequencyResponseEvaluator::hessenberg() const {
  return scaled_by_power_of_two(H_, frequency_exponent_);
}

FrequencyResponse frequency_response(const StateSpace& sys, const Vector& w,
                                     const FrequencyResponseOptions& options) {
  if (!std::isfinite(options.near_pole_rcond) || options.near_pole_rcond < 0.0 ||
      options.near_pole_rcond > 1.0) {
    std::ostringstream os;
    os << "expected a value in [0, 1], got " << options.near_pole_rcond;
    throw_invalid("options.near_pole_rcond", os.str());
  }
  if (w.size() == 0) throw_invalid("w", "expected at least 1 frequency, got 0");
  require_frequency_grid(w, "w");
  FrequencyResponseEvaluator evaluator(sys, options.balance);
  const Index nw = w.size();
  std::vector<ComplexMatrix> response(static_cast<std::size_t>(nw));
  Vector rcond(nw);
  std::vector<bool> near_pole(static_cast<std::size_t>(nw));
  ComplexMatrix G;
  for (Index k = 0; k < nw; ++k) {
    const Complex s =
        sys.is_discrete() ? std::polar(1.0, w(k) * sys.sample_time()) : Complex(0.0, w(k));
    rcond(k) = evaluator.evaluate(s, G);
    if (!G.allFinite()) {
      // The true response is beyond the double range (the evaluation itself is scaled).
      Index row = 0, col = 0;
      for (Index j = 0; j < G.cols(); ++j)
        for (Index i = 0; i < G.rows(); ++i)
          if (!std::isfinite(std::abs(G(i, j)))) row = i, col = j;
      std::ostringstream os;
      os << "H(" << row << ", " << col << ") at w = " << format_double(w(k))
         << " rad/s overflows a double (largest 1.8e308)";
      throw_invalid("sys", os.str());
    }
    near_pole[static_cast<std::size_t>(k)] = rcond(k) < options.near_pole_rcond;
    response[static_cast<std::size_t>(k)] = G;
  }
  FrequencyResponseChannels channels;
  channels.input_names = sys.input_names();
  channels.output_names = sys.output_names();
  FrequencyResponse result(w, std::move(response), {}, std::move(channels));
  result.set_model_diagnostics(std::move(rcond), std::move(near_pole));
  return result;
}

Vector log_frequency_grid(double w_min, double w_max, Index count) {
  if (!std::isfinite(w_min) || w_min <= 0.0) {
    throw_invalid("w_min", "expected a finite value > 0, got " + format_double(w_min));
  }
  if (!std::isfinite(w_max) || w_max <= w_min) {
    throw_invalid("w_max", "expected a finite value > w_min = " + format_double(w_min) + ", got " +
                               format_double(w_max));
  }
  if (count < 2) throw_invalid("count", "expected at least 2, got " + std::to_string(count));
  const double a = std::log10(w_min), b = std::log10(w_max);
  Vector w(count);
  for (Index k = 0; k < count; ++k)
    w(k) = std::pow(10.0, a + (b - a) * static_cast<double>(k) / static_cast<double>(count - 1));
  w(0) = w_min;
  w(count - 1) = w_max;
  for (Index k = 1; k < count; ++k) {
    if (!(w(k) > w(k - 1))) {
      throw_invalid("count", std::to_string(count) + " points do not fit strictly increasing in [" +
                                 format_double(w_min) + ", " + format_double(w_max) + "]");
    }
  }
  return w;
}

Vector default_frequency_grid(const StateSpace& sys, Index count) {
  if (count < 2) throw_invalid("count", "expected at least 2, got " + std::to_string(count));
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  if (!sys.is_static()) {
    const Eigen::EigenSolver<Matrix> eig(sys.A(), false);
    for (Index i = 0; i < eig.eigenvalues().size(); ++i) {
      const Complex lambda = eig.eigenvalues()(i);
      double natural = 0.0;
      if (sys.is_discrete()) {
        if (lambda == Complex(0.0)) continue;  // z = 0: a pure delay, no natural frequency
        natural = std::abs(std::log(lambda)) / sys.sample_time();
      } else {
        natural = std::abs(lambda);
      }
      if (!(natural > 0.0) || !std::isfinite(natural)) continue;
      lo = std::min(lo, natural);
      hi = std::max(hi, natural);
    }
  }
  double w_min = 1e-2, w_max = 1e2;
  if (hi > 0.0) {
    w_min = std::pow(10.0, std::floor(std::log10(lo)) - 1.0);
    w_max = std::pow(10.0, std::ceil(std::log10(hi)) + 1.0);
  }
  if (sys.is_discrete()) {
    w_max = std::numbers::pi / sys.sample_time();
    if (w_min >= w_max) w_min = w_max * 1e-3;
  }
  return log_frequency_grid(w_min, w_max, count);
}

BodeData bode(const FrequencyResponse& response) {
  const Index nw = response.num_frequencies();
  const Index p = response.num_outputs(), m = response.num_inputs();
  constexpr double kDegrees = 180.0 / std::numbers::pi;
  BodeData data;
  data.frequencies = response.frequencies();
  data.magnitude_db.resize(static_cast<std::size_t>(nw));
  data.phase_deg.resize(static_cast<std::size_t>(nw));
  Matrix previous_raw(p, m);
  for (Index k = 0; k < nw; ++k) {
    const ComplexMatrix& H = response.at(k);
    Matrix& magnitude = data.magnitude_db[static_cast<std::size_t>(k)];
    Matrix& phase = data.phase_deg[static_cast<std::size_t>(k)];
    magnitude.resize(p, m);
    phase.resize(p, m);
    for (Index j = 0; j < m; ++j) {
      for (Index i = 0; i < p; ++i) {
        magnitude(i, j) = 20.0 * std::log10(std::abs(H(i, j)));
        const double raw = std::arg(H(i, j)) * kDegrees;
        if (k == 0) {
          phase(i, j) = raw;
        } else {
          // Add the neighbour difference wrapped into (-180, 180].
          double step = std::remainder(raw - previous_raw(i, j), 360.0);
          if (step == -180.0) step = 180.0;
          phase(i, j) = data.phase_deg[static_cast<std::size_t>(k - 1)](i, j) + step;
        }
        previous_raw(i, j) = raw;
      }
    }
  }
  return data;
}

Matrix singular_values(const FrequencyResponse& response) {
  const Index nw = response.num_frequencies();
  const Index r = std::min(response.num_outputs(), response.num_inputs());
  Matrix sigma(r, nw);
  if (r == 0) return sigma;
  for (Index k = 0; k < nw; ++k) {
    const Eigen::JacobiSVD<ComplexMatrix> svd(response.at(k));
    sigma.col(k) = svd.singularValues();  // Eigen returns them descending
  }
  return sigma;
}

}  // namespace kestrel::lti
