#include "kestrel/lti/discretization.hpp"

#include <Eigen/Eigenvalues>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <unsupported/Eigen/MatrixFunctions>

#include "kestrel/lti/analysis.hpp"

namespace kestrel::lti {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

const char* method_name(DiscretizationMethod method) {
  switch (method) {
    case DiscretizationMethod::kZoh:
      return "zoh";
    case DiscretizationMethod::kFoh:
      return "foh";
    case DiscretizationMethod::kTustin:
      return "tustin";
  }
  return "unknown";
}

void require_method(DiscretizationMethod method) {
  if (method == DiscretizationMethod::kZoh || method == DiscretizationMethod::kFoh ||
      method == DiscretizationMethod::kTustin)
    return;
  std::ostringstream os;
  os << "expected zoh, foh or tustin, got enumerator " << static_cast<int>(method);
  throw_invalid("method", os.str());
}

// Tustin frequency scale k of s = k (z - 1) / (z + 1); validates the prewarp option.
double tustin_scale(DiscretizationMethod method, const DiscretizationOptions& options, double Ts) {
  const double w = options.prewarp_frequency;
  if (method != DiscretizationMethod::kTustin) {
    if (w != 0.0) {
      std::ostringstream os;
      os << "expected 0 for method " << method_name(method) << " (prewarp is tustin only), got "
         << w;
      throw_invalid("options.prewarp_frequency", os.str());
    }
    return 0.0;
  }
  if (w == 0.0) {
    if (std::isfinite(2.0 / Ts)) return 2.0 / Ts;
    std::ostringstream os;
    os << "expected a sample time with 2/Ts finite for tustin, got " << Ts;
    throw_invalid("Ts", os.str());
  }
  const double nyquist = std::numbers::pi / Ts;
  if (!std::isfinite(w) || w <= 0.0 || w >= nyquist) {
    std::ostringstream os;
    os << "expected 0 (none) or 0 < w < pi/Ts = " << nyquist << " rad/s, got " << w;
    throw_invalid("options.prewarp_frequency", os.str());
  }
  return w / std::tan(w * Ts / 2.0);
}

// Throws unless sigma_min(M) > 10 n eps ||M||_F; what says which eigenvalue that means.
void require_invertible(const Matrix& M, std::string_view what) {
  const Index n = M.rows();
  if (n == 0) return;
  Eigen::JacobiSVD<Matrix> svd(M);
  const double sigma_min = svd.singularValues()(n - 1);
  const double tolerance = 10.0 * double(n) * kEps * M.stableNorm();
  if (sigma_min > tolerance) return;
  std::ostringstream os;
  os << what << " (sigma_min = " << sigma_min << " <= " << tolerance << ")";
  throw_invalid("sys.A", os.str());
}

// Throws unless every entry of M is finite; names the matrix and the cause.
void require_representable(const Matrix& M, std::string_view name, std::string_view cause) {
  if (M.allFinite()) return;
  std::ostringstream os;
  os << "the result " << name << " overflows a double (" << cause << ")";
  throw_invalid("sys", os.str());
}

// Largest real part of the eigenvalues of A (for overflow messages).
double max_real_eigenvalue(const Matrix& A) {
  const ComplexVector lambda = sorted_eigenvalues(A);
  double max_real = -std::numeric_limits<double>::infinity();
  for (Index i = 0; i < lambda.size(); ++i) max_real = std::max(max_real, lambda(i).real());
  return max_real;
}

// Exponent e of the largest |entry| (2^e <= max|M_ij| < 2^(e+1)); 0 for a zero matrix.
int max_exponent(const Matrix& M) {
  const double largest = M.size() == 0 ? 0.0 : M.cwiseAbs().maxCoeff();
  return largest == 0.0 ? 0 : std::ilogb(largest);
}

Matrix scaled_by_power_of_two(const Matrix& M, int exponent) {
  return M.unaryExpr([exponent](double x) { return std::ldexp(x, exponent); });
}

StateSpace with_signals(const StateSpace& sys, Matrix A, Matrix B, Matrix C, Matrix D, double Ts) {
  return StateSpace(std::move(A), std::move(B), std::move(C), std::move(D), Ts, sys.input_names(),
                    sys.output_names());
}

}  // namespace

namespace {

// phi0(z) = e^z, phi1(z) = (e^z - 1)/z, phi2(z) = (e^z - 1 - z)/z^2 for one complex z, without
// the cancellation of those formulas near 0 (Taylor series for |z| < 1) and without forming
// z^2, which overflows for |z| > 1e154 while phi2(z) ~ -1/z does not.
std::array<Complex, 3> scalar_phi(Complex z) {
  if (std::abs(z) < 1.0) {
    Complex term = 0.5, phi2 = 0.0;  // phi2 = sum_j z^j / (j + 2)!
    for (int j = 0; j < 20; ++j) {
      phi2 += term;
      term *= z / double(j + 3);
    }
    return {std::exp(z), 1.0 + z * phi2, phi2};
  }
  // e^z - 1 = (expm1(x) cos y - 2 sin^2(y/2)) + i e^x sin y.
  const double x = z.real(), y = z.imag(), half_sine = std::sin(y / 2.0);
  const Complex expm1_z(std::expm1(x) * std::cos(y) - 2.0 * half_sine * half_sine,
                        std::exp(x) * std::sin(y));
  const Complex phi1 = expm1_z / z;
  return {std::exp(z), phi1, (phi1 - 1.0) / z};
}

// phi0, phi1, phi2 (the last only with_ramp) of 2^s X for ||X||_1 <= 1/2: Pade on
// exp([X I 0; 0 0 I; 0 0 0]) = [phi0 phi1 phi2; 0 I I; 0 0 I] (1-norm <= 3/2, where Eigen's
// approximant needs no squaring), then s doublings X -> 2X:
//   phi0 <- phi0^2, phi1 <- (phi0 phi1 + phi1)/2, phi2 <- (phi1^2 + 2 phi2)/4,
// each followed by after_doubling(level, phi0, phi1, phi2). Stops early once phi0 overflows.
template <typename MatrixType, typename AfterDoubling>
std::array<MatrixType, 3> phi_by_doubling(const MatrixType& X, int s, bool with_ramp,
                                          AfterDoubling after_doubling) {
  const Index n = X.rows(), blocks = with_ramp ? 3 : 2;
  MatrixType W = MatrixType::Zero(blocks * n, blocks * n);
  W.topLeftCorner(n, n) = X;
  for (Index b = 1; b < blocks; ++b) W.block((b - 1) * n, b * n, n, n).setIdentity();
  const MatrixType E = W.exp();
  std::array<MatrixType, 3> phi{E.topLeftCorner(n, n), E.block(0, n, n, n),
                                with_ramp ? MatrixType(E.block(0, 2 * n, n, n)) : MatrixType()};
  after_doubling(0, phi);
  for (int level = 1; level <= s && phi[0].allFinite(); ++level) {
    if (with_ramp) phi[2] = 0.25 * (phi[1] * phi[1]) + 0.5 * phi[2];
    phi[1] = 0.5 * (phi[0] * phi[1] + phi[1]);
    phi[0] = phi[0] * phi[0];
    after_doubling(level, phi);
  }
  return phi;
}

// Up to this many doublings the dense real recursion loses at most ~2^s eps of a slow
// mode's e^{lambda t} (see hold_integrals); beyond it the Schur form pays for itself.
constexpr int kMaxDenseDoublings = 8;

}  // namespace

HoldIntegrals hold_integrals(const Matrix& A, const Matrix& B, double t, bool with_ramp,
                             std::string_view what) {
  if (!std::isfinite(t) || t <= 0.0) {
    std::ostringstream os;
    os << "expected a positive finite step, got " << t;
    throw_invalid(what, os.str());
  }
  const Index n = A.rows(), m = B.cols();
  HoldIntegrals result;
  if (n == 0) {
    result = {Matrix(0, 0), Matrix(0, 0), Matrix(0, m), with_ramp ? Matrix(0, m) : Matrix()};
    return result;
  }
  // X = A t / 2^s with ||X||_1 <= 1/2, formed as (A / 2^ea) (t 2^(ea - s)): the entries of
  // A / 2^ea lie in [-2, 2], so A t is never formed (it may overflow when the results do not).
  int s = 0;
  double scale = 0.0;
  Matrix unit_a = Matrix::Zero(n, n);
  if (!A.isZero(0.0)) {
    const int ea = max_exponent(A);
    unit_a = scaled_by_power_of_two(A, -ea);
    const double unit_norm = unit_a.cwiseAbs().colwise().sum().maxCoeff();  // in [1, 2n]
    const double log2_norm = double(ea) + std::log2(unit_norm) + std::log2(t);
    s = std::max(0, static_cast<int>(std::ceil(log2_norm)) + 1);
    scale = std::ldexp(t, ea - s);
  }
  // Gamma = phi(X) B t with B scaled to unit entries first (exact), so that only a result
  // that is itself beyond the double range overflows.
  const int eb = max_exponent(B);
  const Matrix unit_b = scaled_by_power_of_two(B, -eb);
  if (s <= kMaxDenseDoublings && !with_ramp) {
    // exp([X Y; 0 0]) = [phi0(X) phi1(X) Y; 0 I] with Y = B t / 2^s, doubled with the
    // identity block kept exact: [E F; 0 I]^2 = [E^2, E F + F; 0 I] (F for 2Y at 2X).
    Matrix W = Matrix::Zero(n + m, n + m);
    W.topLeftCorner(n, n) = unit_a * scale;
    W.topRightCorner(n, m) = unit_b * std::ldexp(t, -s);
    const Matrix E = W.exp();
    Matrix phi0 = E.topLeftCorner(n, n), gamma = E.topRightCorner(n, m);
    for (int level = 1; level <= s && phi0.allFinite(); ++level) {
      gamma += phi0 * gamma;
      phi0 = phi0 * phi0;
    }
    result.Phi = std::move(phi0);
    result.Gamma0 = scaled_by_power_of_two(gamma, eb);
  } else if (s <= kMaxDenseDoublings) {
    const std::array<Matrix, 3> phi =
        phi_by_doubling(Matrix(unit_a * scale), s, with_ramp, [](int, std::array<Matrix, 3>&) {});
    result.Phi = phi[0];
    result.Phi1 = phi[1];
    result.Gamma0 = scaled_by_power_of_two((phi[1] * unit_b) * t, eb);
    if (with_ramp) result.Gamma1 = scaled_by_power_of_two((phi[2] * unit_b) * t, eb);
  } else {
    // Many doublings: a stiff pole sets s ~ log2(|lambda_max| t), and the slow modes'
    // e^{lambda t / 2^s} ~ 1 would lose their digits 2^s-fold (all of e^{-0.1} beside a pole
    // at 1e20). In the complex Schur form A = U T U^H the phi functions of the triangular
    // X = T t / 2^s have the scalar phi functions of its eigenvalues on their diagonal, which
    // each doubling resets exactly (Al-Mohy & Higham 2009, for exp).
    const Eigen::ComplexSchur<ComplexMatrix> schur(unit_a.cast<Complex>());
    if (schur.info() != Eigen::Success) {
      throw_invalid("sys.A", "the complex Schur form of A did not converge");
    }
    const ComplexMatrix& U = schur.matrixU();
    const ComplexMatrix X =
        ComplexMatrix(schur.matrixT().triangularView<Eigen::Upper>()) * Complex(scale);
    const auto reset_diagonal = [&](int level, std::array<ComplexMatrix, 3>& phi) {
      for (Index i = 0; i < n; ++i) {
        const Complex x = X(i, i);  // 2^level x without forming 2^level (inf past 1023)
        const std::array<Complex, 3> f =
            scalar_phi({std::ldexp(x.real(), level), std::ldexp(x.imag(), level)});
        for (std::size_t k = 0; k < (with_ramp ? 3u : 2u); ++k) phi[k](i, i) = f[k];
      }
    };
    const std::array<ComplexMatrix, 3> phi = phi_by_doubling(X, s, with_ramp, reset_diagonal);
    const ComplexMatrix Ub = U.adjoint() * unit_b.cast<Complex>();
    result.Phi = (U * phi[0] * U.adjoint()).real();
    result.Phi1 = (U * phi[1] * U.adjoint()).real();
    result.Gamma0 = scaled_by_power_of_two(Matrix((U * (phi[1] * Ub)).real()) * t, eb);
    if (with_ramp) {
      result.Gamma1 = scaled_by_power_of_two(Matrix((U * (phi[2] * Ub)).real()) * t, eb);
    }
  }
  if (!with_ramp) result.Phi1 = Matrix();  // only foh needs it
  if (!result.Phi.allFinite() || !result.Phi1.allFinite() || !result.Gamma0.allFinite() ||
      !result.Gamma1.allFinite()) {
    std::ostringstream os;
    os << "expected a step over which e^{A t} and its integrals fit in a double, got t = " << t
       << " with max Re lambda(A) = " << max_real_eigenvalue(A) << " (e^{A t} overflows)";
    throw_invalid(what, os.str());
  }
  return result;
}

StateSpace c2d(const StateSpace& sys, double Ts, DiscretizationMethod method,
               const DiscretizationOptions& options) {
  require_method(method);
  if (sys.is_discrete()) {
    std::ostringstream os;
    os << "expected a continuous model (Ts = 0), got Ts = " << sys.sample_time();
    throw_invalid("sys", os.str());
  }
  if (!std::isfinite(Ts) || Ts <= 0.0) {
    std::ostringstream os;
    os << "expected a positive finite sample time, got " << Ts;
    throw_invalid("Ts", os.str());
  }
  const double k = tustin_scale(method, options, Ts);
  const Index n = sys.num_states();
  const Matrix& A = sys.A();
  const Matrix& B = sys.B();
  const Matrix& C = sys.C();
  const Matrix& D = sys.D();
  if (n == 0) return with_signals(sys, A, B, C, D, Ts);

  switch (method) {
    case DiscretizationMethod::kZoh: {
      HoldIntegrals hold = hold_integrals(A, B, Ts, false, "Ts");
      return with_signals(sys, std::move(hold.Phi), std::move(hold.Gamma0), C, D, Ts);
    }
    case DiscretizationMethod::kFoh: {
      const HoldIntegrals hold = hold_integrals(A, B, Ts, true, "Ts");
      // G1 + (Phi - I) G2 = phi1 (I + X phi2) B Ts = phi1 G1.
      Matrix Bd = hold.Phi1 * hold.Gamma0;
      Matrix Dd = D + C * hold.Gamma1;
      require_representable(Bd, "Bd = phi1(A Ts) G1", "foh");
      require_representable(Dd, "Dd = D + C G2", "foh");
      return with_signals(sys, hold.Phi, std::move(Bd), C, std::move(Dd), Ts);
    }
    case DiscretizationMethod::kTustin: {
      const double h = 2.0 / k;
      const Matrix half_step_a = (h / 2.0) * A;
      require_representable(half_step_a, "(Ts/2) A", "tustin needs (h/2) A with h = 2/k");
      Matrix M = Matrix::Identity(n, n) - half_step_a;
      std::ostringstream what;
      what << "expected no eigenvalue at s = " << k << " (maps to z = infinity under tustin)";
      require_invertible(M, what.str());
      const auto lu = M.partialPivLu();
      const Matrix MinvB = lu.solve(B);
      const Matrix CMinv = M.transpose().partialPivLu().solve(C.transpose()).transpose();
      Matrix Ad = lu.solve(Matrix(Matrix::Identity(n, n) + half_step_a));
      Matrix Bd = std::sqrt(h) * MinvB, Cd = std::sqrt(h) * CMinv;
      Matrix Dd = D + (h / 2.0) * C * MinvB;
      for (const auto& [matrix, name] :
           {std::pair<const Matrix&, const char*>{Ad, "Ad"}, {Bd, "Bd"}, {Cd, "Cd"}, {Dd, "Dd"}}) {
        require_representable(matrix, name, "tustin");
      }
      return with_signals(sys, std::move(Ad), std::move(Bd), std::move(Cd), std::move(Dd), Ts);
    }
  }
  return sys;  // unreachable: require_method rejected the rest
}

StateSpace d2c(const StateSpace& sys, DiscretizationMethod method,
               const DiscretizationOptions& options) {
  require_method(method);
  if (!sys.is_discrete()) {
    throw_invalid("sys", "expected a discrete model (Ts > 0), got a continuous one (Ts = 0)");
  }
  if (method == DiscretizationMethod::kFoh) {
    throw_invalid("method", "expected zoh or tustin for d2c, got foh");
  }
  const double Ts = sys.sample_time();
  const double k = tustin_scale(method, options, Ts);
  const Index n = sys.num_states(), m = sys.num_inputs();
  const Matrix& Ad = sys.A();
  const Matrix& Bd = sys.B();
  const Matrix& Cd = sys.C();
  const Matrix& Dd = sys.D();
  if (n == 0) return with_signals(sys, Ad, Bd, Cd, Dd, 0.0);

  if (method == DiscretizationMethod::kZoh) {
    // A real principal logarithm exists only without eigenvalues on (-inf, 0].
    const ComplexVector lambda = sorted_eigenvalues(Ad);
    const double zero_tolerance = 10.0 * double(n) * kEps * Ad.stableNorm();
    for (Index i = 0; i < n; ++i) {
      const Complex z = lambda(i);
      const bool zero = std::abs(z) <= zero_tolerance;
      const bool negative_real =
          z.real() < 0.0 && std::abs(z.imag()) <= std::sqrt(kEps) * std::abs(z);
      if (zero || negative_real) {
        std::ostringstream os;
        os << "expected no eigenvalue of A on the closed negative real axis for zoh d2c, got "
           << z.real() << (z.imag() < 0 ? " - " : " + ") << std::abs(z.imag()) << "i";
        throw_invalid("sys.A", os.str());
      }
    }
    Matrix E = Matrix::Identity(n + m, n + m);
    E.topLeftCorner(n, n) = Ad;
    E.topRightCorner(n, m) = Bd;
    const Matrix L = E.log();
    Matrix A = L.topLeftCorner(n, n) / Ts, B = L.topRightCorner(n, m) / Ts;
    require_representable(A, "A = log(Ad) / Ts", "zoh d2c");
    require_representable(B, "B", "zoh d2c");
    return with_signals(sys, std::move(A), std::move(B), Cd, Dd, 0.0);
  }

  // Tustin: z = (1 + s/k) / (1 - s/k), the inverse of the c2d map.
  const double h = 2.0 / k;
  Matrix N = Matrix::Identity(n, n) + Ad;
  require_invertible(N,
                     "expected no eigenvalue of A at z = -1 (maps to s = infinity under tustin)");
  const auto lu = N.partialPivLu();
  const Matrix NinvB = lu.solve(Bd);
  const Matrix CNinv = N.transpose().partialPivLu().solve(Cd.transpose()).transpose();
  const Matrix A = k * lu.solve(Matrix(Ad - Matrix::Identity(n, n)));
  const double scale = 2.0 / std::sqrt(h);
  Matrix B = scale * NinvB, C = scale * CNinv, D = Dd - Cd * NinvB;
  for (const auto& [matrix, name] :
       {std::pair<const Matrix&, const char*>{A, "A"}, {B, "B"}, {C, "C"}, {D, "D"}}) {
    require_representable(matrix, name, "tustin d2c");
  }
  return with_signals(sys, A, std::move(B), std::move(C), std::move(D), 0.0);
}

}  // namespace kestrel::lti
