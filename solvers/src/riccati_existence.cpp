#include "riccati_existence.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "dense_kernels.hpp"
#include "schur_kernels.hpp"

namespace kestrel::solvers::detail {

ExistenceEvidence care_existence(const RiccatiData& d) {
  ExistenceEvidence e;
  if (d.discrete || !d.has_reduced || d.n == 0) return e;
  const Index n = d.n;
  constexpr double eps = std::numeric_limits<double>::epsilon();
  // Gt >= 0: the LQ case, where the theorem applies.
  const Eigen::SelfAdjointEigenSolver<Matrix> g_eig(d.Gt, Eigen::EigenvaluesOnly);
  const double g_norm = d.Gt.norm();
  if (g_eig.info() != Eigen::Success ||
      g_eig.eigenvalues().minCoeff() < -10.0 * double(n) * eps * g_norm) {
    e.reason = "G is indefinite (an H-inf type equation): existence not decided";
    return e;
  }
  // Input directions: Bt when there is one, else the range of Gt's square root.
  Matrix input = d.Bt;
  if (input.size() == 0 || d.g_form) {
    const Eigen::SelfAdjointEigenSolver<Matrix> g_full(d.Gt);
    input = g_full.eigenvectors() *
            g_full.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  }
  const double a_norm = d.At.norm(), b_norm = input.norm();
  if (!(b_norm > 0.0)) input = Matrix::Zero(n, 1);
  const ComplexMatrix Bc = (b_norm > 0.0 ? (a_norm > 0.0 ? a_norm : 1.0) / b_norm : 0.0) *
                           input.cast<Complex>();
  const Eigen::EigenSolver<Matrix> a_eig(d.At, false);
  if (a_eig.info() != Eigen::Success) return e;
  double weakest = std::numeric_limits<double>::infinity();
  Complex weakest_lambda;
  for (Index i = 0; i < n; ++i) {
    const Complex lambda = a_eig.eigenvalues()(i);
    if (lambda.real() < -std::sqrt(eps) * a_norm) continue;
    ComplexMatrix M(n, n + Bc.cols());
    M.leftCols(n) = d.At.cast<Complex>();
    M.leftCols(n).diagonal().array() -= lambda;
    M.rightCols(Bc.cols()) = Bc;
    const Eigen::JacobiSVD<ComplexMatrix> svd(M);
    const double s = svd.singularValues()(n - 1) / std::max(a_norm + std::abs(lambda), 1e-300);
    if (s < weakest) {
      weakest = s;
      weakest_lambda = lambda;
    }
  }
  if (weakest <= kClearlyUncontrollable) {
    e.verdict = ExistenceEvidence::Verdict::does_not_exist;
    e.reason = "(A, B) is not stabilizable: the eigenvalue " + format_complex(weakest_lambda) +
               " of A is uncontrollable (relative PBH singular value " +
               message_number(weakest) + ")";
    return e;
  }
  if (!(weakest >= kClearlyControllable)) {
    e.reason = "(A, B) is nearly unstabilizable at the eigenvalue " +
               format_complex(weakest_lambda) + " (relative PBH singular value " +
               message_number(weakest) + "): existence not decided";
    return e;
  }
  Matrix H(2 * n, 2 * n);
  H << d.At, -d.Gt, -d.Qt, -d.At.transpose();
  const double h_norm = balance_in_place(H);
  int info = 0;
  const ComplexVector lambda = eigenvalues_only(H, info);
  if (info != 0) return e;
  double axis = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < lambda.size(); ++i) axis = std::min(axis, std::abs(lambda(i).real()));
  const std::string stabilizable =
      std::isfinite(weakest)
          ? "(A, B) is stabilizable: smallest relative PBH singular value " +
                message_number(weakest) + " at " + format_complex(weakest_lambda)
          : "(A, B) is stabilizable: A has no eigenvalue in the closed right half plane";
  if (!(axis > std::sqrt(eps) * h_norm)) {
    e.reason = stabilizable + ", but a Hamiltonian eigenvalue lies within " +
               message_number(axis) + " of the imaginary axis: existence not decided";
    return e;
  }
  e.verdict = ExistenceEvidence::Verdict::exists;
  e.reason = stabilizable + ", and every Hamiltonian eigenvalue is at least " +
             message_number(axis) + " from the imaginary axis";
  return e;
}

}  // namespace kestrel::solvers::detail
