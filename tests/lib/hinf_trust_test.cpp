// Regressions of issue 18 ("no false infeasible") for the H-inf syntheses and the assumption
// module: feasibility monotone in gamma, a default design point that passes its own
// verification, lightly damped plants not mistaken for axis modes, thread safety.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/assumptions.hpp"
#include "kestrel/lti/hinf_norm.hpp"
#include "kestrel/lti/hinf_synthesis.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "test_support.hpp"

namespace kestrel::lti {
namespace {

// Mixed sensitivity (S/KS) of a resonant double integrator, inputs [r; u], outputs
// [z1; z2; e] with e = r - G u:
//   G(s)  = 1 / (s + 1e-3)^2 + 0.5 wn^2 / (s^2 + 2 zeta wn s + wn^2)   (rigid body + one mode,
//           the rigid-body poles moved from 0 to -1e-3, in modal form),
//   W1(s) = (s / M + wb) / (s + wb A)   with M = 2, A = 1e-4, wb = 1   (z1 = W1 e),
//   W2    = w2 (constant)                                              (z2 = W2 u).
// States [x_rigid, v_rigid, q, q', x_W1]. The rigid-body double pole at -1e-3 is a double
// zero of [A - sI, B1; C2, D21], at 1e-8 ||[A B1; C2 D21]|| for wn = 300.
StateSpace resonant_double_integrator(double wn, double w2, double zeta = 0.01) {
  const double a = 1e-3, M = 2.0, A_low = 1e-4, wb = 1.0, k = 0.5;
  Matrix A = Matrix::Zero(5, 5);
  A(0, 1) = 1.0;
  A(1, 0) = -a * a;
  A(1, 1) = -2.0 * a;
  A(2, 3) = 1.0;
  A(3, 2) = -wn * wn;
  A(3, 3) = -2.0 * zeta * wn;
  const Matrix CG = (Matrix(1, 5) << 1, 0, 1, 0, 0).finished();
  A.row(4) = -CG;  // x_W1' = -wb A x_W1 + e, e = r - CG x
  A(4, 4) = -wb * A_low;
  Matrix B = Matrix::Zero(5, 2);
  B(1, 1) = 1.0;
  B(3, 1) = k * wn * wn;
  B(4, 0) = 1.0;
  Matrix C = Matrix::Zero(3, 5);
  C.row(0) = -CG / M;
  C(0, 4) = wb * (1.0 - A_low / M);
  C.row(2) = -CG;
  Matrix D = Matrix::Zero(3, 2);
  D(0, 0) = 1.0 / M;
  D(1, 1) = w2;
  D(2, 0) = 1.0;
  return StateSpace(A, B, C, D);
}

void expect_verified(const StateSpace& plant, const OutputFeedbackResult& r) {
  ASSERT_TRUE(r.ok()) << r.message;
  const StateSpace loop = lft_lower(plant, r.controller, 1, 1);
  ASSERT_TRUE(is_stable(loop)) << r.message;
  const HinfNormResult norm = hinf_norm(loop);
  ASSERT_EQ(norm.status, HinfNormStatus::ok) << norm.message;
  EXPECT_LE(norm.norm, r.gamma * (1.0 + 1e-6)) << r.message;
}

TEST(HinfTrust, FeasibilityIsMonotoneInGammaAboveTheOptimum) {
  // Before: --suboptimal 0.05 and 0.2 answered "infeasible: y_not_psd" for a Y with an
  // eigenvalue of -8e-13 while 0.01, 0.1, 0.5 succeeded; psd_check's floor was 1e-8 ||Y||.
  const StateSpace plant = resonant_double_integrator(50.0, 0.1);
  const OutputFeedbackResult opt = hinf_output_feedback(plant, 1, 1);
  ASSERT_TRUE(opt.ok()) << opt.message;
  for (double delta : {1e-3, 3e-3, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 3.0, 30.0}) {
    HinfSynthesisOptions options;
    options.fixed_gamma = opt.gamma_opt * (1.0 + delta);
    const OutputFeedbackResult r = hinf_output_feedback(plant, 1, 1, options);
    EXPECT_TRUE(r.ok()) << "delta = " << delta << ": " << r.message;
    if (r.ok()) expect_verified(plant, r);
  }
}

TEST(HinfTrust, DefaultDesignPointPassesItsOwnVerification) {
  // Before: the controller at gamma_opt (delta = 0) failed its verification, by a relative
  // 1e-6 (||T_zw|| = 0.8776263 > 0.8776256) for wn = 50 and with ||T_zw|| = inf
  // (pole_on_boundary) for wn = 1000. Now the design point backs off until it verifies.
  for (double wn : {50.0, 1000.0}) {
    const StateSpace plant = resonant_double_integrator(wn, wn == 50.0 ? 0.1 : 1.0);
    const OutputFeedbackResult r = hinf_output_feedback(plant, 1, 1);
    SCOPED_TRACE("wn = " + std::to_string(wn));
    expect_verified(plant, r);
    EXPECT_GE(r.gamma, r.gamma_opt);
    EXPECT_LE(r.gamma, r.gamma_opt * 1.01);
  }
}

TEST(HinfTrust, RigidBodyPolesAtMinus1e3AreNotAxisZerosOfALargePlant) {
  // Before (wn = 300): "[A - jwI, B1; C2, D21] no zeros on the imaginary axis" failed at s = 0
  // for the double zero at -1e-3, which is 1e-8 of ||[A B1; C2 D21]||_F = 9e4.
  const StateSpace plant = resonant_double_integrator(300.0, 1.0);
  HinfSynthesisOptions options;
  options.suboptimality = 0.01;
  expect_verified(plant, hinf_output_feedback(plant, 1, 1, options));
}

// x = [q, q', f]: a mode at 1 rad/s with damping zeta beside a fast state at -1e4 that u
// drives and z sees; the mode is excited by w only and not seen by z1, so it is a zero of
// [A - sI, B2; C1, D12] (an unobservable mode of (C1, A)) and an eigenvalue pair of the X
// Hamiltonian.
StateFeedbackPlant lightly_damped_plant(double zeta) {
  StateFeedbackPlant p;
  p.A = Matrix::Zero(3, 3);
  p.A(0, 1) = 1.0;
  p.A(1, 0) = -1.0;
  p.A(1, 1) = -2.0 * zeta;
  p.A(2, 2) = -1e4;
  p.A(1, 2) = 1.0;  // the fast state drives the mode (the mode is controllable)
  p.B1 = (Matrix(3, 1) << 0, 1, 1).finished();
  p.B2 = (Matrix(3, 1) << 0, 0, 1e4).finished();
  p.C1 = (Matrix(2, 3) << 0, 0, 1, 0, 0, 0).finished();
  p.D12 = (Matrix(2, 1) << 0, 1).finished();
  return p;
}

TEST(HinfTrust, LightlyDampedModeIsNotOnTheImaginaryAxis) {
  // |Re| / |lambda| = 1e-7: real structures have 1e-4 .. 1e-7. Before: refused, |Re z| =
  // 1e-7 <= 1e-9 max(||A||_F, |z|) = 1e-5.
  const StateFeedbackPlant damped = lightly_damped_plant(1e-7);
  const ZerosResult zeros = invariant_zeros(StateSpace(damped.A, damped.B2, damped.C1, damped.D12));
  ASSERT_EQ(zeros.zeros.size(), 2);
  for (Index i = 0; i < 2; ++i) {
    EXPECT_NEAR(zeros.zeros(i).real(), -1e-7, 1e-12);
    EXPECT_LT(zeros.error_bounds(i), 1e-9) << "a simple zero is resolved to its rounding";
  }
  const AssumptionCheck check =
      check_no_axis_zeros("zeros", damped.A, damped.B2, damped.C1, damped.D12);
  EXPECT_TRUE(check.holds) << check.detail;
  const StateFeedbackResult r = hinf_state_feedback(damped);
  EXPECT_TRUE(r.ok()) << r.message;
  // The undamped mode is on the axis, and the check says where.
  const StateFeedbackPlant undamped = lightly_damped_plant(0.0);
  const AssumptionCheck axis =
      check_no_axis_zeros("zeros", undamped.A, undamped.B2, undamped.C1, undamped.D12);
  EXPECT_FALSE(axis.holds);
  ASSERT_EQ(axis.witnesses.size(), 2u);
  EXPECT_NEAR(std::abs(axis.witnesses[0].imag()), 1.0, 1e-12);
  EXPECT_EQ(hinf_state_feedback(undamped).status, HinfSynthesisStatus::assumption_failed);
}

TEST(HinfTrust, ModesAreLocatedAgainstTheirOwnErrorBounds) {
  // A well-conditioned pole with damping 1e-7 beside a pole at -1e6 is stable; the same pole
  // at Re = 1e-17 (rounding) is on the boundary; a Jordan block at -1e-3 (the rigid body) is
  // stable although its first-order bound is meaningless (the cluster bound, about 1e-8).
  Matrix A = Matrix::Zero(5, 5);
  A(0, 0) = -1e-7;
  A(0, 1) = 1.0;
  A(1, 0) = -1.0;
  A(1, 1) = -1e-7;
  A(2, 2) = -1e6;
  A(3, 3) = -1e-3;
  A(3, 4) = 1.0;
  A(4, 4) = -1e-3;
  for (const LocatedMode& mode : located_eigenvalues(A)) {
    EXPECT_EQ(mode.location, ModeLocation::stable)
        << mode.value << " bound " << mode.error_bound;
  }
  A(0, 0) = A(1, 1) = 1e-17;
  int boundary = 0;
  for (const LocatedMode& mode : located_eigenvalues(A))
    boundary += mode.location == ModeLocation::boundary ? 1 : 0;
  EXPECT_EQ(boundary, 2);
}

TEST(HinfTrust, StabilizabilityNamesTheModeWithItsPbhNumber) {
  // Diagonal A = diag(1, -1, 0) with B = e2: the modes 1 and 0 are uncontrollable and not
  // stable; each is named, and its PBH number is 0.
  Matrix A = Matrix::Zero(3, 3);
  A(0, 0) = 1.0;
  A(1, 1) = -1.0;
  const Matrix B = (Matrix(3, 1) << 0, 1, 0).finished();
  const AssumptionCheck check = check_stabilizable("(A, B) stabilizable", A, B);
  EXPECT_FALSE(check.holds);
  ASSERT_EQ(check.witnesses.size(), 2u);
  for (const Complex& mode : check.witnesses) EXPECT_LT(pbh_number(A, B, mode), 1e-15);
  EXPECT_FALSE(is_stabilizable(StateSpace(A, B, Matrix::Zero(0, 3), Matrix::Zero(0, 1))));
  // A lightly damped uncontrollable mode (-1e-7 +- j) is stable: stabilizable.
  Matrix L = Matrix::Zero(3, 3);
  L(0, 0) = L(1, 1) = -1e-7;
  L(0, 1) = 1.0;
  L(1, 0) = -1.0;
  L(2, 2) = -1e4;
  const Matrix b = (Matrix(3, 1) << 0, 0, 1).finished();
  EXPECT_TRUE(check_stabilizable("s", L, b).holds);
  L(0, 0) = L(1, 1) = 0.0;
  EXPECT_FALSE(check_stabilizable("s", L, b).holds);
}

TEST(HinfTrust, RegularizedSingularCompleibPlantsGetAVerifiedController) {
  // Before, with --regularize auto: AC18 (D21 side singular) ended in "even gamma = 1.1e12 is
  // not achievable: R: expected a nonsingular matrix for the CARE, rcond(R) = 8e-25" (R =
  // D'D - diag(gamma^2 I, 0) unscaled; now w and z are scaled by gamma), and after that in
  // y_riccati "forward error bound 2e4 >= 1" at every gamma (an ill-conditioned but usable Y,
  // now passed on to the later tests and the final verification).
  KESTREL_REQUIRE_SHARED(dir, "compleib/json");
  for (const char* name : {"AC18"}) {
    const io::ModelFile file = io::read_model(dir / (std::string(name) + ".json"));
    HinfSynthesisOptions options;
    options.regularization = -1.0;
    options.suboptimality = 1e-3;
    const OutputFeedbackResult r =
        hinf_output_feedback(file.model, file.partition->nmeas, file.partition->ncon, options);
    SCOPED_TRACE(name);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_GT(r.regularization, 0.0);
    const StateSpace loop =
        lft_lower(file.model, r.controller, file.partition->nmeas, file.partition->ncon);
    ASSERT_TRUE(is_stable(loop));
    EXPECT_LE(hinf_norm(loop).norm, r.gamma * (1.0 + 1e-6));
    // The design point backs off in factors of 2 past controllers that fail their
    // verification (AC18's verified norm jumps with gamma near the optimum: 6.08 at 5.3988,
    // 5.89 at 5.93270, 6.90 at 5.932702); the old factor-10 ladder designed at 10.79 = 2.0
    // gamma_opt, and a finer ladder that stopped at the first failed test gave a false
    // "infeasible" at 5.404 > gamma_opt.
    EXPECT_LE(r.gamma, 1.05 * r.gamma_opt);
  }
}

TEST(HinfTrust, TwoSynthesesOnTwoThreadsGiveIdenticalResults) {
  // The Schur selection of the stabilizability test used a mutable global threshold.
  const StateSpace a = resonant_double_integrator(50.0, 0.1);
  const StateSpace b = resonant_double_integrator(1000.0, 1.0);
  HinfSynthesisOptions options;
  options.suboptimality = 0.01;
  const OutputFeedbackResult ref_a = hinf_output_feedback(a, 1, 1, options);
  const OutputFeedbackResult ref_b = hinf_output_feedback(b, 1, 1, options);
  for (int round = 0; round < 3; ++round) {
    OutputFeedbackResult ra, rb;
    std::thread ta([&] { ra = hinf_output_feedback(a, 1, 1, options); });
    std::thread tb([&] { rb = hinf_output_feedback(b, 1, 1, options); });
    ta.join();
    tb.join();
    EXPECT_EQ(ra.gamma_opt, ref_a.gamma_opt);
    EXPECT_EQ(rb.gamma_opt, ref_b.gamma_opt);
    EXPECT_EQ(ra.controller.A(), ref_a.controller.A());
    EXPECT_EQ(rb.controller.A(), ref_b.controller.A());
    EXPECT_EQ(ra.message, ref_a.message);
    EXPECT_EQ(rb.message, ref_b.message);
  }
}

}  // namespace
}  // namespace kestrel::lti
