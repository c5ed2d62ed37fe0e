#include "kestrel/lti/hinf_norm.hpp"

#include <lapacke.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/level_crossings.hpp"
#include "power_of_two_scaling.hpp"

namespace kestrel::lti {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Relative distance to the boundary below which a pencil eigenvalue is a candidate
// boundary eigenvalue. Simple boundary eigenvalues move off it by O(eps cond); close
// pairs (gamma just below a peak) by O(sqrt(eps)) only when gamma is within O(eps) of
// the peak. False candidates are harmless (one more evaluation each).
constexpr double kBoundaryTolerance = 1e-6;
// How many of the most lightly damped poles give an initial test frequency.
constexpr std::size_t kMaxPoleTests = 6;
// Reduced pencils with rcond(Er) at least this are solved as Er^-1 Mr (see below).
constexpr double kStandardFormRcond = 1e-4;

std::string fmt(double value) { return format_double(value); }

std::string fmt(Complex value) {
  std::ostringstream out;
  out << format_double(value.real()) << (value.imag() < 0 ? " - " : " + ")
      << format_double(std::abs(value.imag())) << "j";
  return out.str();
}

// Point of the boundary for a frequency: jw (continuous) or e^{j w Ts} (discrete).
Complex boundary_point(double frequency, double sample_time) {
  if (sample_time > 0.0) return std::polar(1.0, frequency * sample_time);
  return {0.0, frequency};
}

// sigma_max(C (sI - A)^-1 B + D) by a complex LU of (sI - A). Also returns the LU's
// reciprocal condition estimate through rcond when given.
double sigma_max_lu(const StateSpace& g, Complex s, double* rcond = nullptr) {
  const Index n = g.num_states();
  ComplexMatrix H = g.D().cast<Complex>();
  if (n > 0) {
    const ComplexMatrix R = s * ComplexMatrix::Identity(n, n) - g.A().cast<Complex>();
    const Eigen::PartialPivLU<ComplexMatrix> lu(R);
    if (rcond != nullptr) *rcond = lu.rcond();
    H.noalias() += g.C().cast<Complex>() * lu.solve(g.B().cast<Complex>());
  } else if (rcond != nullptr) {
    *rcond = 1.0;
  }
  if (H.size() == 0) return 0.0;
  return Eigen::JacobiSVD<ComplexMatrix>(H).singularValues()(0);
}

// The same quantity by a different route (column-pivoted Householder QR and BDCSVD),
// used to check the returned lower bound.
double sigma_max_qr(const StateSpace& g, Complex s) {
  const Index n = g.num_states();
  ComplexMatrix H = g.D().cast<Complex>();
  if (n > 0) {
    const ComplexMatrix R = s * ComplexMatrix::Identity(n, n) - g.A().cast<Complex>();
    H.noalias() += g.C().cast<Complex>() *
                   Eigen::ColPivHouseholderQR<ComplexMatrix>(R).solve(g.B().cast<Complex>());
  }
  if (H.size() == 0) return 0.0;
  return Eigen::BDCSVD<ComplexMatrix>(H).singularValues()(0);
}

double sigma_max_real(const Matrix& D) {
  if (D.size() == 0) return 0.0;
  return Eigen::JacobiSVD<Matrix>(D).singularValues()(0);
}

// Frequencies (rad/s, >= 0) where gamma is a singular value of G on the boundary:
// eigenvalues of the level-gamma pencil (header) near the imaginary axis / unit circle.
// Returns false if LAPACK failed.
bool boundary_frequencies(const StateSpace& g, double gamma, double a_scale,
                          std::vector<double>& frequencies, bool& used_qz) {
  frequencies.clear();
  used_qz = false;
  const Index n = g.num_states(), m = g.num_inputs(), p = g.num_outputs();
  const Index nn = 2 * n, size = nn + m + p;
  const bool discrete = g.is_discrete();
  const double root = std::sqrt(gamma);
  const Matrix Bs = g.B() / root, Cs = g.C() / root, Ds = g.D() / gamma;
  const Matrix& A = g.A();

  Matrix M = Matrix::Zero(size, size), E = Matrix::Zero(size, nn);
  // Column blocks: x [0, n), z or q [n, 2n), u [2n, 2n + m), v [2n + m, size).
  const Index cx = 0, cz = n, cu = nn, cv = nn + m;
  // Row blocks: x [0, n), z [n, 2n), y = Cs x + Ds u - v [2n, 2n + p), the rest m rows.
  const Index ry = nn, rw = nn + p;
  M.block(0, cx, n, n) = A;
  M.block(0, cu, n, m) = Bs;
  E.block(0, cx, n, n).setIdentity();
  M.block(ry, cx, p, n) = Cs;
  M.block(ry, cu, p, m) = Ds;
  M.block(ry, cv, p, p) = -Matrix::Identity(p, p);
  if (!discrete) {
    M.block(n, cz, n, n) = -A.transpose();
    M.block(n, cv, n, p) = -Cs.transpose();
    E.block(n, cz, n, n).setIdentity();
    M.block(rw, cz, m, n) = Bs.transpose();
    M.block(rw, cu, m, m) = -Matrix::Identity(m, m);
    M.block(rw, cv, m, p) = Ds.transpose();
  } else {
    M.block(n, cz, n, n).setIdentity();
    M.block(n, cv, n, p) = -Cs.transpose();
    E.block(n, cz, n, n) = A.transpose();
    E.block(rw, cz, m, n) = Bs.transpose();
    M.block(rw, cu, m, m).setIdentity();
    M.block(rw, cv, m, p) = -Ds.transpose();
  }

  // Q' [M_u M_v] = [R; 0]: the last 2n rows of Q' [M_xz, E_xz] form a 2n x 2n pencil
  // with the same finite eigenvalues (det(sE - M) = +-det(R) det(reduced)).
  Matrix Mr, Er;
  if (m + p > 0) {
    const Eigen::HouseholderQR<Matrix> qr(M.rightCols(m + p));
    Matrix QtM = qr.householderQ().adjoint() * M.leftCols(nn);
    Matrix QtE = qr.householderQ().adjoint() * E;
    Mr = QtM.bottomRows(nn);
    Er = QtE.bottomRows(nn);
  } else {
    Mr = M.leftCols(nn);
    Er = E;
  }

  Vector alphar(nn), alphai(nn), beta(nn);
  double dummy = 0.0;
  const lapack_int size_l = static_cast<lapack_int>(nn);
  // Er is a 2n x 2n block of an orthogonal matrix (||Er|| <= 1): when it is far from
  // singular, Er^-1 Mr loses at most -log10(rcond) digits, far below the boundary
  // tolerance, and the standard QR algorithm is ~3x cheaper than QZ. Near singular Er
  // (gamma close to sigma_max(D), where the explicit Hamiltonian would need an
  // ill-conditioned (gamma^2 I - D'D)^-1) the pencil goes to QZ.
  Matrix H = Er;
  std::vector<lapack_int> pivots(static_cast<std::size_t>(nn));
  const double er_norm = LAPACKE_dlange(LAPACK_COL_MAJOR, '1', size_l, size_l, H.data(), size_l);
  double rcond = 0.0;
  if (LAPACKE_dgetrf(LAPACK_COL_MAJOR, size_l, size_l, H.data(), size_l, pivots.data()) != 0 ||
      LAPACKE_dgecon(LAPACK_COL_MAJOR, '1', size_l, H.data(), size_l, er_norm, &rcond) != 0) {
    rcond = 0.0;  // exactly singular Er (or a LAPACK error): use QZ
  }
  if (rcond >= kStandardFormRcond) {
    // H = Er^-1 Mr from the LU factors.
    Matrix lu = std::move(H);
    H = Mr;
    if (LAPACKE_dgetrs(LAPACK_COL_MAJOR, 'N', size_l, size_l, lu.data(), size_l, pivots.data(),
                       H.data(), size_l) != 0) {
      return false;
    }
    Vector tau(std::max<Index>(nn - 1, 1));
    if (LAPACKE_dgehrd(LAPACK_COL_MAJOR, size_l, 1, size_l, H.data(), size_l, tau.data()) != 0) {
      return false;
    }
    for (Index j = 0; j + 2 < nn; ++j) H.col(j).tail(nn - j - 2).setZero();
    if (LAPACKE_dhseqr(LAPACK_COL_MAJOR, 'E', 'N', size_l, 1, size_l, H.data(), size_l,
                       alphar.data(), alphai.data(), &dummy, 1) != 0) {
      return false;
    }
    beta.setOnes();
  } else {
    used_qz = true;
    if (LAPACKE_dggev(LAPACK_COL_MAJOR, 'N', 'N', size_l, Mr.data(), size_l, Er.data(), size_l,
                      alphar.data(), alphai.data(), beta.data(), &dummy, 1, &dummy, 1) != 0) {
      return false;
    }
  }

  for (Index i = 0; i < nn; ++i) {
    // LAPACK returns beta >= 0; take the eigenvalue in the upper half plane once.
    const double b = beta(i), ar = alphar(i), ai = alphai(i);
    if (!(b > 0.0) || ai < 0.0) continue;
    const double modulus = std::hypot(ar, ai);
    if (!std::isfinite(modulus / b)) continue;
    if (!discrete) {
      if (std::abs(ar) <= kBoundaryTolerance * (modulus + a_scale * b)) {
        frequencies.push_back(ai / b);
      }
    } else if (std::abs(modulus - b) <= kBoundaryTolerance * std::max(modulus, b)) {
      frequencies.push_back(std::atan2(ai, ar) / g.sample_time());
    }
  }
  std::sort(frequencies.begin(), frequencies.end());
  return true;
}

// Ordering of poles for the initial test frequencies: most lightly damped first
// (Bruinsma-Steinbuch take the pole maximising |Im| / |Re| / |lambda|; a few more are
// cheap and help on systems with several resonances). Discrete poles are compared
// through s = log(z).
struct PoleTest {
  double damping;    // |Re s| / |s| (0 for undamped, 1 for real)
  double frequency;  // rad/s
};

std::vector<double> pole_test_frequencies(const std::vector<Complex>& poles, double sample_time) {
  std::vector<PoleTest> tests;
  for (const Complex& pole : poles) {
    if (pole.imag() < 0.0) continue;
    Complex s = pole;
    double frequency = std::abs(pole);
    if (sample_time > 0.0) {
      if (std::abs(pole) == 0.0) continue;  // z = 0: no frequency
      s = std::log(pole) / sample_time;
      frequency = std::abs(std::arg(pole)) / sample_time;
    }
    const double modulus = std::abs(s);
    if (modulus == 0.0) continue;
    tests.push_back({std::abs(s.real()) / modulus, frequency});
  }
  std::sort(tests.begin(), tests.end(),
            [](const PoleTest& a, const PoleTest& b) { return a.damping < b.damping; });
  std::vector<double> frequencies;
  for (std::size_t i = 0; i < tests.size() && i < kMaxPoleTests; ++i) {
    frequencies.push_back(tests[i].frequency);
  }
  // The slowest real pole (Bruinsma-Steinbuch's choice when all poles are real).
  double slowest = kInf;
  for (const PoleTest& t : tests)
    if (t.damping == 1.0) slowest = std::min(slowest, t.frequency);
  if (std::isfinite(slowest)) frequencies.push_back(slowest);
  return frequencies;
}

HinfNormResult infinite_result(HinfNormStatus status, std::string message) {
  HinfNormResult result;
  result.status = status;
  result.message = std::move(message);
  result.norm = kInf;
  result.peak_frequency = kNaN;
  result.lower_bound = kInf;
  result.upper_bound = kInf;
  return result;
}

std::string frequency_text(double frequency) {
  return std::isinf(frequency) ? std::string("inf rad/s") : fmt(frequency) + " rad/s";
}

// A pole with the distance to the boundary below which rounding could have put it there.
struct Pole {
  Complex value;
  double tolerance;
};

// Eigenvalues of A with their on-boundary tolerances. LAPACK dgebal's permutation isolates
// eigenvalues that are diagonal entries of a triangular part of A: they are exact, and only
// the rounding of the entry itself (100 eps |lambda|) counts. The others are computed from
// the balanced core block A_c with a backward error of order eps ||A_c||: 100 eps ||A_c||_F
// (discrete: 100 eps max(1, ||A_c||_F)). A normwise tolerance 100 eps ||A||_F alone called
// the pole -1 of diag(-1e300, -1) "on the axis" (and overflowed to inf for A = -1e308).
// Returns false if dgeev did not converge.
bool poles_with_tolerances(const Matrix& A, bool discrete, std::vector<Pole>& poles) {
  poles.clear();
  const Index n = A.rows();
  if (n == 0) return true;
  Matrix H = A;
  Vector scale(n);
  lapack_int ilo = 1, ihi = 0;
  const lapack_int nl = static_cast<lapack_int>(n);
  if (LAPACKE_dgebal(LAPACK_COL_MAJOR, 'B', nl, H.data(), nl, &ilo, &ihi, scale.data()) != 0) {
    return false;
  }
  const auto relative = [&](double modulus) {
    return 100.0 * kEps * (discrete ? std::max(1.0, modulus) : modulus);
  };
  const Index lo = ilo - 1, hi = ihi;  // core block [lo, hi), 0-based
  for (Index i = 0; i < n; ++i) {
    if (i < lo || i >= hi) poles.push_back({H(i, i), relative(std::abs(H(i, i)))});
  }
  const Index core = hi - lo;
  if (core > 0) {
    Matrix Ac = H.block(lo, lo, core, core);
    const double tolerance = relative(Ac.stableNorm());
    Vector wr(core), wi(core);
    double dummy = 0.0;
    const lapack_int cl = static_cast<lapack_int>(core);
    if (LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', cl, Ac.data(), cl, wr.data(), wi.data(), &dummy,
                      1, &dummy, 1) != 0) {
      return false;
    }
    for (Index i = 0; i < core; ++i) poles.push_back({{wr(i), wi(i)}, tolerance});
  }
  return true;
}

// The system the iteration works on, with entries of order 1 (all scalings exact):
//   continuous: (A, B) -> (A, B) / 2^k realizes G(2^k s): same norm, peak frequency / 2^k;
//   B -> B / 2^b, C -> C / 2^c, D -> D / 2^(b + c) divide G by 2^(b + c);
//   balance(): diagonal similarity, G unchanged.
// A, B and C are brought to unit scale before balancing: balancing [A B; C 0] with B and C
// 150 decades above A grades A until its eigenvalues drown in its rounding.
// Net effect: G'(s) = G(2^k s) / 2^e.
struct ScaledForHinf {
  StateSpace balanced;         // the system the level-set iteration sees
  StateSpace unbalanced;       // the same G' without balance(), for the independent check
  int frequency_exponent = 0;  // k: w = w' * 2^k
  int gain_exponent = 0;       // e: ||G|| = ||G'|| * 2^e
};

ScaledForHinf scale_for_hinf(const StateSpace& sys) {
  int k = 0;
  if (!sys.is_discrete()) {
    // Largest entry of A to order 1, unless that would push the smallest nonzero one below
    // the normal range (it would lose digits).
    k = std::min(max_exponent(sys.A()),
                 min_nonzero_exponent(sys.A()) - (std::numeric_limits<double>::min_exponent - 1));
  }
  const int b0 = max_exponent(sys.B()), c0 = max_exponent(sys.C());
  const Matrix A = scaled_by_power_of_two(sys.A(), -k), B = scaled_by_power_of_two(sys.B(), -b0),
               C = scaled_by_power_of_two(sys.C(), -c0);
  const StateSpace balanced =
      balance(StateSpace(A, B, C, Matrix::Zero(sys.num_outputs(), sys.num_inputs()))).system;
  // Balancing moves weight between A and B, C: bring B and C back to unit entries.
  const int b1 = max_exponent(balanced.B()), c1 = max_exponent(balanced.C());
  // C (2^k s' I - A)^-1 B = 2^(b0 + c0 - k) C_u (s' I - A_u)^-1 B_u; the gain scale follows
  // it, or D where D dominates (D' would overflow).
  const int e_cb = b0 + c0 - k + b1 + c1;
  const int e = sys.D().isZero(0.0) ? e_cb : std::max(e_cb, max_exponent(sys.D()));
  const Matrix D = scaled_by_power_of_two(sys.D(), -e);
  ScaledForHinf out{
      StateSpace(balanced.A(), scaled_by_power_of_two(balanced.B(), -b1),
                 scaled_by_power_of_two(balanced.C(), -(c1 + e - e_cb)), D, sys.sample_time()),
      StateSpace(A, scaled_by_power_of_two(B, -b1), scaled_by_power_of_two(C, -(c1 + e - e_cb)), D,
                 sys.sample_time()),
      k, e};
  return out;
}

// value * 2^exponent, or InvalidInput naming `what` when that leaves the normal double range
// (an overflowed norm would print as inf, an underflowed one as 0).
double unscaled(double value, int exponent, const std::string& what) {
  const double result = std::ldexp(value, exponent);
  if (value == 0.0 || !std::isfinite(value)) return result;
  const bool overflow = !std::isfinite(result);
  if (!overflow && std::abs(result) >= std::numeric_limits<double>::min()) return result;
  const double log10_value = std::log10(std::abs(value)) + exponent * std::log10(2.0);
  const double decade = std::floor(log10_value);
  std::ostringstream os;
  os.precision(3);
  os << what << " " << std::pow(10.0, log10_value - decade) << "e" << static_cast<long>(decade)
     << (overflow ? " overflows a double (largest 1.8e308)"
                  : " underflows a double (smallest normal 2.2e-308)");
  throw_invalid("sys", os.str());
}

}  // namespace

const char* to_string(HinfNormStatus status) {
  switch (status) {
    case HinfNormStatus::ok:
      return "ok";
    case HinfNormStatus::unstable:
      return "unstable";
    case HinfNormStatus::pole_on_boundary:
      return "pole_on_boundary";
    case HinfNormStatus::not_converged:
      return "not_converged";
  }
  return "unknown";
}

std::optional<std::vector<double>> level_crossing_frequencies(const StateSpace& sys,
                                                              double gamma) {
  if (!(gamma > 0.0) || !std::isfinite(gamma)) {
    throw_invalid("gamma", "expected a finite level > 0, got " + fmt(gamma));
  }
  const StateSpace g = balance(sys).system;
  std::vector<double> frequencies;
  bool used_qz = false;
  if (!boundary_frequencies(g, gamma, g.A().stableNorm(), frequencies, used_qz)) {
    return std::nullopt;
  }
  return frequencies;
}

HinfNormResult hinf_norm(const StateSpace& sys, const HinfNormOptions& options) {
  const double tol = options.relative_tolerance;
  if (!(tol >= 1e-15 && tol <= 0.5)) {
    throw_invalid("options.relative_tolerance",
                  "expected a value in [1e-15, 0.5], got " + fmt(tol));
  }
  if (options.max_iterations < 1) {
    throw_invalid("options.max_iterations",
                  "expected >= 1, got " + std::to_string(options.max_iterations));
  }
  const Index n = sys.num_states();
  const bool discrete = sys.is_discrete();
  const double ts = sys.sample_time();

  // Poles and the stability verdict (before anything else: an unstable static part
  // B = 0 still makes A unstable).
  std::vector<Pole> pole_list;
  if (!poles_with_tolerances(sys.A(), discrete, pole_list)) {
    HinfNormResult result;
    result.status = HinfNormStatus::not_converged;
    result.message = "eigenvalues of A: LAPACK dgeev did not converge";
    result.norm = kNaN;
    result.peak_frequency = kNaN;
    result.upper_bound = kInf;
    return result;
  }
  for (const Pole& pole : pole_list) {
    const double distance =
        discrete ? std::abs(std::abs(pole.value) - 1.0) : std::abs(pole.value.real());
    if (distance <= pole.tolerance) {
      return infinite_result(HinfNormStatus::pole_on_boundary,
                             std::string("pole ") + fmt(pole.value) + " lies on the " +
                                 (discrete ? "unit circle" : "imaginary axis") + " (distance " +
                                 fmt(distance) + " <= " + fmt(pole.tolerance) +
                                 "): the norm is infinite");
    }
  }
  if (!options.allow_unstable) {
    for (const Pole& pole : pole_list) {
      const bool unstable = discrete ? std::abs(pole.value) > 1.0 : pole.value.real() > 0.0;
      if (unstable) {
        return infinite_result(
            HinfNormStatus::unstable,
            std::string("unstable pole ") + fmt(pole.value) +
                (discrete ? " (|z| = " + fmt(std::abs(pole.value)) + " > 1)" : " (Re > 0)") +
                ": the H-inf norm is infinite (allow_unstable gives the L-inf norm)");
      }
    }
  }

  HinfNormResult result;
  result.upper_bound = kInf;
  if (n == 0 || sys.B().isZero(0.0) || sys.C().isZero(0.0)) {
    // G(s) = D for every s.
    const double d_norm = sigma_max_real(sys.D());
    result.status = HinfNormStatus::ok;
    result.norm = result.lower_bound = result.upper_bound = d_norm;
    result.peak_frequency = 0.0;
    result.message = "static gain: norm sigma_max(D) = " + fmt(d_norm);
    return result;
  }

  // The iteration runs on G'(s) = G(2^k s) / 2^e with entries of order 1 (see
  // scale_for_hinf); frequencies and levels are scaled back at the end.
  const ScaledForHinf scaled = scale_for_hinf(sys);
  const StateSpace& g = scaled.balanced;
  const int k = scaled.frequency_exponent, e = scaled.gain_exponent;
  const double d_norm = sigma_max_real(g.D());
  const double g_a_norm = g.A().stableNorm();
  const double max_frequency = discrete ? std::numbers::pi / ts : kInf;
  std::vector<Complex> poles;
  poles.reserve(pole_list.size());
  for (const Pole& pole : pole_list) {
    poles.emplace_back(std::ldexp(pole.value.real(), -k), std::ldexp(pole.value.imag(), -k));
  }

  // Lower bound from the test frequencies.
  double lower = 0.0, peak = 0.0;
  auto test = [&](double frequency) {
    const double value =
        std::isinf(frequency) ? d_norm : sigma_max_lu(g, boundary_point(frequency, ts));
    if (value > lower) {
      lower = value;
      peak = frequency;
    }
  };
  test(0.0);
  if (discrete) {
    test(max_frequency);
  } else {
    test(kInf);
  }
  for (double frequency : pole_test_frequencies(poles, ts)) test(frequency);

  std::vector<double> frequencies, points;
  bool converged = false;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    // gamma > 0 is needed for the scaling; lower = 0 only if G vanishes at all test
    // points, and then a tiny level relative to the data is tested.
    double gamma = (1.0 + 2.0 * tol) * lower;
    if (gamma == 0.0) {
      gamma = 1e-14 * g.B().stableNorm() * g.C().stableNorm() / std::max(g_a_norm, 1e-300);
    }
    bool used_qz = false;
    if (!boundary_frequencies(g, gamma, g_a_norm, frequencies, used_qz)) {
      result.status = HinfNormStatus::not_converged;
      result.message = "level " + fmt(gamma) +
                       ": the LAPACK eigenvalue solver (dhseqr / dggev) did not converge";
      break;
    }
    result.iterations = iteration + 1;
    if (frequencies.empty()) {
      result.log.push_back({gamma, frequencies, lower, used_qz});
      result.upper_bound = gamma;
      converged = true;
      break;
    }
    // Evaluation points: 0 (and pi / Ts) and the midpoints of all consecutive
    // candidates, so that every interval where sigma_max > gamma whose ends are
    // candidates contains a point.
    points.assign({0.0});
    std::vector<double> ends{0.0};
    ends.insert(ends.end(), frequencies.begin(), frequencies.end());
    if (discrete) {
      ends.push_back(max_frequency);
      points.push_back(max_frequency);
    }
    for (std::size_t i = 0; i + 1 < ends.size(); ++i) {
      points.push_back(0.5 * (ends[i] + ends[i + 1]));
    }
    double best = 0.0;
    for (double w : points) {
      const double value = sigma_max_lu(g, boundary_point(w, ts));
      if (value > best) {
        best = value;
        if (value > lower) {
          lower = value;
          peak = w;
        }
      }
    }
    result.log.push_back({gamma, frequencies, lower, used_qz});
    if (best <= gamma) {
      // No candidate interval holds a value above gamma: the candidates were not
      // genuine crossings (or gamma touches the peak), so gamma bounds the norm.
      result.upper_bound = gamma;
      converged = true;
      break;
    }
  }

  // Back to the units of sys.
  for (HinfNormIteration& level : result.log) {
    level.gamma = std::ldexp(level.gamma, e);
    level.lower_bound = std::ldexp(level.lower_bound, e);
    for (double& w : level.frequencies) w = std::ldexp(w, k);
  }
  result.lower_bound = unscaled(lower, e, "the H-inf norm (lower bound)");
  result.peak_frequency = std::ldexp(peak, k);
  if (!converged) {
    if (result.message.empty()) {
      result.status = HinfNormStatus::not_converged;
      result.message = "no convergence in " + std::to_string(options.max_iterations) +
                       " iterations: lower bound " + fmt(result.lower_bound) + " at " +
                       frequency_text(result.peak_frequency) + ", upper bound unknown";
    }
    result.norm = result.lower_bound;
    result.upper_bound = kInf;
    return result;
  }
  const double upper = result.upper_bound;
  result.upper_bound = unscaled(upper, e, "the H-inf norm (upper bound)");
  result.norm = unscaled(0.5 * (lower + upper), e, "the H-inf norm");

  // Independent check of the attained value on the unbalanced (scaled) model.
  double check = sigma_max_real(scaled.unbalanced.D()), rcond = 1.0;
  if (std::isfinite(peak)) {
    const Complex s = boundary_point(peak, ts);
    check = sigma_max_qr(scaled.unbalanced, s);
    sigma_max_lu(scaled.unbalanced, s, &rcond);
  }
  const double allowed = tol + 100.0 * kEps / std::max(rcond, kEps);
  const double deviation = std::abs(check - lower) / std::max(lower, 1e-300);
  if (lower > 0.0 && !(deviation <= allowed)) {
    result.status = HinfNormStatus::not_converged;
    result.message = "check failed: sigma_max at " + frequency_text(result.peak_frequency) +
                     " is " + fmt(std::ldexp(check, e)) + " by a QR solve but " +
                     fmt(result.lower_bound) + " in the iteration (relative deviation " +
                     fmt(deviation) + " > " + fmt(allowed) + ")";
    return result;
  }
  result.status = HinfNormStatus::ok;
  result.message = std::string(options.allow_unstable ? "L-inf" : "H-inf") + " norm " +
                   fmt(result.norm) + " at " + frequency_text(result.peak_frequency) +
                   " (bounds [" + fmt(result.lower_bound) + ", " + fmt(result.upper_bound) + "], " +
                   std::to_string(result.iterations) + " iterations)";
  return result;
}

}  // namespace kestrel::lti
