// solve_care / solve_dare: validation, normalization into RiccatiData, dispatch to a
// backend, optional Newton refinement, and the certificate of the returned X.
#include "kestrel/solvers/riccati.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "dense_kernels.hpp"
#include "riccati_backends.hpp"
#include "riccati_balancing.hpp"
#include "riccati_existence.hpp"
#include "schur_kernels.hpp"
#include "triangular_lyapunov.hpp"

namespace kestrel::solvers {
namespace {

// lu.solve(rhs), except that an empty right-hand side (n = 0 or m = 0) gives the empty result
// directly: Eigen's triangular solve touches coeff(0, 0) of an empty matrix (UBSan).
Matrix solve_or_empty(const Eigen::PartialPivLU<Matrix>& lu, const Matrix& rhs) {
  if (rhs.size() == 0 || lu.rows() == 0) return Matrix::Zero(lu.cols(), rhs.cols());
  return lu.solve(rhs);
}

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// R (E) with a reciprocal condition number below this is singular to working precision.
constexpr double kSingularRcond = 10.0 * kEps;
// The reduced form needs R^-1; below this rcond(R) it loses all digits of G = B R^-1 B'.
constexpr double kReducedRcond = 1e-12;
// A returned X whose relative residual exceeds this is not a solution to working accuracy.
constexpr double kResidualLimit = 1e-8;
// Above this eps * cond the forward-error floor is also computed componentwise (CARE), at
// the cost of one more 1-norm estimate (about five Lyapunov solves, a quarter of the whole
// certificate at n = 400). Below it the normwise floor already certifies six digits; every
// CAREX default whose bound the componentwise floor tightens (1.6, 2.7, 2.9, 4.4) has
// eps * cond above 1e-6.
constexpr double kComponentwiseFloorFrom = 1e-6;
// A row of K smaller than this fraction of its terms' magnitude counts as vanishing.
constexpr double kVanishingRow = 1e-3;

std::string num(double value) {
  std::ostringstream os;
  os.precision(3);
  os << value;
  return os.str();
}

RiccatiResult invalid(std::string message) {
  RiccatiResult result;
  result.status = Status::invalid_input;
  result.message = std::move(message);
  return result;
}

using detail::lu_rcond;

// max_ij |res_ij| / max(terms_ij, sqrt(terms_ii terms_jj)): each entry against its own terms,
// or, where those are smaller, against the geometric mean of its row's and column's diagonal
// terms. The second is the max-norm residual in the coordinates where every state's own
// terms are of unit size: an entry of X that is zero in exact arithmetic carries rounding of
// that size, not of its own (vanishing) terms. Both are invariant under diagonal scaling.
// 0 / 0 counts as 0 (every term exactly zero), anything else over 0 as infinite; NaN stays.
double componentwise_ratio(const Matrix& res, const Matrix& terms) {
  double worst = 0.0;
  for (Index j = 0; j < res.cols(); ++j) {
    for (Index i = 0; i < res.rows(); ++i) {
      const double num = std::abs(res(i, j));
      if (std::isnan(num) || std::isnan(terms(i, j))) return kNaN;
      if (num == 0.0) continue;
      const double scale = std::max(terms(i, j), std::sqrt(terms(i, i) * terms(j, j)));
      const double ratio = scale > 0.0 ? num / scale : std::numeric_limits<double>::infinity();
      worst = std::max(worst, ratio);
    }
  }
  return worst;
}

// Throws InvalidInput (caught by the entry points) naming the first bad argument.
detail::RiccatiData normalize(const RiccatiProblem& p, const RiccatiOptions& options,
                              bool discrete) {
  detail::RiccatiData d;
  d.discrete = discrete;
  require_square(p.A, "A");
  require_finite(p.A, "A");
  const Index n = p.A.rows();
  d.n = n;
  require_shape(p.Q, n, n, "Q");
  require_finite(p.Q, "Q");
  require_symmetric(p.Q, "Q");
  d.A = p.A;
  d.Q = 0.5 * (p.Q + p.Q.transpose());
  d.g_form = p.G.size() > 0;
  if (d.g_form) {
    if (discrete) throw_invalid("G", "the G form is for the CARE only; give B and R for a DARE");
    if (p.B.size() > 0 || p.R.size() > 0 || p.S.size() > 0)
      throw_invalid("G", "the G form excludes B, R and S; give either G or B and R");
    require_shape(p.G, n, n, "G");
    require_finite(p.G, "G");
    require_symmetric(p.G, "G");
    d.G = 0.5 * (p.G + p.G.transpose());
    d.m = 0;
    d.B = Matrix::Zero(n, 0);
    d.R = Matrix::Zero(0, 0);
    d.S = Matrix::Zero(n, 0);
  } else {
    if (p.B.rows() != n) require_shape(p.B, n, p.B.cols(), "B");
    const Index m = p.B.cols();
    d.m = m;
    require_finite(p.B, "B");
    require_shape(p.R, m, m, "R");
    require_finite(p.R, "R");
    require_symmetric(p.R, "R");
    d.B = p.B;
    d.R = 0.5 * (p.R + p.R.transpose());
    if (p.S.size() > 0) {
      require_shape(p.S, n, m, "S");
      require_finite(p.S, "S");
      d.S = p.S;
    } else {
      d.S = Matrix::Zero(n, m);
    }
  }
  d.has_e = p.E.size() > 0;
  if (d.has_e) {
    require_shape(p.E, n, n, "E");
    require_finite(p.E, "E");
    d.E = p.E;
  } else {
    d.E = Matrix::Identity(n, n);
  }
  if (d.has_e) {  // E = I needs no factorization: every use of E_lu is behind has_e
    d.E_lu.compute(d.E);
    d.Et_lu.compute(d.E.transpose());
  }
  if (d.has_e && lu_rcond(d.E_lu) < kSingularRcond)
    throw_invalid("E",
                  "expected a nonsingular descriptor matrix, rcond(E) = " + num(lu_rcond(d.E_lu)));
  if (options.max_iterations < 1)
    throw_invalid("options.max_iterations",
                  "expected >= 1, got " + std::to_string(options.max_iterations));
  if (!(options.target_residual > 0.0) || !std::isfinite(options.target_residual))
    throw_invalid("options.target_residual",
                  "expected a positive finite number, got " + num(options.target_residual));
  if (options.initial_gain.size() > 0) {
    if (d.g_form) throw_invalid("options.initial_gain", "not available in the G form");
    require_shape(options.initial_gain, d.m, n, "options.initial_gain");
    require_finite(options.initial_gain, "options.initial_gain");
  }
  const int method = static_cast<int>(options.method);
  if (method < 0 || method > static_cast<int>(RiccatiMethod::automatic))
    throw_invalid("options.method", "expected a RiccatiMethod, got " + std::to_string(method));

  // Reduced form (see riccati_backends.hpp).
  if (d.g_form) {
    d.r_rcond = 1.0;
    d.At = d.has_e ? Matrix(d.E_lu.solve(d.A)) : d.A;
    d.Gt = d.has_e ? Matrix(d.E_lu.solve(d.E_lu.solve(d.G).transpose())) : d.G;
    d.Qt = d.Q;
    d.has_reduced = true;
  } else {
    const detail::DenseLU r_lu(d.R);  // LAPACK: Eigen's LU costs ~20 ms at m = 400
    d.r_rcond = r_lu.rcond();
    // The CARE itself contains R^-1 (K = R^-1 (B'XE + S')); the DARE only (R + B'XB)^-1.
    if (!discrete && d.m > 0 && !(d.r_rcond >= kSingularRcond))
      throw_invalid("R", "expected a nonsingular matrix for the CARE, rcond(R) = " +
                             num(d.r_rcond) + " (singular to working precision)");
    if (d.m > 0 && !(d.r_rcond >= kReducedRcond)) {
      d.no_reduced_reason = "R is singular to working precision (rcond(R) = " + num(d.r_rcond) +
                            " < " + num(kReducedRcond) + ")";
    } else {
      const bool has_s = !d.S.isZero(0.0);
      const Matrix Bt = d.has_e ? solve_or_empty(d.E_lu, d.B) : d.B;
      Matrix ABRS = d.A;
      d.Qt = d.Q;
      if (has_s) {
        const Matrix RiSt = r_lu.solve(d.S.transpose());  // R^-1 S'
        detail::gemm(-1.0, d.B, false, RiSt, false, 1.0, ABRS);
        detail::gemm(-1.0, d.S, false, RiSt, false, 1.0, d.Qt);
        d.Qt = detail::symmetric_part(d.Qt);
      }
      d.At = d.has_e ? solve_or_empty(d.E_lu, ABRS) : ABRS;
      d.Gt = detail::product(Bt, false, r_lu.solve(Bt.transpose()), false);
      d.Gt = detail::symmetric_part(d.Gt);
      d.Bt = Bt;
      d.has_reduced = true;
    }
  }
  return d;
}

// What the certificate knows about the closed loop of X: Acr = E^-1 Ac in reduced
// coordinates, the diagonal balancing D of it (dgebal) and the eigenvalues of the balanced
// Ab = D^-1 Acr D, with (when the condition is to be estimated) its real Schur form, which
// the Lyapunov solves of the estimate reuse. Balancing is what makes that Schur form
// accurate on badly scaled data: its backward error is eps ||Ab||, not eps ||Acr||
// (CAREX 4.4: ||Acr||_F = 6e11; unbalanced, dtrsyl3 had to perturb the estimate's solves).
struct ClosedLoop {
  Matrix Acr;
  Vector scaling;               // the diagonal of D
  double balanced_norm1 = 0.0;  // ||Ab||_1
  detail::RealSchur schur;      // of Ab; T, U empty unless with_vectors
  bool with_vectors = false;
  Complex worst;  // the eigenvalue nearest the boundary (or the first within its bound)
  double margin = 0.0;
  // Every eigenvalue lies inside by more than its error bound (see closed_loop_spectrum);
  // margin_bound is the largest bound examined (0 when none was near the boundary).
  bool inside = true;
  // Not inside, but not certainly outside either: the worst eigenvalue lies within its own
  // error bound of the boundary.
  bool uncertain = false;
  double margin_bound = 0.0;
};

// Distance of each eigenvalue from the stability boundary: -Re (CARE), 1 - |.| (DARE).
double boundary_distance(const Complex& z, bool discrete) {
  return discrete ? 1.0 - std::abs(z) : -z.real();
}

// Closed-loop eigenvalues of Ab = D^-1 Acr D: a Schur form with vectors when they will be
// reused by the condition estimate, else eigenvalues only (dgeev without vectors, about half
// the cost). X is stabilizing when every eigenvalue is farther inside than its first-order
// error bound eps ||Ab||_1 / s (dtrsna, LAPACK Users' Guide 4.8.1): rounding of that size
// cannot move it across the boundary. The bounds are computed only for eigenvalues within
// sqrt(eps) ||Ab||_1 of it (CAREX 2.8: margin 5e-13 with s = 1, well above its bound 7e-16).
ClosedLoop closed_loop_spectrum(const detail::RiccatiData& d, Matrix Acr, bool with_vectors) {
  ClosedLoop cl;
  cl.Acr = std::move(Acr);
  cl.with_vectors = with_vectors;
  Matrix balanced = cl.Acr;
  cl.scaling = detail::balance_scaling(balanced);
  cl.balanced_norm1 = d.n > 0 ? balanced.cwiseAbs().colwise().sum().maxCoeff() : 0.0;
  if (with_vectors) {
    cl.schur = detail::real_schur(balanced);
  } else {
    cl.schur.eigenvalues = detail::eigenvalues_only(balanced, cl.schur.info);
  }
  cl.margin = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < d.n; ++i) {
    const double mi = boundary_distance(cl.schur.eigenvalues(i), d.discrete);
    if (mi < cl.margin) {
      cl.margin = mi;
      cl.worst = cl.schur.eigenvalues(i);
    }
  }
  if (d.n == 0 || cl.schur.info != 0) {
    cl.inside = d.n == 0;
    return cl;
  }
  const double norm1 = cl.balanced_norm1;
  const double near = std::sqrt(kEps) * std::max(norm1, 1e-300);
  if (cl.margin > near) return cl;
  cl.inside = false;
  // An eigenvalue farther outside than `near` needs no bound: X is not stabilizing.
  if (cl.margin < -near) return cl;
  detail::RealSchur computed;  // reuses cl.schur when it has vectors
  if (!with_vectors) computed = detail::real_schur(balanced);
  const detail::RealSchur& schur = with_vectors ? cl.schur : computed;
  if (schur.info != 0) {
    cl.inside = cl.margin > 0.0;
    return cl;
  }
  std::vector<bool> select(static_cast<std::size_t>(d.n));
  for (Index i = 0; i < d.n; ++i)
    select[i] = std::abs(boundary_distance(schur.eigenvalues(i), d.discrete)) <= near;
  const Vector bound = detail::eigenvalue_error_bounds(schur.T, select, norm1);
  // Outside by more than its bound: certainly not stabilizing. Within its bound on either
  // side: rounding of that size could put it on either side, so X is neither certified nor
  // refuted (CAREX 2.7 at eps = 1e-12: a closed-loop eigenvalue at -0.25 with a bound above
  // 0.25 from a closed loop with entries of 1e12).
  bool uncertain = false;
  for (Index i = 0; i < d.n; ++i) {
    if (!select[i]) continue;
    const double mi = boundary_distance(schur.eigenvalues(i), d.discrete);
    const double bi = std::min(bound(i), 1e300);
    if (mi < -bi) {
      cl.worst = schur.eigenvalues(i);
      cl.margin_bound = bi;
      cl.uncertain = false;
      return cl;
    }
    if (!(mi > bi) && !uncertain) {
      uncertain = true;
      cl.worst = schur.eigenvalues(i);
      cl.margin_bound = bi;
    }
    if (!uncertain) cl.margin_bound = std::max(cl.margin_bound, bi);
  }
  cl.inside = !uncertain;
  cl.uncertain = uncertain;
  return cl;
}

// max_i ||dK_i|| / ||K_i|| over the rows of K in the coordinates of the problem as given
// (d.balancing undone), dK the change of the gain under the Newton correction N of Y:
// CARE dK = R^-1 Bt'N, DARE dK = (R + Bt'Y Bt)^-1 Bt'N Acr (first order, Acr the reduced
// closed loop), plus the rounding floor of X's own bound. Rowwise, because each row of K
// drives one input: a normwise bound on X (or K) is dominated by X's largest entries and
// says nothing about a row of K that they do not touch. NaN in the G form (no K).
double gain_error_bound(const detail::RiccatiData& d, const Matrix& Y, const Matrix& N,
                        const Matrix& Acr, const Matrix& K, double floor) {
  if (d.g_form) return kNaN;
  if (d.m == 0 || K.rows() != d.m || d.Bt.rows() != d.n) return floor;
  Matrix dK = detail::product(d.Bt, true, N, false);  // Bt'N
  Matrix M = d.R;
  if (d.discrete) {
    dK = detail::product(dK, false, Acr, false);
    detail::gemm(1.0, d.Bt, true, detail::product(Y, false, d.Bt, false), false, 1.0, M);
  }
  const detail::DenseLU lu(detail::symmetric_part(M));
  dK = lu.solve(dK);
  // A row of K that vanishes in exact arithmetic (DAREX 1.7: the fourth, 1e-14 from
  // cancellation) is judged against the magnitude of the terms that form it,
  // |M^-1| |Bt|'|Y| (|At|), times kVanishingRow: a row that is no more than moderately
  // cancelled (the badly scaled CARE of the tests: 0.55) keeps its own norm.
  Matrix terms = detail::product(Matrix(d.Bt.cwiseAbs()), true, Matrix(Y.cwiseAbs()), false);
  if (d.discrete) terms = detail::product(terms, false, Matrix(d.At.cwiseAbs()), false);
  terms = detail::product(Matrix(lu.inverse().cwiseAbs()), false, terms, false);
  // Rows in the original coordinates: K = K_s D^-1 column by column.
  const bool balanced = d.balancing.size() == d.n;
  auto row_norm = [&](const Matrix& Z, Index i) {
    return balanced ? Z.row(i).cwiseQuotient(d.balancing.transpose()).norm() : Z.row(i).norm();
  };
  double worst = 0.0;
  for (Index i = 0; i < d.m; ++i) {
    const double e = row_norm(dK, i);
    if (e == 0.0) continue;
    const double scale = std::max(row_norm(K, i), kVanishingRow * row_norm(terms, i));
    worst = std::max(worst, scale > 0.0 ? e / scale : std::numeric_limits<double>::infinity());
  }
  return worst + floor;
}

// Byers (1985) / Sun (1998) condition estimate and first-order forward-error bound of X in
// the reduced form for Y = E'XE, with Ac = U T U' (the closed loop's Schur form):
//   Omega(Z) = Ac'Z + Z Ac (CARE) or Ac'Z Ac - Z (DARE),
//   Theta(Z) = Omega^-1(Z'M + M'Z), Pi(Z) = Omega^-1(M'Z M), M = Y (CARE), Y Ac (DARE).
// Byers' number is (||Qt|| ||Omega^-1|| + ||At|| ||Theta|| + ||Gt|| ||Pi||) / ||Y||. Three
// separate 1-norm estimates cost about 15 Lyapunov solves; instead one estimate of the joint
// operator L(Z1, Z2, Z3) = (||Qt|| Omega^-1(Z1) + ||At|| Theta(Z2) + ||Gt|| Pi(Z3)) / ||Y||
// costs about 5, since each application of L or L' is one solve. In the 1-norm of the
// stacked (Z1, Z2, Z3), ||L||_1 is the largest of the three terms, so Byers' sum lies
// between ||L||_1 and 3 ||L||_1: the reported condition is 3 ||L||_1 (rcond errs low, never
// claims a better-conditioned X than Byers' number by more than the estimator's own factor).
void estimate_condition(const detail::RiccatiData& d, const Matrix& X, ClosedLoop& cl,
                        RiccatiResult& r) {
  const Index n = d.n;
  const Vector& D = cl.scaling;
  const Vector D_inv = D.cwiseInverse();
  if (!cl.with_vectors) {
    cl.schur = detail::real_schur(D_inv.asDiagonal() * cl.Acr * D.asDiagonal());
    cl.with_vectors = true;
  }
  const Matrix Y = detail::reduced_from_x(d, X);
  const double y_norm = Y.norm();
  if (!(y_norm > 0.0)) {
    r.rcond = 1.0;
    r.forward_error_bound = 0.0;
    r.gain_error_bound = 0.0;
    return;
  }
  const Matrix& T = cl.schur.T;
  const Matrix& U = cl.schur.U;
  bool perturbed = false;
  Matrix C;
  // V <- Omega^-1(V) (adjoint false) or Omega^-T(V) (adjoint true), through the balanced
  // Ab = D^-1 Acr D = U T U': with Omega_b the operator of Ab, Omega^-1(V) =
  // D^-1 Omega_b^-1(D V D) D^-1 and Omega^-T(V) = D Omega_b^-T(D^-1 V D^-1) D (exact: D is
  // a power-of-2 diagonal), so the estimate is of the equation as given, solved accurately.
  // A V symmetric to rounding (the residual; the estimator's symmetric iterates) is solved
  // as its symmetric part by the recursive triangular Lyapunov kernel, twice as fast.
  auto omega_inverse = [&](Matrix& V, bool adjoint) {
    const Vector& inner = adjoint ? D_inv : D;
    const Vector& outer = adjoint ? D : D_inv;
    V = inner.asDiagonal() * V * inner.asDiagonal();
    const bool symmetric =
        (V - V.transpose()).norm() <= 10.0 * double(n) * kEps * V.norm();
    detail::gemm(1.0, U, true, detail::product(V, false, U, false), false, 0.0, C);  // U'VU
    if (!d.discrete) {
      int info = 0;
      if (symmetric) detail::symmetrize_in_place(C);
      const double scale =
          symmetric ? detail::triangular_lyapunov(!adjoint, T, C, info)
                    : detail::triangular_sylvester(adjoint ? 'N' : 'T', adjoint ? 'T' : 'N', T,
                                                   T, C, info);
      perturbed = perturbed || info != 0;
      C /= scale;
    } else {
      const bool ok = adjoint ? detail::triangular_stein_standard(T, C)
                              : detail::triangular_stein_transposed(T, T, C);
      perturbed = perturbed || !ok;
    }
    detail::gemm(1.0, U, false, detail::product(C, false, U, true), false, 0.0, V);  // U C U'
    V = outer.asDiagonal() * V * outer.asDiagonal();
  };
  const Matrix M = d.discrete ? detail::product(Y, false, cl.Acr, false) : Y;
  const double q = d.Qt.norm() / y_norm, a = d.At.norm() / y_norm, g = d.Gt.norm() / y_norm;
  // V is 3n x n: the blocks Z1, Z2, Z3 stacked; L maps them into the first block.
  Matrix W;
  const double joint = detail::estimate_operator_norm1(3 * n, n, [&](Matrix& V, bool adjoint) {
    if (!adjoint) {
      W = q * V.topRows(n);
      const Matrix Z2M = detail::product(V.middleRows(n, n), true, M, false);  // Z2'M
      W += a * (Z2M + Z2M.transpose());
      detail::gemm(g, M, true, detail::product(V.bottomRows(n), false, M, false), false, 1.0, W);
      omega_inverse(W, false);
      V.setZero();
      V.topRows(n) = W;
    } else {
      W = V.topRows(n);
      omega_inverse(W, true);
      V.topRows(n) = q * W;
      V.middleRows(n, n) = a * detail::product(M, false, Matrix(W + W.transpose()), false);
      V.bottomRows(n) = g * detail::product(M, false, detail::product(W, false, M, true), false);
    }
  });
  const double cond = 3.0 * joint;
  r.rcond = cond > 0.0 ? 1.0 / cond : kNaN;
  // First-order error: the Newton correction N = Omega^-1(-Res(Y)), plus the rounding
  // floor: eps * cond, or (CARE) the componentwise floor where that is smaller.
  Matrix N = -detail::reduced_residual(d, Y);
  omega_inverse(N, false);
  double floor = kEps * cond;
  if (!d.discrete && floor > kComponentwiseFloorFrom) {
    // Rounding in forming the residual (and in storing the data) changes it entrywise by at
    // most F = eps (4|Qt| + (n+4)(|At'||Y| + |Y||At|) + 2(n+1)|Y||Gt||Y|) (Higham 1993, the
    // practical bound of SLICOT SB02QD), which moves Y by Omega^-1 of it: max |dY_ij| <=
    // ||Omega^-1 diag(F)||_inf, the 1-norm of its adjoint diag(F) Omega^-T, and
    // ||dY||_F <= n max |dY_ij|. Unlike eps * cond it is invariant under diagonal scaling:
    // CAREX 4.4 (rcond 2e-16 for the equation as given) gets 3e-5 instead of 1.1.
    const Matrix Ya = Y.cwiseAbs(), Aa = d.At.cwiseAbs();
    const Matrix AY = detail::product(Aa, true, Ya, false);
    Matrix F = 4.0 * kEps * d.Qt.cwiseAbs();
    F += double(n + 4) * kEps * (AY + AY.transpose());
    detail::gemm(2.0 * double(n + 1) * kEps, Ya, false,
                 detail::product(Matrix(d.Gt.cwiseAbs()), false, Ya, false), false, 1.0, F);
    const double entry = detail::estimate_operator_norm1(n, n, [&](Matrix& V, bool adjoint) {
      if (!adjoint) {
        omega_inverse(V, true);
        V = F.cwiseProduct(V);
      } else {
        V = F.cwiseProduct(V);
        omega_inverse(V, false);
      }
    });
    floor = std::min(floor, double(n) * entry / y_norm);
  }
  r.forward_error_bound = N.norm() / y_norm + floor;
  r.gain_error_bound = gain_error_bound(d, Y, N, cl.Acr, r.K, floor);
  // A perturbed Lyapunov solve: Omega is singular to working precision even after balancing.
  if (perturbed) {
    r.rcond = std::min(r.rcond, kEps);
    r.forward_error_bound = std::max(r.forward_error_bound, 1.0);
    r.gain_error_bound = std::max(r.gain_error_bound, 1.0);
  }
}

// The status of a certified X from its residual, closed-loop margin and rcond.
void certificate_status(const detail::RiccatiData& d, const ClosedLoop& cl, RiccatiResult& r) {
  // The CARE residual contains R^-1 (B'XE + S'): it cannot be evaluated to better than
  // eps / rcond(R) relative, whatever the accuracy of X (gschur with ill-conditioned R).
  const double residual_limit =
      d.discrete ? kResidualLimit : std::max(kResidualLimit, 1e3 * kEps / d.r_rcond);
  if (d.n > 0 && cl.schur.info == 0 && cl.uncertain) {
    const Complex z = cl.worst;
    r.status = Status::ill_conditioned;
    r.message = std::string("X cannot be certified stabilizing: closed-loop eigenvalue ") +
                format_complex(z) +
                (d.discrete ? " has |lambda| = " + num(std::abs(z)) : " has Re = " + num(z.real())) +
                ", within its error bound " + num(cl.margin_bound) +
                " of the stability boundary (rounding of that size could move it across)";
  } else if (d.n > 0 && (cl.schur.info != 0 || !cl.inside)) {
    const Complex z = cl.worst;
    r.status = Status::no_stabilizing_solution;
    r.message =
        std::string("X is not stabilizing: closed-loop eigenvalue ") + format_complex(z) +
        (d.discrete ? " has |lambda| = " + num(std::abs(z)) : " has Re = " + num(z.real())) +
        " (closed_loop_margin " + num(cl.margin) +
        (cl.margin_bound > 0.0 ? ", outside by more than its error bound " + num(cl.margin_bound)
                               : "") +
        ")";
  } else if (!(r.relative_residual <= residual_limit)) {
    r.status = Status::ill_conditioned;
    r.message = "relative residual " + num(r.relative_residual) + " > " + num(residual_limit) +
                ": X does not solve the equation to working accuracy (rcond " + num(r.rcond) + ")";
  } else if (r.forward_error_bound >= 1.0) {
    // Not rcond < eps alone: Byers' number is normwise, and on badly scaled data (CAREX 4.4,
    // rcond 2e-16) the componentwise floor of the bound still certifies digits.
    r.status = Status::ill_conditioned;
    r.message = "forward error bound " + num(r.forward_error_bound) +
                " >= 1: no digit of X is reliable (estimated rcond " + num(r.rcond) + ")";
  } else if (r.gain_error_bound >= 1.0) {
    r.status = Status::ill_conditioned;
    r.message = "gain error bound " + num(r.gain_error_bound) +
                " >= 1: no digit of some row of K is reliable (componentwise residual " +
                num(r.componentwise_residual) + ")";
  } else {
    r.status = Status::ok;
    r.message.clear();
  }
}

// The certificate of X without the condition estimate: K, residual, symmetry, closed-loop
// margin. with_vectors keeps the closed loop's Schur form for a later estimate_condition.
ClosedLoop certify_residual(const detail::RiccatiData& d, Matrix X, bool with_vectors,
                            RiccatiResult& r) {
  using detail::gemm;
  using detail::product;
  const Index n = d.n;
  const double x_norm = X.norm();
  r.symmetry_defect = x_norm > 0.0 ? (X - X.transpose()).norm() / x_norm : 0.0;
  X = detail::symmetric_part(X);
  const Matrix& A = d.A;
  const Matrix& B = d.B;
  const Matrix& E = d.E;
  const double e_norm = d.has_e ? E.norm() : 1.0;
  Matrix res, Ac;
  Matrix terms;  // the magnitudes of the terms of Res, entrywise (componentwise_residual)
  double denominator = 0.0;
  // X E (or X when E = I) and the products with it.
  const Matrix XE = d.has_e ? product(X, false, E, false) : X;
  if (!d.discrete) {
    const Matrix AXE = product(A, true, XE, false);  // A'XE
    res = AXE + AXE.transpose();
    res += d.Q;
    if (d.g_form) {
      const Matrix GXE = product(d.G, false, XE, false);
      gemm(-1.0, XE, true, GXE, false, 1.0, res);  // - E'X G X E
      Ac = A - GXE;
      r.K = Matrix::Zero(0, n);
      const Matrix XEa = XE.cwiseAbs();
      terms = product(Matrix(A.cwiseAbs()), true, XEa, false);
      terms += terms.transpose().eval();
      gemm(1.0, XEa, true, product(Matrix(d.G.cwiseAbs()), false, XEa, false), false, 1.0, terms);
      denominator = d.Q.norm() + 2.0 * A.norm() * e_norm * X.norm() + X.squaredNorm() * d.G.norm();
    } else {
      Matrix F = product(B, true, XE, false);  // B'XE + S'
      F += d.S.transpose();
      r.K = detail::DenseLU(d.R).solve(F);
      gemm(-1.0, F, true, r.K, false, 1.0, res);
      Ac = A;
      gemm(-1.0, B, false, r.K, false, 1.0, Ac);
      const Matrix XEa = XE.cwiseAbs();
      terms = product(Matrix(A.cwiseAbs()), true, XEa, false);
      terms += terms.transpose().eval();
      Matrix Fa = d.S.transpose().cwiseAbs();
      gemm(1.0, Matrix(B.cwiseAbs()), true, XEa, false, 1.0, Fa);  // |B|'|XE| + |S|'
      gemm(1.0, Fa, true, Matrix(r.K.cwiseAbs()), false, 1.0, terms);
      // ||G||_F with G = B R^-1 B' where R^-1 is usable, else the quadratic term itself.
      double quad = 0.0;
      if (!d.has_reduced) {
        quad = product(F, true, r.K, false).norm();
      } else if (!d.has_e) {
        quad = X.squaredNorm() * d.Gt.norm();  // Gt = B R^-1 B' when E = I
      } else {
        quad = X.squaredNorm() *
               product(B, false, detail::DenseLU(d.R).solve(B.transpose()), false).norm();
      }
      denominator = d.Q.norm() + 2.0 * A.norm() * e_norm * X.norm() + quad;
    }
  } else {
    const Matrix XB = product(X, false, B, false);
    Matrix F = product(XB, true, A, false);  // B'XA + S'
    F += d.S.transpose();
    Matrix RBXB = d.R;
    gemm(1.0, B, true, XB, false, 1.0, RBXB);
    r.K = detail::DenseLU(std::move(RBXB)).solve(F);
    const Matrix AXA = product(A, true, product(X, false, A, false), false);
    const Matrix EXE = d.has_e ? product(E, true, XE, false) : X;
    const Matrix quad = product(F, true, r.K, false);
    res = AXA - EXE - quad + d.Q;
    Ac = A;
    gemm(-1.0, B, false, r.K, false, 1.0, Ac);
    denominator = d.Q.norm() + AXA.norm() + EXE.norm() + quad.norm();
    const Matrix Xa = X.cwiseAbs(), Aa = A.cwiseAbs();
    const Matrix XaAa = product(Xa, false, Aa, false);
    terms = product(Aa, true, XaAa, false);
    if (d.has_e) {
      const Matrix Ea = E.cwiseAbs();
      gemm(1.0, Ea, true, product(Xa, false, Ea, false), false, 1.0, terms);
    } else {
      terms += Xa;
    }
    Matrix Fa = d.S.transpose().cwiseAbs();
    gemm(1.0, Matrix(B.cwiseAbs()), true, XaAa, false, 1.0, Fa);  // |B|'|X||A| + |S|'
    gemm(1.0, Fa, true, Matrix(r.K.cwiseAbs()), false, 1.0, terms);
  }
  res = detail::symmetric_part(res);
  r.relative_residual = res.norm() / std::max(denominator, 1e-300);
  terms += d.Q.cwiseAbs();
  r.componentwise_residual = componentwise_ratio(res, terms);
  r.X = std::move(X);
  r.rcond = kNaN;
  r.forward_error_bound = kNaN;
  r.gain_error_bound = kNaN;
  // Closed loop in reduced coordinates: E^-1 Ac.
  ClosedLoop cl = closed_loop_spectrum(d, d.has_e ? Matrix(d.E_lu.solve(Ac)) : Ac, with_vectors);
  r.closed_loop_margin = n > 0 ? cl.margin : std::numeric_limits<double>::infinity();
  return cl;
}

bool is_stabilizing(const detail::RiccatiData& d, const ClosedLoop& cl) {
  return d.n == 0 || (cl.schur.info == 0 && cl.margin > 0.0);
}

detail::BackendOutput run_backend(const detail::RiccatiData& d, const RiccatiOptions& options,
                                  RiccatiMethod method) {
  switch (method) {
    case RiccatiMethod::schur:
      return detail::riccati_schur(d, options);
    case RiccatiMethod::generalized_schur:
      return detail::riccati_generalized_schur(d, options);
    case RiccatiMethod::newton:
      return detail::riccati_newton(d, options);
    case RiccatiMethod::sign:
      return detail::riccati_sign(d, options);
    case RiccatiMethod::sda:
      return detail::riccati_sda(d, options);
    case RiccatiMethod::automatic:
      break;
  }
  return {Status::invalid_input, "options.method: automatic has no backend", {}, 0};
}

// A certified X before its condition estimate: the auto path compares several of these by
// residual and margin, and estimates the condition of the one it returns only.
struct Candidate {
  RiccatiResult result;
  ClosedLoop closed_loop;
  bool has_x = false;
  bool backend_failed = false;  // the backend's status and message take precedence
  std::string backend_message;  // a backend's note on success, appended to the message
};

// Backend output -> candidate with residual and margin; a backend failure keeps its status.
Candidate finish(const detail::RiccatiData& d, const detail::BackendOutput& out,
                 const RiccatiOptions& options, std::string method) {
  Candidate c;
  RiccatiResult& r = c.result;
  r.method = std::move(method);
  r.iterations = out.iterations;
  c.has_x = out.X.rows() == d.n && out.X.cols() == d.n && out.X.allFinite();
  if (c.has_x) {
    const bool vectors = options.estimate_condition && d.has_reduced && d.n > 0;
    c.closed_loop = certify_residual(d, out.X, vectors, r);
    certificate_status(d, c.closed_loop, r);
  } else {
    r.status = out.status == Status::ok ? Status::not_converged : out.status;
  }
  c.backend_failed = out.status != Status::ok;
  c.backend_message = out.message;
  if (c.backend_failed) {
    r.status = out.status;
    r.message = out.message;
  }
  return c;
}

// The condition estimate (when asked for) and the final status and message of a candidate.
RiccatiResult complete(const detail::RiccatiData& d, Candidate c, const RiccatiOptions& options) {
  RiccatiResult& r = c.result;
  if (c.has_x) {
    if (options.estimate_condition && d.has_reduced && d.n > 0 && is_stabilizing(d, c.closed_loop))
      estimate_condition(d, r.X, c.closed_loop, r);
    if (!c.backend_failed) certificate_status(d, c.closed_loop, r);
  }
  if (!c.backend_failed && !c.backend_message.empty())
    r.message = r.message.empty() ? c.backend_message : r.message + "; " + c.backend_message;
  return std::move(c.result);
}

// Newton steps on a backend's X when the reduced form is available.
Candidate refine(const detail::RiccatiData& d, const Candidate& c, const RiccatiOptions& options,
                 int max_steps, double target) {
  if (!d.has_reduced || !c.result.ok()) return c;
  // Nothing to gain (auto's common case).
  if (c.result.relative_residual <= target && c.result.componentwise_residual <= target) return c;
  detail::BackendOutput out = detail::riccati_newton_from(d, c.result.X, max_steps, target);
  if (out.status != Status::ok || out.iterations == 0) return c;
  out.iterations += c.result.iterations;
  Candidate refined = finish(d, out, options, c.result.method + "+newton");
  // Keep the refinement (and its "+newton" label) only when it lowered the residual, the
  // worse of the normwise and the componentwise one.
  auto worse = [](const RiccatiResult& r) {
    return std::max(r.relative_residual, r.componentwise_residual);
  };
  if (!refined.result.ok() || !(worse(refined.result) < worse(c.result))) return c;
  return refined;
}

std::string_view backend_name(RiccatiMethod method) { return to_string(method); }

// The componentwise residual that a backward-stable X reaches on balanced data: up to a few
// hundred n eps (CAREX/DAREX defaults and parameter sweeps: at most 2.4e-12, CAREX 4.4 at
// n = 421), more where R is ill conditioned (the CARE's residual holds R^-1). Above it the
// small entries of X are wrong (doubling on a state 1e8 less controllable than the others:
// 3.8e-7, its gain 1.1e-7 off), and automatic tries the next backend.
double componentwise_acceptance(const detail::RiccatiData& d, double accept) {
  return std::max({1e3 * accept, 1e3 * double(d.n) * kEps,
                   d.discrete ? 0.0 : 10.0 * kEps / std::max(d.r_rcond, 1e-300)});
}

// The automatic path: sda and up to two Newton steps, accepted when it meets the target
// residual with a stabilizing X; otherwise a Schur method: the Hamiltonian one (balanced,
// accurate where doubling and the pencil lose digits: CAREX 2.1, 2.4, 2.6) when R^-1 is
// usable, then the generalized Schur method on the extended pencil, which needs no R^-1.
// Candidates are compared by residual; the condition is estimated once, for the one returned.
Candidate solve_automatic(const detail::RiccatiData& d, const RiccatiOptions& options) {
  // The target, but no lower than the 10 n eps that a backward-stable 2n-dimensional
  // Schur/QZ method reaches: below that the fallback cannot do better, only slower.
  const double accept = std::max(options.target_residual, 10.0 * double(d.n) * kEps);
  const double accept_componentwise = componentwise_acceptance(d, accept);
  auto good = [&](const Candidate& c) {
    return c.result.ok() && c.result.relative_residual <= accept &&
           c.result.componentwise_residual <= accept_componentwise;
  };
  // Candidates that both certify are compared by the worse of their two residuals, each
  // against its acceptance level.
  auto score = [&](const Candidate& c) {
    return std::max(c.result.relative_residual / accept,
                    c.result.componentwise_residual / accept_componentwise);
  };
  Candidate best;
  bool have_best = false;
  // Tries one more backend after the previous ones; keeps the better of the two by status
  // and residual, and records the path ("sda->schur", "... (kept sda)").
  auto attempt = [&](Candidate next) {
    if (!have_best) {
      best = std::move(next);
      have_best = true;
      return;
    }
    // When both fail, the later backend's diagnosis stands: the Schur methods name the
    // eigenvalue or the singular basis where doubling only reports non-convergence.
    const bool better = next.result.ok() ? !best.result.ok() || score(next) < score(best)
                                         : !best.result.ok();
    const std::string previous = best.result.method;
    const std::string tried = previous + "->" + next.result.method;
    const int iterations = best.result.iterations + next.result.iterations;
    if (better) best = std::move(next);
    best.result.method = better ? tried : tried + " (kept " + previous + ")";
    best.result.iterations = iterations;
  };
  // With options.refine every candidate gets Newton steps to stagnation, not only up to the
  // target.
  const int steps = options.refine ? options.max_iterations : 2;
  const double target = options.refine ? 0.0 : options.target_residual;
  if (d.has_reduced) {
    Candidate first = finish(d, detail::riccati_sda(d, options), options, "sda");
    attempt(refine(d, first, options, steps, target));
    if (good(best)) return best;
    Candidate schur = finish(d, detail::riccati_schur(d, options), options, "schur");
    attempt(refine(d, schur, options, steps, target));
    if (good(best)) return best;
  }
  Candidate pencil = finish(d, detail::riccati_generalized_schur(d, options), options, "gschur");
  if (options.refine) pencil = refine(d, pencil, options, options.max_iterations, 0.0);
  attempt(std::move(pencil));
  return best;
}

// X = D^-1 X_s D^-1, K = K_s D^-1: the solution of the balanced problem in the original
// coordinates (exact: D is a power of 2).
void unbalance(const Vector& d, RiccatiResult& r) {
  const Vector d_inv = d.cwiseInverse();
  if (r.X.rows() == d.size() && r.X.cols() == d.size())
    r.X = d_inv.asDiagonal() * r.X * d_inv.asDiagonal();
  if (r.K.cols() == d.size()) r.K = r.K * d_inv.asDiagonal();
  r.balanced = true;
  r.balancing = d;
}

// A refusal stays only where it is true: when the backends found no stabilizing X but the
// existence theory says there is one (riccati_existence.hpp), the status is ill_conditioned
// (X cannot be computed to working precision), not no_stabilizing_solution; when the theory
// confirms the refusal, its reason is added.
void check_refusal(const detail::RiccatiData& d, RiccatiResult& r) {
  if (r.status != Status::no_stabilizing_solution) return;
  const detail::ExistenceEvidence e = detail::care_existence(d);
  using Verdict = detail::ExistenceEvidence::Verdict;
  if (e.verdict == Verdict::exists) {
    r.status = Status::ill_conditioned;
    r.message += "; yet a stabilizing solution exists (" + e.reason +
                 "): it is too ill-conditioned to be computed in double precision";
  } else if (e.verdict == Verdict::does_not_exist) {
    r.message += "; confirmed: " + e.reason;
  }
}

// An empty balancing: solve the equation as given.
const Vector kNoBalancing;

// a before b: ok before not ok, then the smaller gain bound (both estimated), then the
// smaller componentwise residual. Both are independent of the coordinates.
bool better_certified(const RiccatiResult& a, const RiccatiResult& b) {
  if (a.ok() != b.ok()) return a.ok();
  if (std::isfinite(a.gain_error_bound) && std::isfinite(b.gain_error_bound) &&
      a.gain_error_bound != b.gain_error_bound)
    return a.gain_error_bound < b.gain_error_bound;
  return a.componentwise_residual < b.componentwise_residual;
}

// balancing: the D of the balanced problem this is (empty: none), so that no further
// balancing is tried; null: balance when worthwhile.
RiccatiResult solve(const RiccatiProblem& problem, const RiccatiOptions& options, bool discrete,
                    const Vector* balancing = nullptr) {
  const double start = detail::now_seconds();
  detail::RiccatiData d;
  try {
    d = normalize(problem, options, discrete);
  } catch (const InvalidInput& e) {
    RiccatiResult r = invalid(e.what());
    r.seconds = detail::now_seconds() - start;
    return r;
  }
  // Badly scaled states: solve the balanced equation instead (riccati_balancing.hpp).
  if (balancing != nullptr) {
    d.balancing = *balancing;  // empty for the equation as given
  } else if (d.has_reduced && d.n > 0) {
    const Vector D = detail::symplectic_balancing(d.At, d.Gt, d.Qt);
    if (detail::balancing_is_worthwhile(D)) {
      RiccatiOptions balanced_options = options;
      if (options.initial_gain.size() > 0)
        balanced_options.initial_gain = options.initial_gain * D.asDiagonal();
      RiccatiResult r = solve(detail::balanced_problem(problem, D), balanced_options, discrete, &D);
      unbalance(D, r);
      // Balancing the Hamiltonian's norms can unbalance X itself (DAREX 2.5 at tau = 1e12:
      // X = I, X_s = D^2 over 2^80). When the balanced solve does not certify X entry by
      // entry, the equation as given is solved too, and the better certificate kept: the
      // componentwise residual and the gain bound do not depend on the coordinates.
      const double accept = componentwise_acceptance(
          d, std::max(options.target_residual, 10.0 * double(d.n) * kEps));
      if (!(r.ok() && r.componentwise_residual <= accept)) {
        RiccatiResult plain = solve(problem, options, discrete, &kNoBalancing);
        if (better_certified(plain, r)) r = std::move(plain);
      }
      r.seconds = detail::now_seconds() - start;
      return r;
    }
  }
  RiccatiResult r;
  if (d.n == 0) {  // nothing to solve: X is 0 x 0, K is m x 0
    r.status = Status::ok;
    r.K = Matrix::Zero(d.g_form ? 0 : d.m, 0);
    r.method = std::string(backend_name(options.method));
  } else if (options.method != RiccatiMethod::automatic) {
    const detail::BackendOutput out = run_backend(d, options, options.method);
    Candidate c = finish(d, out, options, std::string(backend_name(options.method)));
    if (options.refine) c = refine(d, c, options, options.max_iterations, 0.0);
    r = complete(d, std::move(c), options);
  } else {
    r = complete(d, solve_automatic(d, options), options);
  }
  check_refusal(d, r);
  r.seconds = detail::now_seconds() - start;
  return r;
}

}  // namespace

namespace detail {

Matrix x_from_reduced(const RiccatiData& data, const Matrix& Y) {
  if (!data.has_e) return Y;
  // X = E^-T Y E^-1.
  const Matrix W = data.Et_lu.solve(Y);  // E^-T Y
  return data.Et_lu.solve(W.transpose()).transpose();
}

Matrix reduced_from_x(const RiccatiData& data, const Matrix& X) {
  if (!data.has_e) return X;
  return data.E.transpose() * X * data.E;
}

Matrix reduced_residual(const RiccatiData& d, const Matrix& Y) {
  Matrix res;
  if (!d.discrete) {
    const Matrix AY = product(d.At, true, Y, false);
    res = AY + AY.transpose();
    res += d.Qt;
    gemm(-1.0, Y, false, product(d.Gt, false, Y, false), false, 1.0, res);  // - Y Gt Y
  } else if (d.Bt.size() > 0) {
    const DareGain gain = reduced_dare_gain(d, Y);
    res = d.Qt - Y;
    gemm(1.0, d.At, true, product(Y, false, d.At, false), false, 1.0, res);  // + At'Y At
    gemm(-1.0, gain.F, true, gain.K, false, 1.0, res);                      // - F'K
  } else {
    Matrix I_GY = product(d.Gt, false, Y, false);
    I_GY.diagonal().array() += 1.0;
    const Matrix W = DenseLU(std::move(I_GY)).solve(d.At);  // (I + Gt Y)^-1 At
    res = d.Qt - Y;
    gemm(1.0, d.At, true, product(Y, false, W, false), false, 1.0, res);  // + At'Y W
  }
  return 0.5 * (res + res.transpose());
}

DareGain reduced_dare_gain(const RiccatiData& d, const Matrix& Y) {
  const Matrix YB = product(Y, false, d.Bt, false);
  Matrix M = d.R;
  gemm(1.0, d.Bt, true, YB, false, 1.0, M);  // R + Bt'Y Bt
  DareGain gain;
  gain.F = product(YB, true, d.At, false);  // Bt'Y At
  gain.K = DenseLU(symmetric_part(M)).solve(gain.F);
  return gain;
}

double reduced_relative_residual(const RiccatiData& d, const Matrix& Y, const Matrix& res) {
  const double a = d.At.norm(), y = Y.norm();
  const double denominator =
      d.discrete ? d.Qt.norm() + y + a * a * y : d.Qt.norm() + 2.0 * a * y + y * y * d.Gt.norm();
  return res.norm() / std::max(denominator, 1e-300);
}

BackendOutput needs_reduced(const RiccatiData& data, std::string_view backend) {
  return {Status::invalid_input,
          data.no_reduced_reason + ": the " + std::string(backend) +
              " backend needs R^-1; use gschur (generalized Schur), which never inverts R",
          {},
          0};
}

}  // namespace detail

std::string_view to_string(RiccatiMethod method) {
  switch (method) {
    case RiccatiMethod::schur:
      return "schur";
    case RiccatiMethod::generalized_schur:
      return "gschur";
    case RiccatiMethod::newton:
      return "newton";
    case RiccatiMethod::sign:
      return "sign";
    case RiccatiMethod::sda:
      return "sda";
    case RiccatiMethod::automatic:
      return "auto";
  }
  return "unknown";
}

RiccatiMethod riccati_method_from_string(std::string_view name) {
  for (RiccatiMethod m :
       {RiccatiMethod::schur, RiccatiMethod::generalized_schur, RiccatiMethod::newton,
        RiccatiMethod::sign, RiccatiMethod::sda, RiccatiMethod::automatic}) {
    if (to_string(m) == name) return m;
  }
  throw_invalid("method", "expected one of schur, gschur, newton, sign, sda, auto, got \"" +
                              std::string(name) + "\"");
}

RiccatiResult solve_care(const RiccatiProblem& problem, const RiccatiOptions& options) {
  return solve(problem, options, false);
}

RiccatiResult solve_dare(const RiccatiProblem& problem, const RiccatiOptions& options) {
  return solve(problem, options, true);
}

}  // namespace kestrel::solvers
