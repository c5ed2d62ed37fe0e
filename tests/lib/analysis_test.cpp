#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/interconnect.hpp"

#include <gtest/gtest.h>
#include <lapacke.h>

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "test_support.hpp"
#include "transfer_eval.hpp"

#ifdef KESTREL_HAVE_SLICOT
#include "kestrel/reference/slicot.hpp"
#endif

namespace kestrel::lti {
namespace {

using testing::evaluate_transfer;
using testing::random_matrix;
using testing::random_stable_matrix;
using testing::relative_difference;

constexpr double kInf = std::numeric_limits<double>::infinity();

Matrix random_orthogonal(Index n, std::uint64_t seed) {
  Eigen::HouseholderQR<Matrix> qr(random_matrix(n, n, seed));
  return qr.householderQ() * Matrix::Identity(n, n);
}

// x' = T A T' x ...: an orthogonal change of state coordinates hides any structure.
StateSpace rotated(const StateSpace& sys, std::uint64_t seed) {
  const Matrix T = random_orthogonal(sys.num_states(), seed);
  return StateSpace(T * sys.A() * T.transpose(), T * sys.B(), sys.C() * T.transpose(), sys.D(),
                    sys.sample_time());
}

// (s + 2) / ((s + 1)(s + 3)) = 0.5/(s + 1) + 0.5/(s + 3).
StateSpace lead_lag_modal() {
  Matrix A(2, 2), B(2, 1), C(1, 2);
  A << -1, 0, 0, -3;
  B << 1, 1;
  C << 0.5, 0.5;
  return StateSpace(A, B, C, Matrix::Zero(1, 1));
}

// The same transfer function in controllable companion form: s^2 + 4 s + 3, numerator s + 2.
StateSpace lead_lag_companion() {
  Matrix A(2, 2), B(2, 1), C(1, 2);
  A << 0, 1, -3, -4;
  B << 0, 1;
  C << 2, 1;
  return StateSpace(A, B, C, Matrix::Zero(1, 1));
}

void expect_values(const ComplexVector& actual, const std::vector<Complex>& expected,
                   double tolerance) {
  ASSERT_EQ(actual.size(), static_cast<Index>(expected.size())) << actual.transpose();
  for (std::size_t i = 0; i < expected.size(); ++i)
    EXPECT_LT(std::abs(actual(Index(i)) - expected[i]), tolerance)
        << "entry " << i << ": " << actual(Index(i)) << " vs " << expected[i];
}

// Each computed value matched to the nearest unused reference, within tolerance relative
// to max(1, |reference|).
void expect_same_set(const ComplexVector& actual, const ComplexVector& reference, double tolerance,
                     const std::string& label) {
  ASSERT_EQ(actual.size(), reference.size())
      << label << ": " << actual.transpose() << " vs " << reference.transpose();
  std::vector<bool> used(std::size_t(reference.size()), false);
  for (Index i = 0; i < actual.size(); ++i) {
    Index best = -1;
    for (Index j = 0; j < reference.size(); ++j)
      if (!used[std::size_t(j)] &&
          (best < 0 || std::abs(actual(i) - reference(j)) < std::abs(actual(i) - reference(best))))
        best = j;
    used[std::size_t(best)] = true;
    EXPECT_LT(std::abs(actual(i) - reference(best)),
              tolerance * std::max(1.0, std::abs(reference(best))))
        << label << ": " << actual(i) << " vs " << reference(best);
  }
}

// series, vertcat: lti/interconnect.hpp.

TEST(Poles, AreEigenvaluesSortedByRealThenImaginaryPart) {
  // Companion form of (s + 1)(s + 2)(s + 3) = s^3 + 6 s^2 + 11 s + 6.
  Matrix A(3, 3);
  A << 0, 1, 0, 0, 0, 1, -6, -11, -6;
  const StateSpace sys(A, Matrix::Zero(3, 1), Matrix::Zero(1, 3), Matrix::Zero(1, 1));
  // Roots of a well-separated cubic: eigenvalue condition numbers ~ 10.
  expect_values(poles(sys), {-3.0, -2.0, -1.0}, 1e-13);
  Matrix R(3, 3);
  R << -1, 2, 0, -2, -1, 0, 0, 0, -1;
  const StateSpace osc(R, Matrix::Zero(3, 1), Matrix::Zero(1, 3), Matrix::Zero(1, 1));
  const ComplexVector p = poles(osc);
  expect_values(p, {Complex(-1, -2), Complex(-1, 0), Complex(-1, 2)}, 1e-14);
  EXPECT_EQ(p(0), std::conj(p(2)));  // exactly conjugate
  EXPECT_EQ(poles(StateSpace::gain(Matrix::Ones(1, 1))).size(), 0);
}

TEST(Stability, MarginIsMaxRealPartOrMaxModulus) {
  EXPECT_NEAR(stability_margin(lead_lag_companion()), -1.0, 1e-14);
  EXPECT_TRUE(is_stable(lead_lag_companion()));
  Matrix A(2, 2);
  A << 0.5, 0.0, 0.0, -1.2;
  const StateSpace d(A, Matrix::Ones(2, 1), Matrix::Ones(1, 2), Matrix::Zero(1, 1), 0.1);
  EXPECT_DOUBLE_EQ(stability_margin(d), 1.2);
  EXPECT_FALSE(is_stable(d));
  const StateSpace c(A, Matrix::Ones(2, 1), Matrix::Ones(1, 2), Matrix::Zero(1, 1));
  EXPECT_DOUBLE_EQ(stability_margin(c), 0.5);
  EXPECT_FALSE(is_stable(c));
  EXPECT_EQ(stability_margin(StateSpace::gain(Matrix::Ones(1, 1))), -kInf);
  EXPECT_TRUE(is_stable(StateSpace::gain(Matrix::Ones(1, 1), 0.1)));
}

TEST(DcGain, MatchesClosedFormsInBothDomains) {
  // (s + 2)/((s + 1)(s + 3)) at s = 0 is 2/3 in any realization.
  EXPECT_NEAR(dc_gain(lead_lag_modal()).gain(0, 0), 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(dc_gain(rotated(lead_lag_companion(), 3)).gain(0, 0), 2.0 / 3.0, 1e-14);
  // Discrete 0.5 / (z - 0.5) + 1 at z = 1 is 2.
  const StateSpace d(Matrix::Constant(1, 1, 0.5), Matrix::Ones(1, 1), Matrix::Constant(1, 1, 0.5),
                     Matrix::Ones(1, 1), 0.1);
  const DcGainResult r = dc_gain(d);
  EXPECT_EQ(r.status, DcGainStatus::kFinite);
  EXPECT_NEAR(r.gain(0, 0), 2.0, 1e-15);
  EXPECT_EQ(dc_gain(StateSpace::gain(Matrix::Constant(1, 2, 3.0))).gain,
            Matrix::Constant(1, 2, 3.0));
}

TEST(DcGain, PoleAtTheOriginGivesInfiniteEntriesOnlyWhereItIsSeen) {
  // diag(1/s, 1/(s + 1)): only channel (y1, u1) sees the integrator.
  Matrix A = Matrix::Zero(2, 2);
  A(1, 1) = -1.0;
  const StateSpace sys(A, Matrix::Identity(2, 2), Matrix::Identity(2, 2), Matrix::Zero(2, 2));
  const DcGainResult r = dc_gain(sys);
  EXPECT_EQ(r.status, DcGainStatus::kInfinite);
  EXPECT_EQ(r.gain(0, 0), kInf);
  EXPECT_NEAR(r.gain(1, 1), 1.0, 1e-14);
  EXPECT_EQ(r.gain(0, 1), 0.0);
  EXPECT_EQ(r.gain(1, 0), 0.0);
  ASSERT_EQ(r.infinite_channels.size(), 1u);
  EXPECT_EQ(r.infinite_channels[0], (std::pair<Index, Index>{0, 0}));
  EXPECT_EQ(r.reciprocal_condition, 0.0);
  // An uncontrollable integrator does not make the gain infinite: G = 1/(s + 2).
  Matrix A2(2, 2), B2(2, 1), C2(1, 2);
  A2 << 0, 0, 0, -2;
  B2 << 0, 1;
  C2 << 1, 1;
  const DcGainResult hidden = dc_gain(rotated(StateSpace(A2, B2, C2, Matrix::Zero(1, 1)), 8));
  EXPECT_EQ(hidden.status, DcGainStatus::kFinite);
  EXPECT_NEAR(hidden.gain(0, 0), 0.5, 1e-12);
  // Discrete accumulator 1/(z - 1).
  const StateSpace acc(Matrix::Ones(1, 1), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                       Matrix::Zero(1, 1), 1.0);
  EXPECT_EQ(dc_gain(acc).status, DcGainStatus::kInfinite);
}

TEST(Zeros, SisoZeroIsIndependentOfTheRealization) {
  for (const StateSpace& sys : {lead_lag_modal(), lead_lag_companion(),
                                rotated(lead_lag_modal(), 5), rotated(lead_lag_companion(), 6)}) {
    const ZerosResult z = invariant_zeros(sys);
    EXPECT_EQ(z.status, ZerosStatus::kSuccess);
    EXPECT_EQ(z.normal_rank, 1);
    // A simple zero of a polynomial with coefficients O(1): error ~ eps * ||pencil||.
    expect_values(z.zeros, {-2.0}, 1e-13);
    expect_values(transmission_zeros(sys).zeros, {-2.0}, 1e-13);
  }
  // Biproper: (s + 2)/(s + 1) = 1 + 1/(s + 1).
  const StateSpace biproper(Matrix::Constant(1, 1, -1.0), Matrix::Ones(1, 1), Matrix::Ones(1, 1),
                            Matrix::Ones(1, 1));
  expect_values(invariant_zeros(biproper).zeros, {-2.0}, 1e-14);
}

TEST(Zeros, DecouplingZerosAreInvariantButNotTransmissionZeros) {
  // Add an uncontrollable mode at -5 to the lead-lag: it is an input-decoupling zero.
  Matrix A = Matrix::Zero(3, 3), B = Matrix::Zero(3, 1), C = Matrix::Zero(1, 3);
  A.topLeftCorner(2, 2) = lead_lag_modal().A();
  A(2, 2) = -5.0;
  A(0, 2) = 1.0;  // the hidden state drives x1 but nothing drives it
  B.topRows(2) = lead_lag_modal().B();
  C << 0.5, 0.5, 1.0;
  const StateSpace sys = rotated(StateSpace(A, B, C, Matrix::Zero(1, 1)), 12);
  expect_values(invariant_zeros(sys).zeros, {-5.0, -2.0}, 1e-12);
  expect_values(transmission_zeros(sys).zeros, {-2.0}, 1e-12);
}

TEST(Zeros, MimoTransmissionZeroOfAKnownTransferMatrix) {
  // G = [1/(s+1) 2/(s+3); 1/(s+1) 1/(s+1)], det G = (1 - s)/((s+1)^2 (s+3)): zero at s = 1.
  Matrix A(3, 3), B(3, 2), C(2, 3);
  A << -1, 0, 0, 0, -1, 0, 0, 0, -3;
  B << 1, 0, 0, 1, 0, 2;
  C << 1, 0, 1, 1, 1, 0;
  const StateSpace sys = rotated(StateSpace(A, B, C, Matrix::Zero(2, 2)), 21);
  const ZerosResult z = transmission_zeros(sys);
  EXPECT_EQ(z.normal_rank, 2);
  expect_values(z.zeros, {1.0}, 1e-12);
  // The zero is a direction where G loses rank: det G(1) = 0 in the dense evaluation.
  EXPECT_LT(std::abs(evaluate_transfer(sys, 1.0).determinant()), 1e-14);
}

TEST(Zeros, NonSquareSystemsKeepOnlyCommonZeros) {
  // Tall: [(s+2)/((s+1)(s+3)); (s+2)(s+5)/((s+1)(s+3))] share only the zero -2.
  Matrix A(2, 2), B(2, 1), C(2, 2), D(2, 1);
  A << -1, 0, 0, -3;
  B << 1, 1;
  C << 0.5, 0.5, 2, 1;
  D << 0, 1;
  const StateSpace tall = rotated(StateSpace(A, B, C, D), 33);
  const ZerosResult z = invariant_zeros(tall);
  EXPECT_EQ(z.normal_rank, 1);
  expect_values(z.zeros, {-2.0}, 1e-12);
  // The dual (wide, 1 x 2) has the same zeros.
  const StateSpace wide(tall.A().transpose(), tall.C().transpose(), tall.B().transpose(),
                        tall.D().transpose());
  expect_values(invariant_zeros(wide).zeros, {-2.0}, 1e-12);
  // Replace the second output by 1/(s + 1): no common zero is left.
  C.row(1) << 1, 0;
  D(1, 0) = 0;
  EXPECT_EQ(invariant_zeros(rotated(StateSpace(A, B, C, D), 34)).zeros.size(), 0);
  // Generic random non-square systems have no zeros.
  const StateSpace random(random_stable_matrix(5, 40), random_matrix(5, 3, 41),
                          random_matrix(2, 5, 42), Matrix::Zero(2, 3));
  const ZerosResult none = invariant_zeros(random);
  EXPECT_EQ(none.zeros.size(), 0);
  EXPECT_EQ(none.normal_rank, 2);
}

TEST(Zeros, StrictlyProperSystemsLoseTheirZerosAtInfinity) {
  // 1 / ((s+1)(s+2)(s+3)): no finite zeros; the full pencil has only infinite eigenvalues.
  Matrix A(3, 3);
  A << 0, 1, 0, 0, 0, 1, -6, -11, -6;
  Matrix B = Matrix::Zero(3, 1);
  B(2, 0) = 1;
  Matrix C = Matrix::Zero(1, 3);
  C(0, 0) = 1;
  const ZerosResult z = invariant_zeros(StateSpace(A, B, C, Matrix::Zero(1, 1)));
  EXPECT_EQ(z.status, ZerosStatus::kSuccess);
  EXPECT_EQ(z.zeros.size(), 0);
  EXPECT_EQ(z.reduced_order, 0);
  EXPECT_EQ(invariant_zeros(StateSpace::gain(Matrix::Identity(2, 2))).zeros.size(), 0);
}

// Reference: QZ on the unreduced square Rosenbrock pencil, infinite eigenvalues dropped.
ComplexVector full_pencil_zeros(const StateSpace& sys) {
  const Index n = sys.num_states(), m = sys.num_inputs();
  Matrix P(n + m, n + m), E = Matrix::Zero(n + m, n + m);
  P << sys.A(), sys.B(), sys.C(), sys.D();
  E.topLeftCorner(n, n).setIdentity();
  Vector ar(n + m), ai(n + m), beta(n + m);
  double dummy = 0;
  const lapack_int N = static_cast<lapack_int>(n + m);
  EXPECT_EQ(LAPACKE_dggev(LAPACK_COL_MAJOR, 'N', 'N', N, P.data(), N, E.data(), N, ar.data(),
                          ai.data(), beta.data(), &dummy, 1, &dummy, 1),
            0);
  std::vector<Complex> finite;
  for (Index i = 0; i < n + m; ++i)
    if (std::abs(beta(i)) > 1e-8) finite.push_back(Complex(ar(i), ai(i)) / beta(i));
  std::sort(finite.begin(), finite.end(), [](const Complex& a, const Complex& b) {
    return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
  });
  return Eigen::Map<ComplexVector>(finite.data(), Index(finite.size()));
}

TEST(Zeros, RandomSquareSystemsAgreeWithTheFullPencilAndLoseRankThere) {
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
    const Index n = 6, m = 2;
    const bool proper = seed % 2 == 0;
    const StateSpace sys(random_stable_matrix(n, 500 + seed), random_matrix(n, m, 600 + seed),
                         random_matrix(m, n, 700 + seed),
                         proper ? random_matrix(m, m, 800 + seed) : Matrix::Zero(m, m));
    const ZerosResult z = invariant_zeros(sys);
    ASSERT_EQ(z.status, ZerosStatus::kSuccess);
    // D invertible: n zeros = eig(A - B D^-1 C); D = 0, CB invertible: n - m zeros.
    ASSERT_EQ(z.zeros.size(), proper ? n : n - m) << "seed " << seed;
    const ComplexVector reference = full_pencil_zeros(sys);
    ASSERT_EQ(reference.size(), z.zeros.size()) << "seed " << seed;
    // Zeros of random systems have condition numbers up to ~1e3: compare to 1e-9 relative
    // (the two orders may differ inside a conjugate pair).
    expect_same_set(z.zeros, reference, 1e-9, "seed " + std::to_string(seed));
    // Sorted and exactly conjugate: deterministic output.
    for (Index i = 0; i + 1 < z.zeros.size(); ++i)
      EXPECT_LE(z.zeros(i).real(), z.zeros(i + 1).real());
    // Certificate: sigma_min(P(z)) is at rounding level relative to ||P||.
    Matrix P(n + m, n + m);
    P << sys.A(), sys.B(), sys.C(), sys.D();
    for (Index i = 0; i < z.zeros.size(); ++i) {
      ComplexMatrix Pz = P.cast<Complex>();
      Pz.topLeftCorner(n, n).diagonal().array() -= z.zeros(i);
      Eigen::JacobiSVD<ComplexMatrix> svd(Pz);
      EXPECT_LT(svd.singularValues()(n + m - 1) / svd.singularValues()(0), 1e-11)
          << "seed " << seed << " zero " << z.zeros(i);
    }
  }
}

#ifdef KESTREL_HAVE_SLICOT
// SLICOT AB08ND (reference oracle only): finite invariant zeros and the normal rank.
ComplexVector slicot_invariant_zeros(const StateSpace& sys, int& normal_rank) {
  const int n = int(sys.num_states()), m = int(sys.num_inputs()), p = int(sys.num_outputs());
  Matrix A = sys.A(), B = sys.B(), C = sys.C(), D = sys.D();
  const int lda = std::max(1, n), ldc = std::max(1, p), ldaf = std::max(1, n + m),
            ldbf = std::max(1, n + p);
  Matrix AF = Matrix::Zero(ldaf, n + std::min(p, m)), BF = Matrix::Zero(ldbf, n + m);
  std::vector<int> infz(std::size_t(n) + 1), kronr(std::size_t(std::max(n, m)) + 1),
      kronl(std::size_t(std::max(n, p)) + 1), iwork(std::size_t(std::max(m, p)) + 1);
  const int ldwork = 10 * (n + m + p + 1) * (n + m + p + 1) + 100;
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  int nu = 0, dinfz = 0, nkror = 0, nkrol = 0, info = 0;
  // SLICOT's default rank tolerance (n+p)(n+m) eps misses the planted output-decoupling pair of
  // one case here (the rounding of the rotation exceeds it); 1e-12 is far above rounding
  // (~1e-15) and far below every genuine singular value of these O(1) random systems.
  const double tol = 1e-12;
  ab08nd_("N", &n, &m, &p, A.data(), &lda, B.data(), &lda, C.data(), &ldc, D.data(), &ldc, &nu,
          &normal_rank, &dinfz, &nkror, &nkrol, infz.data(), kronr.data(), kronl.data(), AF.data(),
          &ldaf, BF.data(), &ldbf, &tol, iwork.data(), dwork.data(), &ldwork, &info, 1);
  EXPECT_EQ(info, 0);
  Matrix Af = AF.topLeftCorner(nu, nu), Bf = BF.topLeftCorner(nu, nu);
  Vector ar(nu), ai(nu), beta(nu);
  double dummy = 0;
  const int ld = std::max(1, nu);
  if (nu > 0) {
    EXPECT_EQ(LAPACKE_dggev(LAPACK_COL_MAJOR, 'N', 'N', nu, Af.data(), ld, Bf.data(), ld, ar.data(),
                            ai.data(), beta.data(), &dummy, 1, &dummy, 1),
              0);
  }
  std::vector<Complex> finite;
  for (int i = 0; i < nu; ++i)
    if (std::abs(beta(i)) > 1e-12) finite.push_back(Complex(ar(i), ai(i)) / beta(i));
  return Eigen::Map<ComplexVector>(finite.data(), Index(finite.size()));
}
#endif

// Random systems of every shape with planted invariant zeros:
//  wide (m > p): an uncontrollable block (input-decoupling zeros are invariant zeros);
//  tall (p > m): an unobservable block (output-decoupling zeros);
//  square with rank-1 D: generic finite zeros plus a mixed infinite structure.
struct PlantedCase {
  StateSpace sys;
  ComplexVector planted;  // zeros known by construction (empty: only cross-checked)
  Index normal_rank;
};

std::vector<PlantedCase> planted_cases() {
  std::vector<PlantedCase> cases;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Index nm = 4, nh = 2, n = nm + nh;
    const Matrix core = random_stable_matrix(nm, 900 + seed);
    const Matrix hidden = random_stable_matrix(nh, 910 + seed);
    {  // wide: 3 inputs, 2 outputs, states nm..n uncontrollable
      Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, 3);
      A.topLeftCorner(nm, nm) = core;
      A.bottomRightCorner(nh, nh) = hidden;
      A.topRightCorner(nm, nh) = random_matrix(nm, nh, 920 + seed);
      B.topRows(nm) = random_matrix(nm, 3, 930 + seed);
      const StateSpace sys(A, B, random_matrix(2, n, 940 + seed), Matrix::Zero(2, 3));
      cases.push_back({rotated(sys, 950 + seed), sorted_eigenvalues(hidden), 2});
    }
    {  // tall: 2 inputs, 3 outputs, states nm..n unobservable
      Matrix A = Matrix::Zero(n, n), C = Matrix::Zero(3, n);
      A.topLeftCorner(nm, nm) = core;
      A.bottomRightCorner(nh, nh) = hidden;
      A.bottomLeftCorner(nh, nm) = random_matrix(nh, nm, 960 + seed);
      C.leftCols(nm) = random_matrix(3, nm, 970 + seed);
      const StateSpace sys(A, random_matrix(n, 2, 980 + seed), C, random_matrix(3, 2, 990 + seed));
      cases.push_back({rotated(sys, 1000 + seed), sorted_eigenvalues(hidden), 2});
    }
    {  // square 2 x 2 with rank-one D
      const Matrix D = random_matrix(2, 1, 1010 + seed) * random_matrix(1, 2, 1020 + seed);
      const StateSpace sys(core, random_matrix(nm, 2, 1030 + seed),
                           random_matrix(2, nm, 1040 + seed), D);
      cases.push_back({sys, ComplexVector(), 2});
    }
  }
  return cases;
}

TEST(Zeros, PlantedZerosOfNonSquareSystemsAndTheSlicotOracle) {
  int index = 0;
  for (const PlantedCase& c : planted_cases()) {
    const std::string label = "case " + std::to_string(index++);
    const ZerosResult z = invariant_zeros(c.sys);
    ASSERT_EQ(z.status, ZerosStatus::kSuccess) << label;
    EXPECT_EQ(z.normal_rank, c.normal_rank) << label;
    // Eigenvalues of a random 2 x 2 stable block: condition ~10, behind a rotation.
    if (c.planted.size() > 0) {
      expect_same_set(z.zeros, c.planted, 1e-10, label);
      EXPECT_EQ(transmission_zeros(c.sys).zeros.size(), 0) << label;
    } else {
      // Rank-one D, square: n - 1 finite zeros generically (one infinite zero of order 1).
      EXPECT_EQ(z.zeros.size(), c.sys.num_states() - 1) << label;
    }
#ifdef KESTREL_HAVE_SLICOT
    int slicot_rank = -1;
    const ComplexVector reference = slicot_invariant_zeros(c.sys, slicot_rank);
    EXPECT_EQ(slicot_rank, z.normal_rank) << label;
    expect_same_set(z.zeros, reference, 1e-9, label + " vs SLICOT AB08ND");
#endif
  }
}

// Staircase identities: Q orthogonal, the form is Q' A Q, the hidden block is decoupled,
// and each staircase block has full row rank.
void expect_controllability_form(const StateSpace& sys, const StructureForm& f) {
  const Index n = sys.num_states(), nc = f.dimension;
  EXPECT_LT((f.Q.transpose() * f.Q - Matrix::Identity(n, n)).norm(), 1e-14 * n);
  EXPECT_LT(relative_difference(f.Q.transpose() * sys.A() * f.Q, f.A), 1e-14 * n);
  EXPECT_LT(relative_difference(f.Q.transpose() * sys.B(), f.B), 1e-14 * n);
  EXPECT_LT(relative_difference(sys.C() * f.Q, f.C), 1e-14 * n);
  EXPECT_TRUE(f.A.bottomLeftCorner(n - nc, nc).isZero(0.0));
  EXPECT_EQ(std::accumulate(f.block_sizes.begin(), f.block_sizes.end(), Index(0)), nc);
  if (nc == 0) return;
  const Index r0 = f.block_sizes[0];
  EXPECT_TRUE(f.B.bottomRows(n - r0).isZero(0.0));
  EXPECT_EQ(Eigen::JacobiSVD<Matrix>(f.B.topRows(r0)).rank(), r0);
  Index start = 0;
  for (std::size_t k = 1; k < f.block_sizes.size(); ++k) {
    const Index prev = f.block_sizes[k - 1], size = f.block_sizes[k];
    const Matrix sub = f.A.block(start + prev, start, size, prev);
    EXPECT_GT(Eigen::JacobiSVD<Matrix>(sub).singularValues()(size - 1), f.tolerance);
    EXPECT_TRUE(f.A.block(start + prev + size, start, n - start - prev - size, prev).isZero(0.0));
    start += prev;
  }
}

StateSpace with_unstable_uncontrollable_mode(std::uint64_t seed = 50) {
  Matrix A = Matrix::Zero(3, 3), B(3, 1), C(1, 3);
  A.diagonal() << -1, -2, 3;
  A(2, 0) = 0.0;
  A(0, 2) = 1.0;  // the hidden mode drives the controllable ones
  B << 1, 1, 0;
  C << 1, 1, 1;
  return rotated(StateSpace(A, B, C, Matrix::Zero(1, 1)), seed);
}

TEST(Controllability, FindsAKnownUncontrollableModeAndAgreesWithPbh) {
  const StateSpace sys = with_unstable_uncontrollable_mode();
  const StructureForm f = controllability(sys);
  EXPECT_EQ(f.dimension, 2);
  EXPECT_EQ(f.block_sizes, (std::vector<Index>{1, 1}));
  expect_values(f.hidden_modes, {3.0}, 1e-13);
  expect_controllability_form(sys, f);
  ASSERT_EQ(f.pbh.size(), 3u);
  EXPECT_TRUE(f.pbh_consistent);
  EXPECT_TRUE(f.pbh[0].full_rank && f.pbh[1].full_rank);
  EXPECT_FALSE(f.pbh[2].full_rank);
  EXPECT_LT(f.pbh[2].relative_sigma_min, 1e-14);
  EXPECT_GT(f.pbh[0].relative_sigma_min, 1e-3);
  EXPECT_FALSE(is_stabilizable(sys));
  // The same structure with the hidden mode at -4 is stabilizable.
  Matrix A = Matrix::Zero(3, 3);
  A.diagonal() << -1, -2, -4;
  const StateSpace stable(A, (Matrix(3, 1) << 1, 1, 0).finished(), Matrix::Ones(1, 3),
                          Matrix::Zero(1, 1));
  EXPECT_TRUE(is_stabilizable(stable));
  EXPECT_EQ(controllability(stable).dimension, 2);
}

TEST(Controllability, DefaultToleranceSurvivesTheRoundingOfManyRotations) {
  // The hidden mode is exact only up to the rounding of T A T' (a few eps ||A||); the
  // default tolerance must classify it the same way for every rotation.
  for (std::uint64_t seed = 100; seed < 140; ++seed) {
    const StateSpace sys = with_unstable_uncontrollable_mode(seed);
    const StructureForm f = controllability(sys);
    EXPECT_EQ(f.dimension, 2) << "seed " << seed;
    EXPECT_TRUE(f.pbh_consistent) << "seed " << seed;
    const StateSpace dual(sys.A().transpose(), sys.C().transpose(), sys.B().transpose(), sys.D());
    EXPECT_EQ(observability(dual).dimension, 2) << "seed " << seed;
    EXPECT_EQ(minimal_realization(sys).num_states(), 2) << "seed " << seed;
    EXPECT_EQ(invariant_zeros(sys).zeros.size(), 2) << "seed " << seed;  // -1.5 (G) and 3 (hidden)
  }
}

TEST(Zeros, WithoutOutputsTheZerosAreTheUncontrollableModes) {
  // P(lambda) = [A - lambda I, B] loses rank exactly at the uncontrollable modes (PBH).
  const StateSpace sys = with_unstable_uncontrollable_mode();
  const StateSpace no_outputs(sys.A(), sys.B(), Matrix(0, 3), Matrix(0, 1));
  const ZerosResult z = invariant_zeros(no_outputs);
  expect_values(z.zeros, {3.0}, 1e-12);
  EXPECT_EQ(z.normal_rank, 0);
  const StateSpace no_inputs(sys.A().transpose(), Matrix(3, 0), sys.B().transpose(), Matrix(1, 0));
  expect_values(invariant_zeros(no_inputs).zeros, {3.0}, 1e-12);
}

TEST(Controllability, IntegratorChainHasUnitStaircaseBlocks) {
  Matrix A = Matrix::Zero(4, 4);
  A(0, 1) = A(1, 2) = A(2, 3) = 1.0;
  Matrix B = Matrix::Zero(4, 1);
  B(3, 0) = 1.0;
  const StateSpace sys = rotated(StateSpace(A, B, Matrix::Ones(1, 4), Matrix::Zero(1, 1)), 60);
  const StructureForm f = controllability(sys);
  EXPECT_EQ(f.dimension, 4);
  EXPECT_EQ(f.block_sizes, (std::vector<Index>{1, 1, 1, 1}));
  EXPECT_EQ(f.hidden_modes.size(), 0);
  expect_controllability_form(sys, f);
  // Two inputs on the chain: blocks {2, 2}; with inputs at e4, e3 the blocks are {2, 1, 1}.
  Matrix B2 = Matrix::Zero(4, 2);
  B2(3, 0) = B2(1, 1) = 1.0;  // Krylov: {e4, e2}, then {e3, e1}
  const StructureForm f2 =
      controllability(StateSpace(A, B2, Matrix::Ones(1, 4), Matrix::Zero(1, 2)));
  EXPECT_EQ(f2.block_sizes, (std::vector<Index>{2, 2}));
  B2.setZero();
  B2(3, 0) = B2(2, 1) = 1.0;
  const StructureForm f3 =
      controllability(StateSpace(A, B2, Matrix::Ones(1, 4), Matrix::Zero(1, 2)));
  EXPECT_EQ(f3.block_sizes, (std::vector<Index>{2, 1, 1}));
}

TEST(Observability, IsTheDualAndDetectsAHiddenMode) {
  const StateSpace c = with_unstable_uncontrollable_mode();
  const StateSpace dual(c.A().transpose(), c.C().transpose(), c.B().transpose(), c.D());
  const StructureForm f = observability(dual);
  const Index n = 3;
  EXPECT_EQ(f.dimension, 2);
  expect_values(f.hidden_modes, {3.0}, 1e-13);
  EXPECT_LT(relative_difference(f.Q.transpose() * dual.A() * f.Q, f.A), 1e-14 * n);
  EXPECT_LT(relative_difference(dual.C() * f.Q, f.C), 1e-14 * n);
  EXPECT_LT(relative_difference(f.Q.transpose() * dual.B(), f.B), 1e-14 * n);
  EXPECT_TRUE(f.A.topRightCorner(2, 1).isZero(0.0));
  EXPECT_TRUE(f.C.rightCols(1).isZero(0.0));
  EXPECT_TRUE(f.pbh_consistent);
  EXPECT_FALSE(is_detectable(dual));
  EXPECT_TRUE(is_detectable(lead_lag_modal()));
  EXPECT_EQ(observability(lead_lag_companion()).dimension, 2);
}

TEST(MinimalRealization, RemovesACancellingPoleZeroPair) {
  // G = (s+2)/((s+1)(s+3)) in series with H = (s+1)/(s+5) = 1 - 4/(s+5): G H = (s+2)/((s+3)(s+5)).
  const StateSpace h(Matrix::Constant(1, 1, -5.0), Matrix::Ones(1, 1), Matrix::Constant(1, 1, -4.0),
                     Matrix::Ones(1, 1));
  const StateSpace full = series(lead_lag_companion(), h);
  ASSERT_EQ(full.num_states(), 3);
  const StateSpace minimal = minimal_realization(full);
  EXPECT_EQ(minimal.num_states(), 2);
  expect_values(poles(minimal), {-5.0, -3.0}, 1e-12);
  for (Complex s : {Complex(0.3, 1.0), Complex(0.0, 2.0), Complex(-0.7, 0.2), Complex(4.0, 0.0)}) {
    const Complex expected = (s + 2.0) / ((s + 3.0) * (s + 5.0));
    EXPECT_LT(std::abs(evaluate_transfer(minimal, s)(0, 0) - expected), 1e-13 * std::abs(expected));
  }
  // Minimal already: the order stays.
  EXPECT_EQ(minimal_realization(minimal).num_states(), 2);
}

TEST(MinimalRealization, RandomMimoSystemWithHiddenPartsKeepsItsTransferMatrix) {
  // Minimal core (3 states) + an uncontrollable block (2) + an unobservable block (2).
  const Index nm = 3, nu = 2, no = 2, n = nm + nu + no, m = 2, p = 2;
  Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, m), C = Matrix::Zero(p, n);
  A.topLeftCorner(nm, nm) = random_stable_matrix(nm, 70);
  A.block(nm, nm, nu, nu) = random_stable_matrix(nu, 71);
  A.bottomRightCorner(no, no) = random_stable_matrix(no, 72);
  A.block(0, nm, nm, nu) = random_matrix(nm, nu, 73);       // uncontrollable -> core coupling
  A.block(nm + nu, 0, no, nm) = random_matrix(no, nm, 74);  // core -> unobservable coupling
  B.topRows(nm) = random_matrix(nm, m, 75);
  B.bottomRows(no) = random_matrix(no, m, 76);
  C.leftCols(nm + nu) = random_matrix(p, nm + nu, 77);
  const StateSpace sys = rotated(StateSpace(A, B, C, random_matrix(p, m, 78)), 79);
  const StateSpace minimal = minimal_realization(sys);
  EXPECT_EQ(minimal.num_states(), nm);
  const ComplexVector core = sorted_eigenvalues(A.topLeftCorner(nm, nm));
  expect_values(poles(minimal), std::vector<Complex>(core.data(), core.data() + nm), 1e-10);
  for (Complex s : {Complex(0.1, 0.5), Complex(0.0, 3.0), Complex(-2.0, 1.0)}) {
    // Resolvent conditioning of random stable systems ~1e2: 1e-11 relative.
    EXPECT_LT(relative_difference(evaluate_transfer(minimal, s), evaluate_transfer(sys, s)), 1e-11);
  }
  EXPECT_EQ(controllability(sys).dimension, nm + no);
  EXPECT_EQ(observability(sys).dimension, nm + nu);
  EXPECT_EQ(minimal.input_names(), sys.input_names());
}

// A random stable model of order n with seeds from `seed` (D nonzero).
using testing::random_stable;

// Issue 20: vertcat(W1 G, G) stacks two copies of G driven by the same u; their difference is
// uncontrollable, so of the 3 + 2 + 3 states 5 are minimal. With the strict staircase
// tolerance alone 8 of these 400 seeds kept all 8 states (2, 25, 118, 201, ...: a sub-diagonal
// block of 0.015 amplifies the rounding of the hidden coupling to 9e-9 = 2.3e-12 ||A||).
TEST(MinimalRealization, TwoCopiesOfAPlantDrivenByTheSameInputShareTheirStates) {
  for (std::uint64_t seed = 1; seed < 400; ++seed) {
    const StateSpace G = random_stable(3, 1, 1, seed);
    const StateSpace W1 = random_stable(2, 1, 1, seed + 5000);
    const StateSpace stacked = vertcat(W1 * G, G);
    ASSERT_EQ(stacked.num_states(), 8);
    const StateSpace minimal = minimal_realization(stacked);
    ASSERT_EQ(minimal.num_states(), 5) << "seed " << seed;
    // The cut drops the coupling delta of the hidden block (the sub-diagonal entry after the
    // 5th step of the strict, single-input staircase): to first order G changes by
    // delta ||C R|| ||R B||, R = (jw I - A)^-1. Below 1e-10 relative except where that
    // conditioning is large (seed 2: ||A||_F = 3.9e3 for poles of modulus 19, delta = 9e-9).
    const StructureForm strict = controllability(stacked);
    const double delta = strict.dimension > 5 ? std::abs(strict.A(5, 4)) : 0.0;
    for (int k = 0; k < 40; ++k) {
      const Complex s(0.0, std::pow(10.0, -2.0 + 4.0 * k / 39.0));
      ComplexMatrix R = -stacked.A().cast<Complex>();
      R.diagonal().array() += s;
      const ComplexMatrix RB = R.partialPivLu().solve(stacked.B().cast<Complex>());
      const ComplexMatrix CR =
          R.transpose().partialPivLu().solve(stacked.C().transpose().cast<Complex>()).transpose();
      const ComplexMatrix reference = evaluate_transfer(stacked, s);
      const double sensitivity = CR.norm() * RB.norm() / reference.norm();
      EXPECT_LT(relative_difference(evaluate_transfer(minimal, s), reference),
                1e-10 + 10.0 * delta * sensitivity)
          << "seed " << seed << ", w = " << s.imag();
    }
  }
}

TEST(MinimalRealization, TwoCopiesOfAMimoPlantShareTheirStates) {
  // G 2 x 2 of order 3, W1 2 x 2 of order 2: [W1 G; G] has 8 states, 5 minimal.
  const StateSpace G = random_stable(3, 2, 2, 300);
  const StateSpace W1 = random_stable(2, 2, 2, 310);
  const StateSpace stacked = vertcat(W1 * G, G);
  const StateSpace minimal = minimal_realization(stacked);
  EXPECT_EQ(minimal.num_states(), 5);
  for (int k = 0; k < 40; ++k) {
    const Complex s(0.0, std::pow(10.0, -2.0 + 4.0 * k / 39.0));
    EXPECT_LT(relative_difference(evaluate_transfer(minimal, s), evaluate_transfer(stacked, s)),
              1e-10);
  }
}

TEST(Analysis, RejectsBadTolerances) {
  const StateSpace sys = lead_lag_modal();
  EXPECT_THROW(minimal_realization(sys, -1.0), InvalidInput);
  EXPECT_THROW(minimal_realization(sys, std::numeric_limits<double>::quiet_NaN()), InvalidInput);
  ZerosOptions zeros;
  zeros.rank_tolerance = -1e-3;
  EXPECT_THROW(invariant_zeros(sys, zeros), InvalidInput);
  EXPECT_THROW(transmission_zeros(sys, zeros), InvalidInput);
  StructureOptions structure;
  structure.tolerance = std::numeric_limits<double>::infinity();
  EXPECT_THROW(controllability(sys, structure), InvalidInput);
  structure.tolerance = 0.0;
  structure.pbh_tolerance = -1.0;
  EXPECT_THROW(observability(sys, structure), InvalidInput);
  EXPECT_THROW(sorted_eigenvalues(Matrix::Ones(2, 3)), InvalidInput);
}

}  // namespace
}  // namespace kestrel::lti
