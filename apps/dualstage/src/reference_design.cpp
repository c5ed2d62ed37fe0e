#include "kestrel/dualstage/reference_design.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/solvers/riccati.hpp"
#include "kestrel/weights/performance_weight.hpp"

namespace kestrel::dualstage {

lti::StateSpace biquad_weight(double k, double f1_hz, double zeta1, double f2_hz, double zeta2) {
  const double w1 = 2.0 * std::numbers::pi * f1_hz, w2 = 2.0 * std::numbers::pi * f2_hz;
  const double g = k * (w2 * w2) / (w1 * w1);
  // States scaled by w2 (x1 = q w2^2, x2 = q' w2) to keep A of order w2.
  Matrix A(2, 2), B(2, 1), C(1, 2), D(1, 1);
  A << 0.0, w2, -w2, -2.0 * zeta2 * w2;
  B << 0.0, w2;
  C << g * (w1 * w1 - w2 * w2) / (w2 * w2), g * 2.0 * (zeta1 * w1 - zeta2 * w2) / w2;
  D << g;
  return lti::StateSpace(A, B, C, D);
}

namespace {

struct Augmented {
  Matrix A, B1, B2, C1, D12;
};

Augmented augmented_plant(const lti::StateSpace& W1, const lti::StateSpace& W2) {
  const Index n1 = W1.num_states(), n2 = W2.num_states(), n = 4 + n1 + n2;
  Matrix D = Matrix::Zero(4, 2);
  D(1, 0) = D(3, 0) = D(3, 1) = 1.0;
  Matrix Ce = Matrix::Zero(2, 4);
  Ce(0, 2) = Ce(1, 0) = 1.0;
  Augmented p;
  p.A = Matrix::Zero(n, n);
  p.A(0, 1) = p.A(2, 3) = 1.0;
  p.A.block(4, 4, n1, n1) = W1.A();
  p.A.block(4 + n1, 0, n2, 4) = W2.B() * Ce;
  p.A.bottomRightCorner(n2, n2) = W2.A();
  p.B1 = Matrix::Zero(n, 2);
  p.B1.topRows(4) = D;
  p.B2 = Matrix::Zero(n, 2);
  p.B2.topRows(4) = -D;
  p.B2.middleRows(4, n1) = W1.B();
  p.C1 = Matrix::Zero(4, n);
  p.C1.block(0, 4, 2, n1) = W1.C();
  p.C1.block(2, 0, 2, 4) = W2.D() * Ce;
  p.C1.block(2, 4 + n1, 2, n2) = W2.C();
  p.D12 = Matrix::Zero(4, 2);
  p.D12.topRows(2) = W1.D();
  return p;
}

// The H-inf ARE at gamma with w scaled by 1/gamma and v by Sv = diag(1/sqrt(R_ii)) (section 5).
bool solve_at(const Augmented& p, double gamma, Matrix* X, Matrix* K) {
  const Matrix R = p.D12.transpose() * p.D12;
  Vector sv(2);
  for (Index i = 0; i < 2; ++i) sv(i) = 1.0 / std::sqrt(R(i, i));
  const Matrix Sv = sv.asDiagonal();
  const Index n = p.A.rows();
  solvers::RiccatiProblem problem;
  problem.A = p.A;
  problem.B.resize(n, 4);
  problem.B << p.B1 / gamma, p.B2 * Sv;
  problem.Q = p.C1.transpose() * p.C1;
  problem.R = Matrix::Zero(4, 4);
  problem.R.topLeftCorner(2, 2) = -Matrix::Identity(2, 2);
  problem.R.bottomRightCorner(2, 2) = Sv * R * Sv;
  problem.S = Matrix::Zero(n, 4);
  problem.S.rightCols(2) = p.C1.transpose() * p.D12 * Sv;
  solvers::RiccatiOptions options;
  options.estimate_condition = false;
  const solvers::RiccatiResult result = solvers::solve_care(problem, options);
  if (!result.ok()) return false;
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(result.X);
  if (eig.eigenvalues().minCoeff() < -1e-9 * std::max(1.0, eig.eigenvalues().cwiseAbs().maxCoeff()))
    return false;
  const Matrix Rs = Sv * R * Sv;
  const Matrix Kbar = -Rs.ldlt().solve(Sv * p.B2.transpose() * result.X +
                                       Sv * p.D12.transpose() * p.C1);
  const Matrix Kv = Sv * Kbar;
  const ComplexVector poles = lti::sorted_eigenvalues(p.A + p.B2 * Kv);
  if (poles.real().maxCoeff() >= 0.0) return false;
  *X = result.X;
  *K = Kv;
  return true;
}

}  // namespace

Design reference_design(const PlantParameters& nominal, double control_period) {
  Design design;
  design.nominal = nominal;
  design.control_period = control_period;
  const double gimbal_scale = 8.0, lens_scale = 22.0;
  const lti::StateSpace WG = biquad_weight(gimbal_scale * 5.12e-5, 270.0, 0.2, 108.0, 0.3);
  const lti::StateSpace WM = biquad_weight(lens_scale * 2.66e-7, 1350.0, 1.0, 540.0, 0.3);
  design.W1 = lti::append(WG, WM);
  const lti::StateSpace w2 =
      weights::first_order_performance_weight(weights::kSeedW2PeakSensitivity,
                                              weights::kSeedW2Bandwidth,
                                              weights::kSeedW2DcSensitivity)
          .model;
  design.W2 = lti::append(w2, w2);
  const Augmented p = augmented_plant(design.W1, design.W2);
  Matrix Bw(p.A.rows(), 4);
  Bw << p.B1, p.B2;
  Matrix Dw = Matrix::Zero(4, 4);
  Dw.rightCols(2) = p.D12;
  design.augmented = lti::StateSpace(p.A, Bw, p.C1, Dw);

  // Bisection on log gamma for the smallest feasible gamma; design at 2 gamma_min.
  Matrix X, K;
  double hi = 1e-3;
  int tries = 0;
  while (!solve_at(p, hi, &X, &K)) {
    hi *= 4.0;
    if (++tries > 20) throw std::runtime_error("reference_design: no feasible gamma");
  }
  double lo = hi / 1e4;
  for (int i = 0; i < 40 && hi / lo > 1.0 + 1e-4; ++i) {
    const double mid = std::sqrt(lo * hi);
    Matrix Xm, Km;
    const bool ok = solve_at(p, mid, &Xm, &Km);
    design.gamma_log.push_back({mid, ok, ok ? "" : "x_riccati", ""});
    (ok ? hi : lo) = mid;
  }
  design.gamma_opt = hi;
  design.gamma = 2.0 * hi;
  if (!solve_at(p, design.gamma, &design.P, &design.K))
    throw std::runtime_error("reference_design: gamma = 2 gamma_min is not feasible");
  design.adaptation = default_adaptation(nominal);
  return design;
}

}  // namespace kestrel::dualstage
