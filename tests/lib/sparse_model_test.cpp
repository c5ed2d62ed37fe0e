#include "kestrel/io/sparse_model.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <matio.h>

#include <Eigen/Eigenvalues>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <tuple>

#include "kestrel/io/matrix_market.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/sparse_frequency_response.hpp"
#include "kestrel/lti/sparse_state_space.hpp"
#include "kestrel/solvers/riccati.hpp"
#include "kestrel/solvers/sparse_riccati.hpp"
#include "test_support.hpp"

namespace kestrel::lti {
namespace {

using ::testing::HasSubstr;
using testing::random_matrix;
using testing::relative_difference;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

// Diagonal descriptor model: H(jw) = sum_i C(:, i) B(i, :) / (jw e_i + a_i), exactly.
TEST(SparseFrequencyResponse, MatchesTheClosedFormOfADiagonalModel) {
  const Index n = 50;
  SparseMatrix A(n, n), E(n, n);
  Vector a(n), e(n);
  for (Index i = 0; i < n; ++i) {
    a(i) = 0.1 * double(i + 1);
    e(i) = 1.0 + 0.5 * double(i % 3);
    A.insert(i, i) = -a(i);
    E.insert(i, i) = e(i);
  }
  const Matrix B = random_matrix(n, 3, 1), C = random_matrix(2, n, 2), D = random_matrix(2, 3, 3);
  const SparseStateSpace sys(A, E, B, C, D);
  const Vector w = log_frequency_grid(1e-3, 1e2, 30);
  SparseFrequencyResponseOptions one_thread;
  one_thread.threads = 1;
  SparseFrequencyResponseOptions three_threads;
  three_threads.threads = 3;
  const FrequencyResponse r1 = frequency_response(sys, w, one_thread);
  const FrequencyResponse r3 = frequency_response(sys, w, three_threads);
  for (Index k = 0; k < w.size(); ++k) {
    ComplexMatrix expected = D.cast<Complex>();
    for (Index i = 0; i < n; ++i)
      expected += C.col(i).cast<Complex>() * B.row(i).cast<Complex>() / Complex(a(i), w(k) * e(i));
    EXPECT_LT(relative_difference(r1.at(k), expected), 1e-13) << "w = " << w(k);
    // Every frequency has its own factorization: threads change nothing, to the bit.
    EXPECT_EQ(r1.at(k), r3.at(k));
    EXPECT_GT(r1.rcond()(k), 0.0);
    EXPECT_FALSE(r1.near_pole()[static_cast<std::size_t>(k)]);
  }
  // p < m runs adjoint solves with C'; p > m direct ones with B: both agree.
  const SparseStateSpace tall(A, E, C.transpose(), B.transpose(), D.transpose());
  const FrequencyResponse rt = frequency_response(tall, w);
  for (Index k = 0; k < w.size(); ++k)
    EXPECT_LT(relative_difference(ComplexMatrix(rt.at(k).transpose()), r1.at(k)), 1e-13);
}

// A random sparse descriptor model: A with about 6 entries per column and a diagonal shift
// (so jwE - A is far from singular), E = I + a small random sparse part.
SparseStateSpace random_sparse_model(Index n, Index m, Index p, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_int_distribution<Index> index(0, n - 1);
  std::vector<Eigen::Triplet<double>> a, e;
  for (Index j = 0; j < n; ++j) {
    a.emplace_back(j, j, -8.0 - std::abs(normal(rng)));
    e.emplace_back(j, j, 1.0);
    for (int k = 0; k < 5; ++k) a.emplace_back(index(rng), j, normal(rng));
    e.emplace_back(index(rng), j, 0.05 * normal(rng));
  }
  SparseMatrix A(n, n), E(n, n);
  A.setFromTriplets(a.begin(), a.end());
  E.setFromTriplets(e.begin(), e.end());
  return SparseStateSpace(A, E, random_matrix(n, m, seed + 1), random_matrix(p, n, seed + 2),
                          random_matrix(p, m, seed + 3));
}

// Two independent dense references: Kestrel's Hessenberg frequency response of (E^-1 A, E^-1 B)
// and a dense complex LU of jwE - A at every frequency.
TEST(SparseFrequencyResponse, MatchesDenseReferencesOnRandomSparseModels) {
  for (const auto& [n, m, p, seed] : {std::tuple<Index, Index, Index, std::uint64_t>{300, 3, 2, 41},
                                      {250, 1, 4, 42},
                                      {400, 2, 2, 43}}) {
    const SparseStateSpace sys = random_sparse_model(n, m, p, seed);
    const Vector w = log_frequency_grid(1e-2, 1e3, 12);
    const FrequencyResponse sparse = frequency_response(sys, w);
    const FrequencyResponse hessenberg = frequency_response(sys.to_dense(), w);
    const ComplexMatrix A = Matrix(sys.A()).cast<Complex>(), E = Matrix(sys.E()).cast<Complex>();
    for (Index k = 0; k < w.size(); ++k) {
      const ComplexMatrix M = Complex(0.0, w(k)) * E - A;
      const ComplexMatrix direct =
          sys.C().cast<Complex>() * M.partialPivLu().solve(sys.B().cast<Complex>()) +
          sys.D().cast<Complex>();
      EXPECT_LT(relative_difference(sparse.at(k), direct), 1e-11)
          << "n = " << n << ", w = " << w(k);
      EXPECT_LT(relative_difference(sparse.at(k), hessenberg.at(k)), 1e-9)
          << "n = " << n << ", w = " << w(k);
      // The 1-norm condition estimate (a lower bound on the condition number), within a
      // factor 10; the exact value needs a dense inverse, so at every fourth frequency only.
      if (k % 4 != 0) continue;
      const double exact = 1.0 / (M.cwiseAbs().colwise().sum().maxCoeff() *
                                  M.inverse().cwiseAbs().colwise().sum().maxCoeff());
      EXPECT_GE(sparse.rcond()(k), exact * (1 - 1e-10));
      EXPECT_LE(sparse.rcond()(k), 10 * exact);
    }
  }
}

TEST(SparseFrequencyResponse, RejectsAPoleOnTheAxis) {
  SparseMatrix A(2, 2);
  A.insert(0, 0) = 0.0;  // a pole at s = 0
  A.insert(1, 1) = -1.0;
  const SparseStateSpace sys(A, SparseMatrix(), Matrix::Ones(2, 1), Matrix::Ones(1, 2));
  Vector w(2);
  w << 0.0, 1.0;
  EXPECT_THAT(error_of([&] { frequency_response(sys, w); }), HasSubstr("w = 0 rad/s is singular"));
}

TEST(SparseStateSpace, RejectsBadInputNamingTheArgument) {
  SparseMatrix A(3, 3), E(3, 3), R(3, 2);
  A.setIdentity();
  E.setIdentity();
  const Matrix B = Matrix::Ones(3, 1), C = Matrix::Ones(1, 3);
  EXPECT_THAT(error_of([&] { SparseStateSpace(R, E, B, C); }), HasSubstr("A: expected a square"));
  EXPECT_THAT(error_of([&] { SparseStateSpace(A, SparseMatrix(2, 2), B, C); }),
              HasSubstr("E: expected 3 x 3"));
  EXPECT_THAT(error_of([&] { SparseStateSpace(A, E, Matrix::Ones(2, 1), C); }),
              HasSubstr("B: expected 3 rows"));
  EXPECT_THAT(error_of([&] { SparseStateSpace(A, E, B, Matrix::Ones(1, 4)); }),
              HasSubstr("C: expected 3 columns"));
  SparseMatrix bad = A;
  bad.coeffRef(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(error_of([&] { SparseStateSpace(bad, E, B, C); }), HasSubstr("A: entry (2, 2)"));
  SparseMatrix singular = E;
  singular.coeffRef(2, 2) = 0.0;
  EXPECT_THAT(error_of([&] { SparseStateSpace(A, singular, B, C).to_dense(); }),
              HasSubstr("E: singular"));
}

TEST(SparseModelIo, ReadsAMatrixMarketSet) {
  const auto dir = std::filesystem::temp_directory_path() / "kestrel_sparse_model_test";
  std::filesystem::create_directories(dir);
  const Index n = 20;
  SparseMatrix A(n, n), E(n, n);
  for (Index i = 0; i < n; ++i) {
    A.insert(i, i) = -2.0 - double(i);
    if (i + 1 < n) A.insert(i, i + 1) = 0.5;
    E.insert(i, i) = 1.0 + 0.1 * double(i);
  }
  const Matrix B = random_matrix(n, 2, 4), C = random_matrix(3, n, 5);
  const auto base = dir / "model";
  io::write_matrix_market(base.string() + ".A", A);
  io::write_matrix_market(base.string() + ".E", E);
  io::write_matrix_market(base.string() + ".B", B.sparseView());
  io::write_matrix_market(base.string() + ".C", C.sparseView());
  ASSERT_TRUE(io::is_sparse_model_path(base));
  const SparseStateSpace sys = io::read_sparse_model(base);
  EXPECT_EQ(Matrix(sys.A()), Matrix(A));
  EXPECT_EQ(Matrix(sys.E()), Matrix(E));
  EXPECT_EQ(sys.B(), B);
  EXPECT_EQ(sys.C(), C);
  EXPECT_EQ(sys.D(), Matrix::Zero(3, 2));
  // A C with the wrong width names the file and the argument.
  io::write_matrix_market(base.string() + ".C", Matrix(Matrix::Ones(3, n + 1)).sparseView());
  EXPECT_THAT(error_of([&] { io::read_sparse_model(base); }),
              HasSubstr("C: expected 20 columns (the size of A), got 21"));
  std::filesystem::remove(base.string() + ".C");
  EXPECT_THAT(error_of([&] { io::read_sparse_model(base); }), HasSubstr("missing"));
  EXPECT_THAT(error_of([&] { io::read_sparse_model(dir / "absent"); }),
              HasSubstr("not a sparse model"));
  std::filesystem::remove_all(dir);
}

TEST(SparseModelIo, RejectsAMatFileWithoutC) {
  const auto path = std::filesystem::temp_directory_path() / "kestrel_sparse_missing_c.mat";
  mat_t* file = Mat_CreateVer(path.string().c_str(), nullptr, MAT_FT_MAT5);
  ASSERT_NE(file, nullptr);
  double values[4] = {-1.0, 0.0, 0.0, -2.0};
  std::size_t dims[2] = {2, 2};
  for (const char* name : {"A", "B"}) {
    matvar_t* v = Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, values, 0);
    Mat_VarWrite(file, v, MAT_COMPRESSION_NONE);
    Mat_VarFree(v);
  }
  Mat_Close(file);
  EXPECT_THAT(error_of([&] { io::read_sparse_model(path); }), HasSubstr("no variable 'C'"));
  std::filesystem::remove(path);
}

// data/rail (shared_path prefers it to ../shared/rail): the Oberwolfach steel profile, n = 371
// (data/README.md: nnz(A) = 2341).
TEST(RailModel, ReadsAndMatchesTheDenseFrequencyResponse) {
  KESTREL_REQUIRE_SHARED(path, "rail/rail_371.mat");
  const SparseStateSpace sys = io::read_sparse_model(path);
  ASSERT_EQ(sys.num_states(), 371);
  EXPECT_EQ(sys.num_inputs(), 7);
  EXPECT_EQ(sys.num_outputs(), 6);
  EXPECT_EQ(sys.A().nonZeros(), 2341);
  EXPECT_LT(Matrix(sys.E() - SparseMatrix(sys.E().transpose())).norm(),
            1e-14 * Matrix(sys.E()).norm());
  const Vector w = log_frequency_grid(1e-6, 1e2, 25);
  const FrequencyResponse sparse = frequency_response(sys, w);
  const FrequencyResponse dense = frequency_response(sys.to_dense(), w);
  for (Index k = 0; k < w.size(); ++k)
    EXPECT_LT(relative_difference(sparse.at(k), dense.at(k)), 1e-9) << "w = " << w(k);
}

// RADI against Kestrel's dense CARE with E on rail_371, and the published reference numbers.
TEST(RailModel, RadiGainAgreesWithTheDenseCare) {
  KESTREL_REQUIRE_SHARED(path, "rail/rail_371.mat");
  const SparseStateSpace sys = io::read_sparse_model(path);
  const solvers::SparseRiccatiProblem problem = sys.lqr_problem();
  solvers::SparseRiccatiOptions options;
  options.method = solvers::SparseRiccatiMethod::radi;
  options.verify_residual = true;
  const solvers::SparseRiccatiResult r = solvers::solve_sparse_care(problem, options);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LE(r.relative_residual, 1e-10);
  EXPECT_LE(r.verified_residual, 1e-10);

  solvers::RiccatiProblem dense;
  dense.A = Matrix(sys.A());
  dense.E = Matrix(sys.E());
  dense.B = sys.B();
  dense.Q = sys.C().transpose() * sys.C();
  dense.R = Matrix::Identity(7, 7);
  const solvers::RiccatiResult x = solvers::solve_care(dense);
  ASSERT_TRUE(x.ok()) << x.message;
  EXPECT_LT(relative_difference(r.K, x.K), 1e-8);
  EXPECT_NEAR(r.K.norm(), 7.04101117e-02, 1e-9);
  // max Re lambda(A - B K, E) = -1.80667858e-05.
  Eigen::GeneralizedEigenSolver<Matrix> eig(dense.A - dense.B * r.K, dense.E, false);
  const double top = eig.eigenvalues().real().maxCoeff();
  EXPECT_NEAR(top, -1.80667858e-05, 1e-12);
}

// Newton-ADI against RADI and the dense CARE on rail_371, with the independent certificates.
TEST(RailModel, NewtonAdiGainAgreesWithRadiAndTheDenseCare) {
  KESTREL_REQUIRE_SHARED(path, "rail/rail_371.mat");
  const SparseStateSpace sys = io::read_sparse_model(path);
  const solvers::SparseRiccatiProblem problem = sys.lqr_problem();
  solvers::SparseRiccatiOptions options;
  options.verify_residual = true;
  options.method = solvers::SparseRiccatiMethod::radi;
  const solvers::SparseRiccatiResult radi = solvers::solve_sparse_care(problem, options);
  ASSERT_TRUE(radi.ok()) << radi.message;
  options.method = solvers::SparseRiccatiMethod::newton_adi;
  // K's error is about the residual times a condition number: at the default 1e-10 Newton-ADI
  // stopped at 8e-11 with K 3e-8 off; 1e-11 gives the 1e-8 of the target.
  options.tolerance = 1e-11;
  const solvers::SparseRiccatiResult r = solvers::solve_sparse_care(problem, options);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.method, "newton-adi");
  EXPECT_LE(r.relative_residual, 1e-11);
  EXPECT_LE(r.verified_residual, 1e-11);

  solvers::RiccatiProblem dense;
  dense.A = Matrix(sys.A());
  dense.E = Matrix(sys.E());
  dense.B = sys.B();
  dense.Q = sys.C().transpose() * sys.C();
  dense.R = Matrix::Identity(7, 7);
  const solvers::RiccatiResult x = solvers::solve_care(dense);
  ASSERT_TRUE(x.ok()) << x.message;
  EXPECT_LT(relative_difference(r.K, x.K), 1e-8);
  EXPECT_LT(relative_difference(r.K, radi.K), 1e-8);
  EXPECT_NEAR(r.K.norm(), 7.04101117e-02, 1e-9);
  // K = B'XE of the returned factor; the closed loop as the reference, by QZ and by Arnoldi.
  const Matrix K = (sys.B().transpose() * r.Z) * (r.Z.transpose() * sys.E());
  EXPECT_LT(relative_difference(r.K, K), 1e-10);
  EXPECT_EQ(r.closed_loop_method, "qz");
  EXPECT_NEAR(r.closed_loop_margin, 1.80667858e-05, 1e-12);
  options.stability_check_max_n = 100;
  const solvers::SparseRiccatiResult a = solvers::solve_sparse_care(problem, options);
  ASSERT_TRUE(a.ok()) << a.message;
  EXPECT_EQ(a.closed_loop_method, "arnoldi(6 nearest 0)");
  EXPECT_NEAR(a.closed_loop_margin, 1.80667858e-05, 1e-12);
}

TEST(RailModel, RadiResidualOnRail1357IsVerifiedFromTheFactor) {
  KESTREL_REQUIRE_SHARED(path, "rail/rail_1357.mat");
  const SparseStateSpace sys = io::read_sparse_model(path);
  solvers::SparseRiccatiOptions options;
  options.method = solvers::SparseRiccatiMethod::radi;
  options.verify_residual = true;
  const solvers::SparseRiccatiResult r = solvers::solve_sparse_care(sys.lqr_problem(), options);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LE(r.relative_residual, 1e-10);
  EXPECT_LE(r.verified_residual, 1e-10);
  // The gain accumulated step by step is B'XE of the returned factor.
  const Matrix K = (sys.B().transpose() * r.Z) * (r.Z.transpose() * sys.E());
  EXPECT_LT(relative_difference(r.K, K), 1e-10);
}

}  // namespace
}  // namespace kestrel::lti
