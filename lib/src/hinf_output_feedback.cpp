// H-inf output feedback by gamma-iteration (DGKF / Glover-Doyle), see hinf_synthesis.hpp.
//
// The pipeline:
//  1. discrete plants: bilinear transform to continuous time (d2c Tustin keeps the transfer
//     function on the boundary, hence every H-inf norm), and back for the controller;
//  2. D22 split off (loop shift): design K0 for D22 = 0, then K = K0 (I + D22 K0)^-1;
//  3. the structural assumptions, each named and decided by lti/assumptions (the same rules as
//     hinf_state_feedback and the analysis commands); optional eps-regularization of D12 / D21;
//  4. normalization D12 -> [0; I], D21 -> [0 I] by SVD (orthogonal on z and w, so norms keep);
//  5. bracketing from the Parrott bound on D11, bisection on log gamma, each gamma tested in
//     the order stabilizing X (the solver reports Hamiltonian eigenvalues on the axis), X >= 0,
//     the same for Y, A + B2 F2 and A + L2 C2 stable, rho(XY) < gamma^2; X >= 0 is held
//     against the rounding floor of its equation (hinf_psd.hpp), so a larger gamma is never
//     refused for a rounding-level negative eigenvalue;
//  6. the central controller of the general (D11 != 0) formulas of Glover-Doyle (1988) /
//     Zhou-Doyle-Glover (1996, ch. 17, the general case with D11 != 0) in descriptor form
//     E xk' = Ae xk + Be y with E = I - gamma^-2 Y X, never inverting an ill-conditioned E;
//  7. an independent check of the closed loop with the original plant by hinf_norm.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/assumptions.hpp"
#include "kestrel/lti/discretization.hpp"
#include "kestrel/lti/hinf_norm.hpp"
#include "kestrel/lti/hinf_synthesis.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "hinf_psd.hpp"
#include "message_numbers.hpp"

namespace kestrel::lti {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEps = std::numeric_limits<double>::epsilon();
// rho(XY) < gamma^2 (1 - kRadiusMargin): below it E = I - gamma^-2 YX is numerically singular.
constexpr double kRadiusMargin = 1e-12;
// Singular values of E below kDescriptorRcond sigma_max(E) are treated as 0: those controller
// states are residualized (their poles lie beyond ~1 / kDescriptorRcond times the others).
constexpr double kDescriptorRcond = 1e-10;
// How often a design point whose controller fails its verification is backed off (x2 in delta,
// from 10x the bisection tolerance: 17 steps reach delta = 1 from 1e-5).
constexpr int kMaxBackoffs = 20;
// Regularization used when options.regularization < 0 (as in the COMPleib reference bounds),
// unless the data's scale needs more (auto_regularization).
constexpr double kAutoRegularization = 1e-4;

using detail::fmt;

double norm2(const Matrix& M) {
  if (M.size() == 0) return 0.0;
  return Eigen::JacobiSVD<Matrix>(M).singularValues()(0);
}

Matrix hstack(const Matrix& a, const Matrix& b) {
  Matrix out(a.rows(), a.cols() + b.cols());
  out << a, b;
  return out;
}

Matrix vstack(const Matrix& a, const Matrix& b) {
  Matrix out(a.rows() + b.rows(), a.cols());
  out << a, b;
  return out;
}

// The four-block continuous plant with D22 = 0:
//   x' = A x + B1 w + B2 u,  z = C1 x + D11 w + D12 u,  y = C2 x + D21 w.
struct Plant {
  Matrix A, B1, B2, C1, C2, D11, D12, D21;
  Index n() const { return A.rows(); }
  Index nw() const { return B1.cols(); }
  Index nu() const { return B2.cols(); }
  Index nz() const { return C1.rows(); }
  Index ny() const { return C2.rows(); }
};

Plant split(const StateSpace& P, Index nmeas, Index ncon, Matrix* D22) {
  const Index nw = P.num_inputs() - ncon, nz = P.num_outputs() - nmeas;
  Plant p;
  p.A = P.A();
  p.B1 = P.B().leftCols(nw);
  p.B2 = P.B().rightCols(ncon);
  p.C1 = P.C().topRows(nz);
  p.C2 = P.C().bottomRows(nmeas);
  p.D11 = P.D().topLeftCorner(nz, nw);
  p.D12 = P.D().topRightCorner(nz, ncon);
  p.D21 = P.D().bottomLeftCorner(nmeas, nw);
  *D22 = P.D().bottomRightCorner(nmeas, ncon);
  return p;
}

// Where the analysis ran on the bilinear transform of a discrete plant, points and modes
// are reported in the plant's own terms: s = k (z - 1) / (z + 1), k = 2 / Ts.
struct Domain {
  double sample_time = 0.0;
  bool discrete() const { return sample_time > 0.0; }
  Complex to_plant(Complex s) const {
    if (!discrete()) return s;
    const double k = 2.0 / sample_time;
    return (k + s) / (k - s);
  }
  std::string axis_point(double w) const {
    if (!discrete()) return "s = j" + fmt(w) + " (w = " + fmt(w) + " rad/s)";
    const double theta = 2.0 * std::atan(w * sample_time / 2.0);
    return "z = e^j" + fmt(theta) + " (w = " + fmt(theta / sample_time) + " rad/s)";
  }
};

// ---------------------------------------------------------------------------------------
// Assumptions.

// Each assumption is decided by lti/assumptions (one rule for both syntheses and the
// analysis commands); here only the names and the plant's own terms for points and modes.
StabilizabilityOptions mode_options(const Domain& domain) {
  StabilizabilityOptions options;
  options.format = [domain](Complex s) { return fmt(domain.to_plant(s)); };
  return options;
}

struct AssumptionIndex {
  static constexpr std::size_t stabilizable = 0, detectable = 1, d12_rank = 2, d21_rank = 3,
                               zeros12 = 4, zeros21 = 5;
};

std::vector<AssumptionCheck> check_assumptions(const Plant& p, const Domain& domain) {
  const std::string where = domain.discrete() ? " (bilinear transform of the plant)" : "";
  std::vector<AssumptionCheck> checks;
  const auto axis_point = [domain](double w) { return domain.axis_point(w); };
  checks.push_back(check_stabilizable("(A, B2) stabilizable", p.A, p.B2, mode_options(domain)));
  checks.push_back(check_detectable("(C2, A) detectable", p.A, p.C2, mode_options(domain)));
  checks.push_back(check_full_column_rank("D12 full column rank", p.D12, p.C1));
  checks.push_back(
      check_full_column_rank("D21 full row rank", p.D21.transpose(), p.B1.transpose()));
  checks.push_back(check_no_axis_zeros("[A - jwI, B2; C1, D12] no zeros on the imaginary axis",
                                       p.A, p.B2, p.C1, p.D12, axis_point));
  checks.push_back(check_no_axis_zeros("[A - jwI, B1; C2, D21] no zeros on the imaginary axis",
                                       p.A, p.B1, p.C2, p.D21, axis_point));

  if (!where.empty())
    for (AssumptionCheck& c : checks)
      if (c.name.find("D12") != std::string::npos || c.name.find("D21") != std::string::npos)
        c.detail += where;
  return checks;
}

// The automatic eps: kAutoRegularization, raised to 1e3 kRankTolerance (1e-7) of the norm of
// the blocks it joins ([C1 D12] and [B1; D21]) where 1e-4 would itself be below the rank
// tolerance (COMPleib TL: ||B1|| = 1.7e14, so eps = 1e-4 leaves D21 rank deficient).
double auto_regularization(const Plant& p) {
  const double scale = std::max(norm2(hstack(p.C1, p.D12)), norm2(vstack(p.B1, p.D21)));
  return std::max(kAutoRegularization, 1e3 * kRankTolerance * scale);
}

// eps-regularization: z gets eps u (and eps x) appended when the D12 side is singular, w gets
// eps-weighted measurement noise (and eps state noise) when the D21 side is. The original
// T_zw is a block of the regularized one, so the gamma found is an upper bound.
Plant regularize(const Plant& p, double eps, bool z_side, bool w_side) {
  Plant r = p;
  const Index n = p.n(), nu = p.nu(), ny = p.ny();
  if (z_side) {
    r.C1 = vstack(vstack(r.C1, eps * Matrix::Identity(n, n)), Matrix::Zero(nu, n));
    r.D12 = vstack(vstack(r.D12, Matrix::Zero(n, nu)), eps * Matrix::Identity(nu, nu));
    r.D11 = vstack(r.D11, Matrix::Zero(n + nu, r.D11.cols()));
  }
  if (w_side) {
    r.B1 = hstack(hstack(r.B1, eps * Matrix::Identity(n, n)), Matrix::Zero(n, ny));
    r.D21 = hstack(hstack(r.D21, Matrix::Zero(ny, n)), eps * Matrix::Identity(ny, ny));
    r.D11 = hstack(r.D11, Matrix::Zero(r.D11.rows(), n + ny));
  }
  return r;
}

// ---------------------------------------------------------------------------------------
// Normalization: z~ = Qz' z, w = Qw w~ (orthogonal), u = Tu u~, y~ = Ty y, giving
// D12 = [0; I] and D21 = [0 I] exactly.
struct Normalized {
  Plant plant;
  Matrix Tu, Ty;
};

Normalized normalize(const Plant& p) {
  const Index nz = p.nz(), nu = p.nu(), nw = p.nw(), ny = p.ny();
  Normalized out;
  const Eigen::JacobiSVD<Matrix> s12(p.D12, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::JacobiSVD<Matrix> s21(p.D21, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Matrix Qz = hstack(s12.matrixU().rightCols(nz - nu), s12.matrixU().leftCols(nu));
  const Matrix Qw = hstack(s21.matrixV().rightCols(nw - ny), s21.matrixV().leftCols(ny));
  out.Tu = s12.matrixV() * s12.singularValues().cwiseInverse().asDiagonal();
  out.Ty = s21.singularValues().cwiseInverse().asDiagonal() * s21.matrixU().transpose();
  Plant& q = out.plant;
  q.A = p.A;
  q.B1 = p.B1 * Qw;
  q.B2 = p.B2 * out.Tu;
  q.C1 = Qz.transpose() * p.C1;
  q.C2 = out.Ty * p.C2;
  q.D11 = Qz.transpose() * p.D11 * Qw;
  q.D12 = vstack(Matrix::Zero(nz - nu, nu), Matrix::Identity(nu, nu));
  q.D21 = hstack(Matrix::Zero(ny, nw - ny), Matrix::Identity(ny, ny));
  return out;
}

// Parrott bound of the normalized D11: gamma must exceed
// max(sigma_max[D1111 D1112], sigma_max[D1111; D1121]) (the rows z cannot reach, the columns
// y cannot see).
double parrott_bound(const Plant& q) {
  const Index rows = q.nz() - q.nu(), cols = q.nw() - q.ny();
  return std::max(norm2(q.D11.topRows(rows)), norm2(q.D11.leftCols(cols)));
}

// ---------------------------------------------------------------------------------------
// The test at one gamma.

// rho(X Y) = lambda_max(X^1/2 Y X^1/2) (symmetric, X >= 0 clipped at 0).
double spectral_radius_xy(const Matrix& X, const Matrix& Y) {
  if (X.size() == 0) return 0.0;
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(0.5 * (X + X.transpose()));
  const Vector root = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  const Matrix half = eig.eigenvectors() * root.asDiagonal() * eig.eigenvectors().transpose();
  const Matrix M = half * (0.5 * (Y + Y.transpose())) * half;
  const Eigen::SelfAdjointEigenSolver<Matrix> m(0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
  return std::max(0.0, m.eigenvalues()(m.eigenvalues().size() - 1));
}

double max_real_part(const Matrix& M) {
  if (M.size() == 0) return -kInf;
  return Eigen::EigenSolver<Matrix>(M, false).eigenvalues().real().maxCoeff();
}

struct GammaSolution {
  Matrix X, Y;  // the stabilizing solutions
  Matrix F;     // (nw + nu) x n: -Rx^-1 (D1.'C1 + B'X), B = [B1 B2]
  Matrix L;     // n x (nz + ny): -(B1 D.1' + Y C') Ry^-1, C = [C1; C2]
};

// X equation: A'X + XA + C1'C1 - (XB + C1'D1.) R^-1 (B'X + D1.'C1) = 0,
// B = [B1 B2], D1. = [D11 D12], R = D1.'D1. - diag(gamma^2 I, 0), solved with w scaled by
// gamma (B1 / gamma, D11 / gamma, R = D1.'D1. - diag(I, 0)): the same X, and R keeps a
// condition number of O(1) at any gamma instead of gamma^2 (at gamma = 1e8 the unscaled R is
// singular to working precision for the CARE backends). The solver's K is then T^-1 times the
// unscaled one, T = diag(I / gamma, I): unscale_gain undoes it.
solvers::RiccatiProblem x_problem(const Plant& q, double gamma) {
  solvers::RiccatiProblem problem;
  const Matrix D1 = hstack(q.D11 / gamma, q.D12);
  problem.A = q.A;
  problem.B = hstack(q.B1 / gamma, q.B2);
  problem.Q = q.C1.transpose() * q.C1;
  problem.Q = 0.5 * (problem.Q + problem.Q.transpose()).eval();
  problem.S = q.C1.transpose() * D1;
  problem.R = D1.transpose() * D1;
  problem.R.topLeftCorner(q.nw(), q.nw()) -= Matrix::Identity(q.nw(), q.nw());
  problem.R = 0.5 * (problem.R + problem.R.transpose()).eval();
  return problem;
}

// Y equation, the dual: AY + YA' + B1B1' - (YC' + B1D.1') R~^-1 (CY + D.1B1') = 0,
// C = [C1; C2], D.1 = [D11; D21], R~ = D.1 D.1' - diag(gamma^2 I, 0), z scaled by gamma alike.
solvers::RiccatiProblem y_problem(const Plant& q, double gamma) {
  solvers::RiccatiProblem problem;
  const Matrix D1 = vstack(q.D11 / gamma, q.D21);
  problem.A = q.A.transpose();
  problem.B = vstack(q.C1 / gamma, q.C2).transpose();
  problem.Q = q.B1 * q.B1.transpose();
  problem.Q = 0.5 * (problem.Q + problem.Q.transpose()).eval();
  problem.S = q.B1 * D1.transpose();
  problem.R = D1 * D1.transpose();
  problem.R.topLeftCorner(q.nz(), q.nz()) -= Matrix::Identity(q.nz(), q.nz());
  problem.R = 0.5 * (problem.R + problem.R.transpose()).eval();
  return problem;
}

// The unscaled gain R^-1 (B'X + S') from the solver's: its first `scaled` rows over gamma.
Matrix unscale_gain(Matrix K, Index scaled, double gamma) {
  K.topRows(scaled) /= gamma;
  return K;
}

// One Riccati side: stabilizing solution (the solver decides whether the Hamiltonian has
// eigenvalues on the axis, against their error bounds), then X >= 0 against the rounding of
// the solve (hinf_psd.hpp). Returns false and fills failed_test / detail on the first failure.
bool riccati_side(const solvers::RiccatiProblem& problem, const std::string& side,
                  const solvers::RiccatiOptions& options, GammaTest& t, solvers::RiccatiResult* out,
                  double* logged_min, double* residual) {
  const std::string name = side == "x" ? "X" : "Y";
  *out = solvers::solve_care(problem, options);
  *residual = out->relative_residual;
  if (out->status == solvers::Status::eigenvalues_on_axis) {
    t.failed_test = side + "_hamiltonian_axis";
    t.detail = "the " + name + " Hamiltonian has eigenvalues on the imaginary axis: " + out->message;
    return false;
  }
  // ill_conditioned: solved, but the forward-error estimate is >= 1. The solution is still
  // used: every later test (X >= 0 against its rounding floor, the closed loops, rho(XY)) and
  // the final closed-loop verification decide on what it actually does, so an ill-conditioned
  // but correct X (an eps-regularized side, rcond ~ 1e-21) is not a false "infeasible".
  const Index n = problem.A.rows(), m = problem.B.cols();
  const bool usable = out->ok() || (out->status == solvers::Status::ill_conditioned &&
                                    out->X.rows() == n && out->X.cols() == n &&
                                    out->K.rows() == m && out->K.cols() == n &&
                                    out->X.allFinite() && out->K.allFinite());
  if (!usable) {
    t.failed_test = side + "_riccati";
    t.detail = "no stabilizing " + name + ": " + out->message;
    return false;
  }
  const detail::PsdVerdict psd = detail::psd_check(problem, *out);
  *logged_min = psd.relative;
  if (!psd.holds) {
    t.failed_test = side + "_not_psd";
    t.detail = name + " has the eigenvalue " + fmt(psd.lambda_min) + " < 0 (relative " +
               fmt(psd.relative) + (psd.floor > 0.0 ? ", rounding floor " + fmt(psd.floor) : "") +
               ")";
    return false;
  }
  return true;
}

GammaTest test_gamma(const Plant& q, double gamma, double parrott,
                     const solvers::RiccatiOptions& options, GammaSolution* solution) {
  GammaTest t;
  t.gamma = gamma;
  if (!(gamma > parrott * (1.0 + 16.0 * kEps)) || !(gamma > 0.0)) {
    t.failed_test = "feedthrough_bound";
    t.detail = "gamma <= " + fmt(parrott) +
               " = max(sigma_max[D1111 D1112], sigma_max[D1111; D1121]) (Parrott bound)";
    return t;
  }
  solvers::RiccatiResult rx, ry;
  if (!riccati_side(x_problem(q, gamma), "x", options, t, &rx, &t.x_min_eigenvalue, &t.x_residual))
    return t;
  if (!riccati_side(y_problem(q, gamma), "y", options, t, &ry, &t.y_min_eigenvalue, &t.y_residual))
    return t;
  // Implied by X, Y >= 0 stabilizing (Zhou-Doyle-Glover 1996, ch. 16), checked because a
  // breakdown of the solver near the optimum shows here first: A + B2 F2 and A + L2 C2 stable.
  const Matrix Kx = unscale_gain(rx.K, q.nw(), gamma), Ky = unscale_gain(ry.K, q.nz(), gamma);
  const Matrix F2 = -Kx.bottomRows(q.nu()), L2 = -Ky.bottomRows(q.ny()).transpose();
  const double x_margin = -max_real_part(q.A + q.B2 * F2);
  const double y_margin = -max_real_part(q.A + L2 * q.C2);
  t.closed_loop_margin = std::min(x_margin, y_margin);
  if (!(t.closed_loop_margin > 0.0)) {
    t.failed_test = "closed_loop";
    t.detail = x_margin > 0.0 ? "A + L2 C2 has an eigenvalue with Re = " + fmt(-y_margin)
                              : "A + B2 F2 has an eigenvalue with Re = " + fmt(-x_margin);
    return t;
  }
  const double rho = spectral_radius_xy(rx.X, ry.X);
  t.spectral_radius = rho / (gamma * gamma);
  if (!(t.spectral_radius < 1.0 - kRadiusMargin)) {
    t.failed_test = "spectral_radius";
    t.detail = "rho(XY) = " + fmt(rho) + " >= gamma^2 = " + fmt(gamma * gamma);
    return t;
  }
  t.feasible = true;
  if (solution != nullptr) {
    solution->X = rx.X;
    solution->Y = ry.X;
    solution->F = -Kx;
    solution->L = -Ky.transpose();
  }
  return t;
}

// ---------------------------------------------------------------------------------------
// The controller.

// The central (Q = 0) controller for the normalized plant, in descriptor form
//   E xk' = Ae xk + Be y,  u = Ce xk + De y,  E = I - gamma^-2 Y X,
// obtained from the Glover-Doyle formulas (A^ = A + B F + B^1 D^21^-1 C^2, ...) by multiplying
// the state equation by Z^-1 = E; the factors D^12, D^21 cancel for Q = 0:
//   De = -D1122 - D1121 D1111' (gamma^2 I - D1111 D1111')^-1 D1112
//   Be = -L2 + (B2 + L12) De,  Ae = E (A + B F) - Be (C2 + F12),  Ce = F2 - De (C2 + F12).
// E is then reduced by its SVD: states along singular values below kDescriptorRcond sigma_1
// are residualized (the descriptor limit of Gahinet-Apkarian 1994), the rest scaled by
// Sigma^-1, which is well conditioned by construction.
StateSpace central_controller(const Plant& q, double gamma, const GammaSolution& s,
                              Index* residualized) {
  const Index n = q.n(), nw = q.nw(), nu = q.nu(), nz = q.nz(), ny = q.ny();
  const Index r1 = nz - nu, c1 = nw - ny;
  const Matrix D1111 = q.D11.topLeftCorner(r1, c1), D1112 = q.D11.topRightCorner(r1, ny);
  const Matrix D1121 = q.D11.bottomLeftCorner(nu, c1), D1122 = q.D11.bottomRightCorner(nu, ny);
  Matrix De = -D1122;
  if (r1 > 0 && c1 > 0) {
    const Matrix G = gamma * gamma * Matrix::Identity(r1, r1) - D1111 * D1111.transpose();
    De -= D1121 * D1111.transpose() * G.llt().solve(D1112);
  }
  const Matrix F12 = s.F.middleRows(c1, ny), F2 = s.F.bottomRows(nu);
  const Matrix L12 = s.L.middleCols(r1, nu), L2 = s.L.rightCols(ny);
  const Matrix E = Matrix::Identity(n, n) - s.Y * s.X / (gamma * gamma);
  const Matrix C2F = q.C2 + F12;
  const Matrix Be = -L2 + (q.B2 + L12) * De;
  const Matrix Ae = E * (q.A + hstack(q.B1, q.B2) * s.F) - Be * C2F;
  const Matrix Ce = F2 - De * C2F;

  *residualized = 0;
  if (n == 0) return StateSpace::gain(De);
  const Eigen::JacobiSVD<Matrix> svd(E, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vector& sigma = svd.singularValues();
  Index r = 0;
  while (r < n && sigma(r) > kDescriptorRcond * sigma(0)) ++r;
  const Matrix At = svd.matrixU().transpose() * Ae * svd.matrixV();
  const Matrix Bt = svd.matrixU().transpose() * Be;
  const Matrix Ct = Ce * svd.matrixV();
  Matrix Ak = At.topLeftCorner(r, r), Bk = Bt.topRows(r), Ck = Ct.leftCols(r), Dk = De;
  if (r < n) {
    // 0 = A21 xi1 + A22 xi2 + B2 y: eliminate xi2.
    const Index f = n - r;
    const Eigen::ColPivHouseholderQR<Matrix> a22(At.bottomRightCorner(f, f));
    const Matrix Ta = a22.solve(At.bottomLeftCorner(f, r));
    const Matrix Tb = a22.solve(Bt.bottomRows(f));
    Ak -= At.topRightCorner(r, f) * Ta;
    Bk -= At.topRightCorner(r, f) * Tb;
    Ck -= Ct.rightCols(f) * Ta;
    Dk -= Ct.rightCols(f) * Tb;
    *residualized = f;
  }
  const Vector inv = sigma.head(r).cwiseInverse();
  return StateSpace(inv.asDiagonal() * Ak, inv.asDiagonal() * Bk, Ck, Dk);
}

// ---------------------------------------------------------------------------------------
// Options and input.

std::string validate(const StateSpace& plant, Index nmeas, Index ncon,
                     const HinfSynthesisOptions& o) {
  // At least one disturbance and one performance output must remain.
  if (ncon < 1 || ncon >= plant.num_inputs())
    return "ncon: expected 1.." + std::to_string(plant.num_inputs() - 1) +
           " controls (the plant has " + std::to_string(plant.num_inputs()) + " inputs), got " +
           std::to_string(ncon);
  if (nmeas < 1 || nmeas >= plant.num_outputs())
    return "nmeas: expected 1.." + std::to_string(plant.num_outputs() - 1) +
           " measurements (the plant has " + std::to_string(plant.num_outputs()) +
           " outputs), got " + std::to_string(nmeas);
  if (!(o.relative_tolerance >= 1e-14 && o.relative_tolerance <= 0.5))
    return "relative_tolerance: expected a value in [1e-14, 0.5], got " +
           format_double(o.relative_tolerance);
  if (!(o.suboptimality >= 0.0 && std::isfinite(o.suboptimality)))
    return "suboptimality: expected a finite delta >= 0, got " + format_double(o.suboptimality);
  if (!(o.gamma_max >= 0.0 && std::isfinite(o.gamma_max)))
    return "gamma_max: expected a finite value >= 0 (0 = automatic), got " +
           format_double(o.gamma_max);
  if (!(o.fixed_gamma >= 0.0 && std::isfinite(o.fixed_gamma)))
    return "fixed_gamma: expected a finite value >= 0 (0 = bisection), got " +
           format_double(o.fixed_gamma);
  if (o.max_iterations < 1)
    return "max_iterations: expected >= 1, got " + std::to_string(o.max_iterations);
  if (!std::isfinite(o.regularization))
    return "regularization: expected a finite eps (0 none, > 0 this eps, < 0 automatic)";
  return "";
}

// The controller found for the continuous, D22-free, un-regularized problem -> the plant's:
// un-normalize, undo the loop shift, and map back to discrete time.
StateSpace plant_controller(const StateSpace& normalized_controller, const Normalized& nrm,
                            const Matrix& D22, double sample_time) {
  const StateSpace& k = normalized_controller;
  StateSpace K(k.A(), k.B() * nrm.Ty, nrm.Tu * k.C(), nrm.Tu * k.D() * nrm.Ty);
  if (D22.size() > 0 && D22.cwiseAbs().maxCoeff() > 0.0) {
    // y = y0 + D22 u and u = K0 y0: u = K0 (y - D22 u), the negative feedback of K0 with D22.
    K = feedback(K, StateSpace::gain(D22), -1);
  }
  if (sample_time > 0.0) K = c2d(K, sample_time, DiscretizationMethod::kTustin);
  return K;
}

enum class DesignOutcome { verified, infeasible, failed };

// The central controller at gamma and its independent check on the plant as given (closed
// loop stable, ||T_zw||_inf <= gamma (1 + tol) by hinf_norm). Fills result (controller, X, Y,
// closed-loop numbers; status and message when the check fails).
template <typename Test>
DesignOutcome design_and_verify(const StateSpace& plant, const Plant& q, const Normalized& nrm,
                                const Matrix& D22, const Domain& domain, Index nmeas, Index ncon,
                                double gamma, const HinfSynthesisOptions& options, Test& test,
                                OutputFeedbackResult& result) {
  GammaSolution solution;
  if (!test(gamma, &solution)) return DesignOutcome::infeasible;
  result.X = solution.X;
  result.Y = solution.Y;
  Index residualized = 0;
  const StateSpace normalized_controller = central_controller(q, gamma, solution, &residualized);
  result.residualized_states = residualized;
  try {
    result.controller = plant_controller(normalized_controller, nrm, D22, plant.sample_time());
  } catch (const InvalidInput& e) {
    result.status = HinfSynthesisStatus::verification_failed;
    result.message =
        std::string("the controller at gamma = ") + fmt(gamma) + " could not be formed: " + e.what();
    return DesignOutcome::failed;
  }
  {
    std::vector<std::string> in(plant.output_names().end() - nmeas, plant.output_names().end());
    std::vector<std::string> out(plant.input_names().end() - ncon, plant.input_names().end());
    result.controller.set_input_names(in);
    result.controller.set_output_names(out);
  }
  GammaTest& final_test = result.log.back();
  StateSpace closed = StateSpace::gain(Matrix::Zero(0, 0));
  try {
    closed = lft_lower(plant, result.controller, nmeas, ncon);
  } catch (const InvalidInput& e) {
    result.status = HinfSynthesisStatus::verification_failed;
    result.message = std::string("closed loop: ") + e.what();
    return DesignOutcome::failed;
  }
  const double margin = stability_margin(closed);
  result.closed_loop_max_real_pole = domain.discrete() ? margin - 1.0 : margin;
  final_test.closed_loop_margin = -result.closed_loop_max_real_pole;
  if (!is_stable(closed)) {
    final_test.feasible = false;
    final_test.failed_test = "closed_loop";
    final_test.detail = "closed loop unstable";
    result.status = HinfSynthesisStatus::verification_failed;
    result.message = "verification failed: the closed loop at gamma = " + fmt(gamma) +
                     " is unstable (" + (domain.discrete() ? "max |pole| - 1 = " : "max Re pole = ") +
                     fmt(result.closed_loop_max_real_pole) + ")";
    return DesignOutcome::failed;
  }
  HinfNormOptions norm_options;
  norm_options.relative_tolerance = 1e-10;
  const HinfNormResult norm = hinf_norm(closed, norm_options);
  result.closed_loop_hinf = norm.norm;
  const double tolerance = std::max(options.relative_tolerance, 1e-8);
  if (norm.status != HinfNormStatus::ok || !(norm.norm <= gamma * (1.0 + tolerance))) {
    final_test.feasible = false;
    final_test.failed_test = "closed_loop";
    final_test.detail = "||T_zw||_inf = " + fmt(norm.norm) + " > gamma";
    result.status = HinfSynthesisStatus::verification_failed;
    result.message = "verification failed: ||T_zw||_inf = " + fmt(norm.norm) + " (" +
                     to_string(norm.status) + ") exceeds gamma (1 + " + fmt(tolerance) +
                     ") = " + fmt(gamma * (1.0 + tolerance));
    return DesignOutcome::failed;
  }
  return DesignOutcome::verified;
}

}  // namespace

OutputFeedbackResult hinf_output_feedback(const StateSpace& plant, Index nmeas, Index ncon,
                                          const HinfSynthesisOptions& options) {
  OutputFeedbackResult result;
  result.message = validate(plant, nmeas, ncon, options);
  if (!result.message.empty()) return result;  // invalid_input

  const Domain domain{plant.sample_time()};
  StateSpace continuous = plant;
  if (domain.discrete()) {
    try {
      continuous = d2c(plant, DiscretizationMethod::kTustin);
    } catch (const InvalidInput& e) {
      result.message = std::string("bilinear transform of the discrete plant: ") + e.what();
      return result;
    }
  }
  Matrix D22;
  const Plant original = split(continuous, nmeas, ncon, &D22);

  // Structural assumptions, all of them, before any iteration.
  result.assumptions = check_assumptions(original, domain);
  using AI = AssumptionIndex;
  const auto& checks = result.assumptions;
  const bool z_singular = !checks[AI::d12_rank].holds || !checks[AI::zeros12].holds;
  const bool w_singular = !checks[AI::d21_rank].holds || !checks[AI::zeros21].holds;
  Plant design = original;
  std::string warning;
  for (std::size_t i : {AI::stabilizable, AI::detectable}) {
    if (!checks[i].holds) {
      result.status = HinfSynthesisStatus::assumption_failed;
      result.message = "assumption failed: " + checks[i].name + ": " + checks[i].detail;
      return result;
    }
  }
  if (z_singular || w_singular) {
    if (options.regularization == 0.0) {
      for (const AssumptionCheck& c : checks) {
        if (c.holds) continue;
        result.status = HinfSynthesisStatus::assumption_failed;
        result.message = "assumption failed: " + c.name + ": " + c.detail +
                         " (singular problem: regularize with eps, e.g. --regularize auto)";
        return result;
      }
    }
    const double eps =
        options.regularization > 0.0 ? options.regularization : auto_regularization(original);
    design = regularize(original, eps, z_singular, w_singular);
    result.regularization = eps;
    warning = "singular problem (" +
              std::string(z_singular && w_singular ? "D12 and D21 sides"
                          : z_singular             ? "D12 side"
                                                   : "D21 side") +
              ") regularized with eps = " + fmt(eps) +
              ": gamma is an upper bound on the optimum of the original plant";
    const std::vector<AssumptionCheck> again = check_assumptions(design, domain);
    for (const AssumptionCheck& c : again) {
      if (c.holds) continue;
      result.status = HinfSynthesisStatus::assumption_failed;
      result.message = "assumption failed after regularization with eps = " + fmt(eps) + ": " +
                       c.name + ": " + c.detail;
      return result;
    }
    for (std::size_t i : {AI::d12_rank, AI::d21_rank, AI::zeros12, AI::zeros21})
      if (!result.assumptions[i].holds)
        result.assumptions[i].detail += "; regularized with eps = " + fmt(eps);
  }

  const Normalized nrm = normalize(design);
  const Plant& q = nrm.plant;
  const double parrott = parrott_bound(q);
  int tests = 0;
  auto test = [&](double gamma, GammaSolution* solution) {
    ++tests;
    result.log.push_back(test_gamma(q, gamma, parrott, options.riccati, solution));
    return result.log.back().feasible;
  };
  auto infeasible = [&](const std::string& what) {
    const GammaTest& t = result.log.back();
    result.status = HinfSynthesisStatus::infeasible;
    result.message =
        what + fmt(t.gamma) + " is not achievable: " + t.failed_test + " (" + t.detail + ")";
    if (!warning.empty()) result.message += "; " + warning;
  };

  // Bracketing and bisection: lo infeasible (or the Parrott bound), hi feasible.
  double hi = 0.0;
  if (options.fixed_gamma > 0.0) {
    if (!test(options.fixed_gamma, nullptr)) {
      infeasible("gamma = ");
      return result;
    }
    hi = options.fixed_gamma;
  } else {
    double lo = parrott;
    if (options.gamma_max > 0.0) {
      if (!test(options.gamma_max, nullptr)) {
        infeasible("even gamma_max = ");
        return result;
      }
      hi = options.gamma_max;
    } else {
      // Upward by doubling from just above the Parrott bound (or 1).
      double gamma = std::max(1.0, 2.0 * parrott);
      while (!test(gamma, nullptr)) {
        lo = gamma;
        if (gamma > 1e12 * std::max(1.0, parrott) || tests >= options.max_iterations) {
          infeasible("even gamma = ");
          return result;
        }
        gamma *= 2.0;
      }
      hi = gamma;
    }
    // Downward by factors of 10 while no infeasible gamma > 0 is known (D11 gives no bound).
    while (lo <= 0.0 && tests < options.max_iterations) {
      const double gamma = hi / 10.0;
      if (!test(gamma, nullptr)) {
        lo = gamma;
      } else {
        hi = gamma;
        if (hi < 1e-14 * std::max(1.0, options.gamma_max)) break;  // gamma_opt = 0 in effect
      }
    }
    while (hi > lo * (1.0 + options.relative_tolerance) && lo > 0.0) {
      if (tests >= options.max_iterations) {
        result.status = HinfSynthesisStatus::not_converged;
        result.gamma_opt = hi;
        result.message = "bisection stopped after " + std::to_string(tests) +
                         " gamma tests with gamma in (" + fmt(lo) + ", " + fmt(hi) + "]";
        return result;
      }
      const double gamma = std::sqrt(lo * hi);
      if (test(gamma, nullptr))
        hi = gamma;
      else
        lo = gamma;
    }
    result.gamma_opt = hi;
  }

  // The controller at (1 + delta) gamma_opt, verified on the plant as given. Within the
  // bisection tolerance of gamma_opt the central controller is nearly singular (E = I -
  // gamma^-2 YX loses rank at the optimum) and its rounding can push ||T_zw|| past gamma or a
  // pole onto the axis; such a design point is backed off by factors of 2 in delta (at least
  // 10x the bisection tolerance, up to delta = 1, i.e. 2 gamma_opt), and the message says so.
  // Factors of 2, not 10: on an eps-regularized plant the central controller's verified norm
  // can jump with gamma (COMPleib AC18: 6.9 at gamma 5.932702, 5.89 at 5.9327024), so a coarse
  // ladder lands far above the gammas that do verify (10.8 where 5.8 verifies).
  const double designed = hi * (1.0 + options.suboptimality);
  const int bisection_tests = tests;
  double delta = options.suboptimality;
  std::string backoff;
  for (int attempt = 0;; ++attempt) {
    result.gamma = hi * (1.0 + delta);
    const DesignOutcome outcome = design_and_verify(plant, q, nrm, D22, domain, nmeas, ncon,
                                                    result.gamma, options, test, result);
    if (outcome == DesignOutcome::verified) break;
    // Above gamma_opt a failed test is rounding (feasibility is monotone in gamma), so it is
    // backed off like a failed verification; only the last attempt's failure is reported.
    if (options.fixed_gamma > 0.0 || attempt >= kMaxBackoffs || delta >= 1.0) {
      if (outcome == DesignOutcome::infeasible) infeasible("the design gamma = ");
      return result;
    }
    const GammaTest& last = result.log.back();
    backoff = outcome == DesignOutcome::infeasible
                  ? "the test at gamma = " + fmt(result.gamma) + " failed (" + last.failed_test +
                        ": " + last.detail + ") above gamma_opt; designed at gamma = "
                  : "the controller at gamma = " + fmt(result.gamma) +
                        " failed its verification (" + result.message + "); designed at gamma = ";
    delta = std::min(1.0, std::max(2.0 * delta, 10.0 * options.relative_tolerance));
  }
  if (!backoff.empty()) warning = backoff + fmt(result.gamma) + " instead of " + fmt(designed) +
                                  (warning.empty() ? "" : "; " + warning);
  const Index residualized = result.residualized_states;
  result.status = HinfSynthesisStatus::ok;
  std::ostringstream msg;
  msg.precision(7);
  if (options.fixed_gamma > 0.0)
    msg << "gamma = " << result.gamma << " achievable";
  else
    msg << "gamma_opt = " << result.gamma_opt << " (relative tolerance "
        << options.relative_tolerance << ", " << bisection_tests << " gamma tests)";
  msg << "; controller (" << result.controller.num_states() << " states";
  if (residualized > 0) msg << ", " << residualized << " residualized";
  msg << ") at gamma = " << result.gamma << ": ||T_zw||_inf = " << result.closed_loop_hinf << ", "
      << (domain.discrete() ? "max |pole| - 1 = " : "max Re pole = ")
      << result.closed_loop_max_real_pole;
  if (!warning.empty()) msg << "; " << warning;
  result.message = msg.str();
  return result;
}

}  // namespace kestrel::lti
