#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>

#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/discretization.hpp"
#include "kestrel/lti/hinf_norm.hpp"
#include "kestrel/lti/hinf_synthesis.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "test_support.hpp"

namespace kestrel::lti {
namespace {

using kestrel::testing::random_matrix;

// Blocks of a generalized plant with inputs [w; u] and outputs [z; y].
StateSpace four_block(const Matrix& A, const Matrix& B1, const Matrix& B2, const Matrix& C1,
                      const Matrix& C2, const Matrix& D11, const Matrix& D12, const Matrix& D21,
                      const Matrix& D22, double sample_time = 0.0) {
  Matrix B(A.rows(), B1.cols() + B2.cols()), C(C1.rows() + C2.rows(), A.cols());
  B << B1, B2;
  C << C1, C2;
  Matrix D(C.rows(), B.cols());
  D << D11, D12, D21, D22;
  return StateSpace(A, B, C, D, sample_time);
}

Matrix scalar(double v) { return Matrix::Constant(1, 1, v); }
Matrix row(std::initializer_list<double> values) {
  Matrix M(1, static_cast<Index>(values.size()));
  Index j = 0;
  for (double v : values) M(0, j++) = v;
  return M;
}
Matrix col(std::initializer_list<double> values) { return row(values).transpose(); }

// x' = a x + [b1 0] w + b2 u,  z = [c1 x; u],  y = c2 x + [0 1] w: the regular first-order
// problem (D12 = [0; 1], D21 = [0 1], D11 = 0).
StateSpace first_order(double a, double b1, double b2, double c1, double c2) {
  return four_block(scalar(a), row({b1, 0.0}), scalar(b2), col({c1, 0.0}), scalar(c2),
                    Matrix::Zero(2, 2), col({0.0, 1.0}), row({0.0, 1.0}), Matrix::Zero(1, 1));
}

// The independent check every result must pass: the controller closes a stable loop with the
// plant as given, and ||T_zw||_inf <= gamma (1 + tol) by the norm routine.
void expect_verified(const StateSpace& plant, const OutputFeedbackResult& result, Index nmeas,
                     Index ncon, double tol = 1e-6) {
  ASSERT_TRUE(result.ok()) << result.message;
  const StateSpace loop = lft_lower(plant, result.controller, nmeas, ncon);
  EXPECT_TRUE(is_stable(loop)) << result.message;
  const HinfNormResult norm = hinf_norm(loop);
  ASSERT_EQ(norm.status, HinfNormStatus::ok) << norm.message;
  EXPECT_LE(norm.norm, result.gamma * (1.0 + tol)) << result.message;
  EXPECT_NEAR(norm.norm / result.closed_loop_hinf, 1.0, 1e-8);
  // No controller does better than the optimum: the loop's norm is >= gamma_opt.
  if (std::isfinite(result.gamma_opt) && result.regularization == 0.0) {
    EXPECT_GE(norm.norm, result.gamma_opt * (1.0 - 2e-6)) << result.message;
  }
  EXPECT_EQ(result.controller.sample_time(), plant.sample_time());
}

TEST(HinfOutputFeedback, SymmetricFirstOrderPlantHasClosedFormOptimum) {
  // b1 = c1 = b2 = c2 = 1, a >= 0. Both AREs are 2 a P - q P^2 + 1 = 0, q = 1 - gamma^-2, so
  // X = Y; the stabilizing root (a - q P < 0) is P = 1 / (sqrt(a^2 + q) - a), positive iff
  // q > 0 (q <= 0 gives P < 0, or Hamiltonian eigenvalues on the axis when a^2 + q <= 0).
  // P decreases with gamma, so the optimum is where rho(XY) = P^2 = gamma^2:
  //   sqrt(a^2 + q) = a + 1/gamma  <=>  q = 2a/gamma + gamma^-2  <=>  gamma^2 - 2a gamma - 2 = 0,
  // gamma_opt = a + sqrt(a^2 + 2) (which is > 1, so q > 0 there).
  for (double a : {0.0, 1.0, 2.5}) {
    const StateSpace plant = first_order(a, 1.0, 1.0, 1.0, 1.0);
    HinfSynthesisOptions options;
    options.suboptimality = 1e-3;
    const OutputFeedbackResult result = hinf_output_feedback(plant, 1, 1, options);
    const double exact = a + std::sqrt(a * a + 2.0);
    ASSERT_TRUE(result.ok()) << "a = " << a << ": " << result.message;
    EXPECT_NEAR(result.gamma_opt / exact, 1.0, 1.5e-6) << "a = " << a;
    EXPECT_GE(result.gamma_opt, exact * (1.0 - 1e-9));
    expect_verified(plant, result, 1, 1);
    EXPECT_EQ(result.controller.num_states(), 1);
    EXPECT_NEAR(result.X(0, 0), result.Y(0, 0), 1e-8 * result.X(0, 0));
    for (const AssumptionCheck& check : result.assumptions) EXPECT_TRUE(check.holds) << check.name;
    // The failing side of the last infeasible gamma is the coupling condition.
    bool saw_radius = false;
    for (const GammaTest& t : result.log)
      if (!t.feasible && t.gamma > 1.0 && t.gamma <= exact * (1.0 + 1e-12)) {
        EXPECT_EQ(t.failed_test, "spectral_radius") << "gamma " << t.gamma << ": " << t.detail;
        saw_radius = true;
      }
    EXPECT_TRUE(saw_radius);
  }
}

TEST(HinfOutputFeedback, DisturbanceFeedforwardEqualsStateFeedback) {
  // y = c2 x + w with a - b1 c2 stable (disturbance feedforward): the observer error
  // e' = (a - b1 c2) e is driven by nothing, Y = 0 solves the Y equation and stabilizes, so
  // gamma_opt(output) = gamma_opt(full information) = gamma_opt(state feedback). For the stable
  // scalar plant with z = [c x; d u] the optimal static gain gives
  //   gamma_opt^2 = min_k b1^2 (c^2 + d^2 k^2) / (a + b2 k)^2 = b1^2 c^2 d^2 / (a^2 d^2 + b2^2
  //   c^2).
  const double a = -2.0, b1 = 1.5, b2 = 0.7, c = 3.0, d = 0.4, c2 = 1.0;
  const StateSpace plant =
      four_block(scalar(a), scalar(b1), scalar(b2), col({c, 0.0}), scalar(c2), Matrix::Zero(2, 1),
                 col({0.0, d}), scalar(1.0), Matrix::Zero(1, 1));
  HinfSynthesisOptions options;
  options.suboptimality = 0.01;
  const OutputFeedbackResult result = hinf_output_feedback(plant, 1, 1, options);
  const double exact = b1 * c * d / std::sqrt(a * a * d * d + b2 * b2 * c * c);
  ASSERT_TRUE(result.ok()) << result.message;
  EXPECT_NEAR(result.gamma_opt / exact, 1.0, 1.5e-6);
  EXPECT_NEAR(result.Y(0, 0), 0.0, 1e-10);
  expect_verified(plant, result, 1, 1);

  StateFeedbackPlant sf;
  sf.A = scalar(a);
  sf.B1 = scalar(b1);
  sf.B2 = scalar(b2);
  sf.C1 = col({c, 0.0});
  sf.D12 = col({0.0, d});
  const StateFeedbackResult state = hinf_state_feedback(sf);
  ASSERT_TRUE(state.ok()) << state.message;
  EXPECT_NEAR(result.gamma_opt / state.gamma_opt, 1.0, 3e-6);
}

// C2 = I with measurement noise of weight eps: y = x + eps w2. As eps -> 0 the output-feedback
// optimum decreases to the state-feedback optimum of (A, B1, B2, C1, D12) from above (the
// noise only adds disturbance channels, and the state becomes exactly measured).
TEST(HinfOutputFeedback, ApproachesStateFeedbackAsMeasurementNoiseVanishes) {
  for (std::uint64_t seed = 3; seed < 6; ++seed) {
    const Index n = 4, nw = 2, nu = 2;
    StateFeedbackPlant sf;
    sf.A = random_matrix(n, n, seed);
    sf.B1 = random_matrix(n, nw, seed + 100);
    sf.B2 = random_matrix(n, nu, seed + 200);
    sf.C1 = Matrix::Zero(2 + nu, n);
    sf.C1.topRows(2) = random_matrix(2, n, seed + 300);
    sf.D12 = Matrix::Zero(2 + nu, nu);
    sf.D12.bottomRows(nu).setIdentity();
    const StateFeedbackResult state = hinf_state_feedback(sf);
    ASSERT_TRUE(state.ok()) << state.message;

    double previous = std::numeric_limits<double>::infinity();
    for (double eps : {1e-1, 1e-2, 1e-3, 1e-4}) {
      Matrix B1 = Matrix::Zero(n, nw + n), D21 = Matrix::Zero(n, nw + n);
      B1.leftCols(nw) = sf.B1;
      D21.rightCols(n) = eps * Matrix::Identity(n, n);
      const StateSpace plant =
          four_block(sf.A, B1, sf.B2, sf.C1, Matrix::Identity(n, n),
                     Matrix::Zero(sf.C1.rows(), nw + n), sf.D12, D21, Matrix::Zero(n, nu));
      HinfSynthesisOptions options;
      options.suboptimality = 0.02;
      const OutputFeedbackResult result = hinf_output_feedback(plant, n, nu, options);
      ASSERT_TRUE(result.ok()) << "seed " << seed << " eps " << eps << ": " << result.message;
      expect_verified(plant, result, n, nu);
      EXPECT_GE(result.gamma_opt, state.gamma_opt * (1.0 - 2e-6)) << "eps " << eps;
      EXPECT_LE(result.gamma_opt, previous * (1.0 + 2e-6)) << "eps " << eps;
      previous = result.gamma_opt;
    }
    // Measured: O(eps) convergence, within 3e-5 relative at eps = 1e-4 on these seeds.
    EXPECT_NEAR(previous / state.gamma_opt, 1.0, 1e-4) << "seed " << seed;
  }
}

TEST(HinfOutputFeedback, FeedthroughAndLoopShiftsKeepTheOptimum) {
  // D22 != 0 changes the controller, not the optimum: with y = y0 + D22 u the controller
  // K = K0 (I + D22 K0)^-1 sees the same y0 (the loop shift undone). And an orthogonal change
  // of z and w with a scaling of u and y keeps every norm.
  const Index n = 4;
  const Matrix A = random_matrix(n, n, 61), B1 = random_matrix(n, 2, 62),
               B2 = random_matrix(n, 1, 63), C1 = random_matrix(1, n, 64),
               C2 = random_matrix(1, n, 65);
  Matrix C1z(2, n), D12(2, 1), D21(1, 3), B1w(n, 3);
  C1z << C1, Matrix::Zero(1, n);
  D12 << 0.0, 1.0;
  B1w << B1, Matrix::Zero(n, 1);
  D21 << 0.0, 0.0, 1.0;
  const Matrix D11 = 0.3 * random_matrix(2, 3, 66);
  const StateSpace base = four_block(A, B1w, B2, C1z, C2, D11, D12, D21, Matrix::Zero(1, 1));
  const StateSpace shifted = four_block(A, B1w, B2, C1z, C2, D11, D12, D21, scalar(0.7));
  Matrix Qz = Matrix::Identity(2, 2);
  Qz << std::cos(0.4), -std::sin(0.4), std::sin(0.4), std::cos(0.4);
  const StateSpace scaled = four_block(A, B1w, 1e-3 * B2, Qz * C1z, 50.0 * C2, Qz * D11,
                                       1e-3 * Qz * D12, 50.0 * D21, Matrix::Zero(1, 1));
  HinfSynthesisOptions options;
  options.suboptimality = 0.05;
  const OutputFeedbackResult r0 = hinf_output_feedback(base, 1, 1, options);
  const OutputFeedbackResult r1 = hinf_output_feedback(shifted, 1, 1, options);
  const OutputFeedbackResult r2 = hinf_output_feedback(scaled, 1, 1, options);
  expect_verified(base, r0, 1, 1);
  expect_verified(shifted, r1, 1, 1);
  expect_verified(scaled, r2, 1, 1);
  EXPECT_NEAR(r1.gamma_opt / r0.gamma_opt, 1.0, 3e-6);
  EXPECT_NEAR(r2.gamma_opt / r0.gamma_opt, 1.0, 3e-6);
  // D11 != 0: the Parrott bound is a hard floor. Here D12 = [0; 1] and D21 = [0 0 1] are
  // already normalized, so it is max(sigma_max(first row of D11), sigma_max(first 2 columns)).
  const auto smax = [](const Matrix& M) { return Eigen::JacobiSVD<Matrix>(M).singularValues()(0); };
  const double parrott = std::max(smax(D11.topRows(1)), smax(D11.leftCols(2)));
  EXPECT_GT(r0.gamma_opt, parrott);
}

TEST(HinfOutputFeedback, DiscretePlantMatchesItsBilinearTransform) {
  // The bilinear transform maps the unit circle onto the imaginary axis and LFTs onto LFTs, so
  // the discrete optimum equals the continuous one; the controller is verified on the
  // discrete closed loop. The symmetric example keeps its closed form a + sqrt(a^2 + 2).
  const double a = 1.0, Ts = 0.1;
  const StateSpace continuous = first_order(a, 1.0, 1.0, 1.0, 1.0);
  const StateSpace discrete = c2d(continuous, Ts, DiscretizationMethod::kTustin);
  HinfSynthesisOptions options;
  options.suboptimality = 0.01;
  const OutputFeedbackResult d = hinf_output_feedback(discrete, 1, 1, options);
  ASSERT_TRUE(d.ok()) << d.message;
  EXPECT_NEAR(d.gamma_opt / (a + std::sqrt(a * a + 2.0)), 1.0, 1.5e-6);
  expect_verified(discrete, d, 1, 1);
  EXPECT_LT(d.closed_loop_max_real_pole, 0.0);  // max |pole| - 1

  // A random 3-state discrete plant, given directly: the discrete loop is checked by the
  // discrete norm routine, and the optimum is that of its bilinear transform.
  const Matrix A = 0.45 * random_matrix(3, 3, 91);
  Matrix B1(3, 2), C1(2, 3), D12(2, 1);
  B1 << random_matrix(3, 1, 93), Matrix::Zero(3, 1);
  C1 << random_matrix(1, 3, 92), Matrix::Zero(1, 3);
  D12 << 0.0, 1.0;
  const StateSpace plant =
      four_block(A, B1, random_matrix(3, 1, 94), C1, random_matrix(1, 3, 95), Matrix::Zero(2, 2),
                 D12, row({0.0, 1.0}), Matrix::Zero(1, 1), 0.5);
  const OutputFeedbackResult rd = hinf_output_feedback(plant, 1, 1, options);
  expect_verified(plant, rd, 1, 1);
  const OutputFeedbackResult rc =
      hinf_output_feedback(d2c(plant, DiscretizationMethod::kTustin), 1, 1, options);
  expect_verified(d2c(plant, DiscretizationMethod::kTustin), rc, 1, 1);
  EXPECT_NEAR(rd.gamma_opt / rc.gamma_opt, 1.0, 1e-9);
}

// COMPleib DGKF-regular plants against the verified full-order optima of docs/algorithms.md
// (bisection with SB10FD, each gamma accepted only after an AB13DD closed-loop check, relative
// tolerance 1e-7; printed to 7 digits, hence the 2e-6).
TEST(HinfOutputFeedback, CompleibRegularPlantsReachTheVerifiedOptimum) {
  KESTREL_REQUIRE_SHARED(dir, "compleib/json");
  const std::map<std::string, double> reference = {{"AC4", 0.557291},  {"AC8", 1.616481},
                                                   {"HE5", 1.765037},  {"NN13", 10.18426},
                                                   {"NN14", 9.431387}, {"CDP", 0.4779007}};
  for (const auto& [name, gamma] : reference) {
    const io::ModelFile file = io::read_model(dir / (name + ".json"));
    ASSERT_TRUE(file.partition.has_value()) << name;
    const Index nmeas = file.partition->nmeas, ncon = file.partition->ncon;
    HinfSynthesisOptions options;
    options.relative_tolerance = 1e-7;
    options.suboptimality = 1e-3;
    const OutputFeedbackResult result = hinf_output_feedback(file.model, nmeas, ncon, options);
    ASSERT_TRUE(result.ok()) << name << ": " << result.message;
    EXPECT_NEAR(result.gamma_opt / gamma, 1.0, 2e-6) << name << ": " << result.gamma_opt;
    expect_verified(file.model, result, nmeas, ncon, 1e-7);
  }
}

// Singular COMPleib plants (D21 rank deficient), regularized with eps = 1e-4, against the
// eps-regularized upper bounds of docs/algorithms.md (printed to 6 digits; HE1's is 2e-5 below ours,
// hence 3e-5). The controller must still pass the check on the original, singular plant.
TEST(HinfOutputFeedback, CompleibSingularPlantsRegularizedMatchTheReferenceBounds) {
  KESTREL_REQUIRE_SHARED(dir, "compleib/json");
  const std::map<std::string, double> reference = {
      {"HE1", 0.073668}, {"REA1", 0.861719}, {"REA2", 1.13409}, {"DIS2", 0.947480},
      {"DIS3", 1.04243}, {"NN2", 1.76439},   {"NN4", 1.28623}};
  for (const auto& [name, gamma] : reference) {
    const io::ModelFile file = io::read_model(dir / (name + ".json"));
    const Index nmeas = file.partition->nmeas, ncon = file.partition->ncon;
    const OutputFeedbackResult plain = hinf_output_feedback(file.model, nmeas, ncon);
    EXPECT_EQ(plain.status, HinfSynthesisStatus::assumption_failed) << name;
    EXPECT_NE(plain.message.find("D21 full row rank"), std::string::npos) << plain.message;
    HinfSynthesisOptions options;
    options.regularization = 1e-4;
    options.suboptimality = 1e-3;
    const OutputFeedbackResult result = hinf_output_feedback(file.model, nmeas, ncon, options);
    ASSERT_TRUE(result.ok()) << name << ": " << result.message;
    EXPECT_NEAR(result.gamma_opt / gamma, 1.0, 3e-5) << name << ": " << result.gamma_opt;
    expect_verified(file.model, result, nmeas, ncon);
  }
}

TEST(HinfOutputFeedback, NamesEachFailedAssumption) {
  const auto expect_failure = [](const StateSpace& plant, const std::string& name,
                                 const std::string& detail) {
    const OutputFeedbackResult result = hinf_output_feedback(plant, 1, 1);
    EXPECT_EQ(result.status, HinfSynthesisStatus::assumption_failed) << result.message;
    EXPECT_NE(result.message.find("assumption failed: " + name), std::string::npos)
        << result.message;
    EXPECT_NE(result.message.find(detail), std::string::npos) << result.message;
    EXPECT_TRUE(result.log.empty());
    bool listed = false;
    for (const AssumptionCheck& check : result.assumptions)
      if (check.name == name) listed = !check.holds;
    EXPECT_TRUE(listed) << name;
  };
  const Matrix Z2 = Matrix::Zero(2, 2);
  // x2' = 0.5 x2 is reached by neither u nor (for detectability) seen by y.
  Matrix A(2, 2);
  A << -1.0, 0.0, 0.0, 0.5;
  Matrix C1(2, 2);
  C1 << 1.0, 1.0, 0.0, 0.0;
  expect_failure(four_block(A, Matrix::Identity(2, 2), col({1.0, 0.0}), C1, row({1.0, 1.0}), Z2,
                            col({0.0, 1.0}), row({0.0, 1.0}), scalar(0.0)),
                 "(A, B2) stabilizable", "0.5");
  expect_failure(four_block(A, Matrix::Identity(2, 2), col({1.0, 1.0}), C1, row({1.0, 0.0}), Z2,
                            col({0.0, 1.0}), row({0.0, 1.0}), scalar(0.0)),
                 "(C2, A) detectable", "0.5");
  // D12 = 0: the control is not penalized; D21 = 0: the measurement is noise free.
  const StateSpace regular = first_order(1.0, 1.0, 1.0, 1.0, 1.0);
  expect_failure(four_block(scalar(1.0), row({1.0, 0.0}), scalar(1.0), col({1.0, 0.0}), scalar(1.0),
                            Z2, col({0.0, 0.0}), row({0.0, 1.0}), scalar(0.0)),
                 "D12 full column rank", "rank 0 of 1");
  expect_failure(four_block(scalar(1.0), row({1.0, 0.0}), scalar(1.0), col({1.0, 0.0}), scalar(1.0),
                            Z2, col({0.0, 1.0}), row({0.0, 0.0}), scalar(0.0)),
                 "D21 full row rank", "rank 0 of 1");
  // An undamped oscillator at 2 rad/s that z does not see (the zero is at w = 2, not 0)...
  Matrix Ao(2, 2);
  Ao << 0.0, 2.0, -2.0, 0.0;
  Matrix Cz = Matrix::Zero(2, 2), B1o(2, 2);
  B1o << 1.0, 0.0, 1.0, 0.0;
  expect_failure(four_block(Ao, B1o, col({0.0, 1.0}), Cz, row({1.0, 0.0}), Z2, col({0.0, 1.0}),
                            row({0.0, 1.0}), scalar(0.0)),
                 "[A - jwI, B2; C1, D12] no zeros on the imaginary axis", "w = 2 rad/s");
  // ... and one that w does not excite.
  Matrix C1o(2, 2);
  C1o << 1.0, 1.0, 0.0, 0.0;
  expect_failure(four_block(Ao, Z2, col({0.0, 1.0}), C1o, row({1.0, 0.0}), Z2, col({0.0, 1.0}),
                            row({0.0, 1.0}), scalar(0.0)),
                 "[A - jwI, B1; C2, D21] no zeros on the imaginary axis", "w = 2 rad/s");
  (void)regular;
}

TEST(HinfOutputFeedback, CompleibUnstabilizablePlantIsNamedWithoutIterating) {
  KESTREL_REQUIRE_SHARED(dir, "compleib/json");
  const io::ModelFile file = io::read_model(dir / "REA4.json");
  const OutputFeedbackResult result =
      hinf_output_feedback(file.model, file.partition->nmeas, file.partition->ncon);
  EXPECT_EQ(result.status, HinfSynthesisStatus::assumption_failed) << result.message;
  EXPECT_NE(result.message.find("(A, B2) stabilizable"), std::string::npos) << result.message;
  EXPECT_TRUE(result.log.empty());
}

TEST(HinfOutputFeedback, RegularizesSingularProblemsOnRequestAndSaysSo) {
  // D12 = 0 and D21 = 0 with C1 = [1; 0] x, B1 = [1 0]: singular on both sides.
  const StateSpace plant =
      four_block(scalar(1.0), row({1.0, 0.0}), scalar(1.0), col({1.0, 0.0}), scalar(1.0),
                 Matrix::Zero(2, 2), col({0.0, 0.0}), row({0.0, 0.0}), scalar(0.0));
  HinfSynthesisOptions options;
  options.regularization = 1e-2;
  options.suboptimality = 0.01;
  const OutputFeedbackResult result = hinf_output_feedback(plant, 1, 1, options);
  ASSERT_TRUE(result.ok()) << result.message;
  EXPECT_EQ(result.regularization, 1e-2);
  EXPECT_NE(result.message.find("regularized with eps = 0.01"), std::string::npos)
      << result.message;
  EXPECT_NE(result.message.find("upper bound"), std::string::npos) << result.message;
  expect_verified(plant, result, 1, 1);
  // The regularized problem contains the original: a smaller eps gives a smaller bound.
  options.regularization = 1e-3;
  const OutputFeedbackResult finer = hinf_output_feedback(plant, 1, 1, options);
  ASSERT_TRUE(finer.ok()) << finer.message;
  EXPECT_LT(finer.gamma_opt, result.gamma_opt);
  options.regularization = -1.0;  // automatic
  const OutputFeedbackResult automatic = hinf_output_feedback(plant, 1, 1, options);
  ASSERT_TRUE(automatic.ok()) << automatic.message;
  EXPECT_GT(automatic.regularization, 0.0);
}

TEST(HinfOutputFeedback, GammaMaxBelowTheOptimumIsInfeasibleAtOnce) {
  const StateSpace plant = first_order(1.0, 1.0, 1.0, 1.0, 1.0);  // gamma_opt = 1 + sqrt(3)
  HinfSynthesisOptions options;
  options.gamma_max = 2.0;
  const OutputFeedbackResult result = hinf_output_feedback(plant, 1, 1, options);
  EXPECT_EQ(result.status, HinfSynthesisStatus::infeasible);
  EXPECT_EQ(result.log.size(), 1u);
  EXPECT_NE(result.message.find("even gamma_max = 2 is not achievable: spectral_radius"),
            std::string::npos)
      << result.message;
  options.gamma_max = 0.0;
  options.fixed_gamma = 3.0;
  const OutputFeedbackResult fixed = hinf_output_feedback(plant, 1, 1, options);
  expect_verified(plant, fixed, 1, 1);
  EXPECT_EQ(fixed.log.size(), 2u);  // the test at 3 and the design at 3
}

TEST(HinfOutputFeedback, RejectsBadInput) {
  const StateSpace plant = first_order(1.0, 1.0, 1.0, 1.0, 1.0);
  const auto message = [&](Index nmeas, Index ncon, const HinfSynthesisOptions& options) {
    const OutputFeedbackResult result = hinf_output_feedback(plant, nmeas, ncon, options);
    EXPECT_EQ(result.status, HinfSynthesisStatus::invalid_input);
    return result.message;
  };
  HinfSynthesisOptions options;
  EXPECT_EQ(message(1, 0, options), "ncon: expected 1..2 controls (the plant has 3 inputs), got 0");
  EXPECT_EQ(message(1, 3, options), "ncon: expected 1..2 controls (the plant has 3 inputs), got 3");
  EXPECT_EQ(message(3, 1, options),
            "nmeas: expected 1..2 measurements (the plant has 3 outputs), got 3");
  options.relative_tolerance = 0.0;
  EXPECT_EQ(message(1, 1, options), "relative_tolerance: expected a value in [1e-14, 0.5], got 0");
  options = {};
  options.suboptimality = -0.1;
  EXPECT_EQ(message(1, 1, options), "suboptimality: expected a finite delta >= 0, got -0.1");
  options = {};
  options.gamma_max = std::numeric_limits<double>::infinity();
  EXPECT_EQ(message(1, 1, options),
            "gamma_max: expected a finite value >= 0 (0 = automatic), got inf");
}

}  // namespace
}  // namespace kestrel::lti
