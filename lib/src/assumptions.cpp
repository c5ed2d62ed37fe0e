// Structural assumptions with data-relative tolerances; see assumptions.hpp for the rules.
#include "kestrel/lti/assumptions.hpp"

#include <lapacke.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "kestrel/lti/interconnect.hpp"
#include "message_numbers.hpp"

namespace kestrel::lti {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();

using detail::fmt;

// The balanced matrix in real Schur form, T = Q' Mb Q with Mb = D^-1 M D, and the
// first-order error bound of each eigenvalue (in T's diagonal order).
struct SchurWithBounds {
  Matrix T, Q;
  Vector scaling;  // D
  std::vector<LocatedMode> modes;
  bool ok = false;
};

SchurWithBounds schur_with_bounds(const Matrix& M, bool discrete) {
  const Index n = M.rows();
  SchurWithBounds s;
  s.T = M;
  s.Q = Matrix::Identity(n, n);
  s.scaling = Vector::Ones(n);
  if (n == 0) {
    s.ok = true;
    return s;
  }
  const lapack_int ln = static_cast<lapack_int>(n);
  lapack_int ilo = 1, ihi = ln;
  // Scaling only: a permutation would change which states the staircase sees first, not the
  // answer, and the diagonal scaling is what tightens the bounds of badly scaled plants.
  if (LAPACKE_dgebal(LAPACK_COL_MAJOR, 'S', ln, s.T.data(), ln, &ilo, &ihi, s.scaling.data()) !=
      0) {
    s.T = M;
    s.scaling.setOnes();
  }
  const double norm1 = s.T.cwiseAbs().colwise().sum().maxCoeff();
  Vector wr(n), wi(n);
  lapack_int sdim = 0;
  if (LAPACKE_dgees(LAPACK_COL_MAJOR, 'V', 'N', nullptr, ln, s.T.data(), ln, &sdim, wr.data(),
                    wi.data(), s.Q.data(), ln) != 0)
    return s;
  // Condition numbers of the eigenvalues of T (dtrsna needs T's left and right eigenvectors).
  Matrix VL(n, n), VR(n, n);
  lapack_int used = 0;
  if (LAPACKE_dtrevc(LAPACK_COL_MAJOR, 'B', 'A', nullptr, ln, s.T.data(), ln, VL.data(), ln,
                     VR.data(), ln, ln, &used) != 0)
    return s;
  Vector cond(n), sep(n);
  if (LAPACKE_dtrsna(LAPACK_COL_MAJOR, 'E', 'A', nullptr, ln, s.T.data(), ln, VL.data(), ln,
                     VR.data(), ln, cond.data(), sep.data(), ln, &used) != 0)
    return s;
  const double backward = double(n) * kEps * norm1;
  ComplexVector values(n);
  Vector first(n);
  for (Index i = 0; i < n; ++i) {
    values(i) = Complex(wr(i), wi(i));
    first(i) = cond(i) > 0.0 ? kModeBoundSafety * backward / cond(i) : kInf;
  }
  const Vector bounds = eigenvalue_error_bounds(values, first, backward, norm1);
  s.modes.resize(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) {
    LocatedMode& mode = s.modes[static_cast<std::size_t>(i)];
    mode.value = values(i);
    mode.error_bound = bounds(i);
    mode.location = locate(mode.value, mode.error_bound, discrete);
  }
  s.ok = true;
  return s;
}

// The uncontrollable modes of (A, B) that are not stable: the staircase on the part of the
// Schur form that is not stable (assumptions.hpp).
std::vector<Complex> hidden_unstable_modes(const Matrix& A, const Matrix& B,
                                           const StabilizabilityOptions& options) {
  const Index n = A.rows();
  if (n == 0) return {};
  SchurWithBounds s = schur_with_bounds(A, options.discrete);
  Matrix T22, B2;
  if (s.ok) {
    std::vector<lapack_logical> select(static_cast<std::size_t>(n), 0);
    for (Index i = 0; i < n; ++i)
      select[static_cast<std::size_t>(i)] =
          s.modes[static_cast<std::size_t>(i)].location == ModeLocation::stable;
    // dtrsen needs both halves of a complex pair selected alike; the pair shares its bound.
    Vector wr(n), wi(n);
    lapack_int m = 0;
    double cond_s = 0.0, sep = 0.0;
    const lapack_int ln = static_cast<lapack_int>(n);
    // The Fortran routine with its own workspace: LAPACKE_dtrsen with JOB = 'N' segfaulted
    // here (Debian's liblapacke 3 with OpenBLAS).
    const char job = 'N', compq = 'V';
    lapack_int lwork = std::max<lapack_int>(1, ln), liwork = 1, info = 0;
    std::vector<double> work(static_cast<std::size_t>(lwork));
    std::vector<lapack_int> iwork(1);
    LAPACK_dtrsen(&job, &compq, select.data(), &ln, s.T.data(), &ln, s.Q.data(), &ln, wr.data(),
                  wi.data(), &m, &cond_s, &sep, work.data(), &lwork, iwork.data(), &liwork, &info);
    if (info == 0) {
      const Index k = n - m;
      T22 = s.T.bottomRightCorner(k, k);
      const Matrix Bb = s.scaling.cwiseInverse().asDiagonal() * B;
      B2 = (s.Q.transpose() * Bb).bottomRows(k);
    } else {
      s.ok = false;
    }
  }
  if (!s.ok) {  // keep the whole system (the slow, exact path)
    T22 = A;
    B2 = B;
  }
  StructureOptions structure;
  structure.tolerance = options.staircase_tolerance;
  const StructureForm form =
      controllability(StateSpace(T22, B2, Matrix::Zero(0, T22.rows()), Matrix::Zero(0, B.cols())),
                      structure);
  std::vector<Complex> modes;
  for (Index k = 0; k < form.hidden_modes.size(); ++k) {
    // Everything in T22 is unstable or on the boundary within its bound; a hidden mode that
    // computes as clearly stable here (only when the Schur split failed) is not reported.
    const Complex mode = form.hidden_modes(k);
    const bool stable = options.discrete ? std::abs(mode) < 1.0 : mode.real() < 0.0;
    if (!s.ok && stable) continue;
    modes.push_back(mode);
  }
  return modes;
}

AssumptionCheck hidden_modes_check(const std::string& name, const Matrix& A, const Matrix& B,
                                   const StabilizabilityOptions& options, const char* what) {
  AssumptionCheck check{name, true, "", {}};
  const std::vector<Complex> modes = hidden_unstable_modes(A, B, options);
  const PointFormatter format = options.format ? options.format : PointFormatter([](Complex v) { return fmt(v); });
  if (modes.empty()) {
    check.detail = std::string("every ") + what + " mode is stable";
    return check;
  }
  check.holds = false;
  check.witnesses = modes;
  std::string list;
  for (const Complex& mode : modes) {
    list += (list.empty() ? "" : ", ") + format(mode) +
            " (PBH sigma_min / norm = " + fmt(pbh_number(A, B, mode)) + ")";
  }
  check.detail = std::string(what) + " mode(s) not stable: " + list;
  return check;
}

}  // namespace

const char* to_string(ModeLocation location) {
  switch (location) {
    case ModeLocation::stable:
      return "stable";
    case ModeLocation::boundary:
      return "boundary";
    case ModeLocation::unstable:
      return "unstable";
  }
  return "unknown";
}

ModeLocation locate(Complex value, double error_bound, bool discrete) {
  const double signed_distance = discrete ? std::abs(value) - 1.0 : value.real();
  if (!(std::abs(signed_distance) > error_bound)) return ModeLocation::boundary;
  return signed_distance < 0.0 ? ModeLocation::stable : ModeLocation::unstable;
}

std::vector<LocatedMode> located_eigenvalues(const Matrix& M, bool discrete) {
  require_square(M, "M");
  require_finite(M, "M");
  SchurWithBounds s = schur_with_bounds(M, discrete);
  if (!s.ok) {
    // No bounds: every eigenvalue is reported at the boundary (nothing can be decided).
    const ComplexVector values = sorted_eigenvalues(M);
    std::vector<LocatedMode> modes;
    for (Index i = 0; i < values.size(); ++i)
      modes.push_back({values(i), kInf, ModeLocation::boundary});
    return modes;
  }
  return s.modes;
}

double pbh_number(const Matrix& A, const Matrix& B, Complex lambda) {
  const Index n = A.rows(), m = B.cols();
  if (n == 0) return kInf;
  ComplexMatrix pencil(n, n + m);
  pencil.leftCols(n) = A.cast<Complex>();
  pencil.leftCols(n).diagonal().array() -= lambda;
  pencil.rightCols(m) = B.cast<Complex>();
  Matrix AB(n, n + m);
  AB << A, B;
  const double scale = std::max(AB.norm(), std::numeric_limits<double>::min());
  return Eigen::JacobiSVD<ComplexMatrix>(pencil).singularValues()(n - 1) / scale;
}

AssumptionCheck check_stabilizable(const std::string& name, const Matrix& A, const Matrix& B,
                                   const StabilizabilityOptions& options) {
  return hidden_modes_check(name, A, B, options, "uncontrollable");
}

AssumptionCheck check_detectable(const std::string& name, const Matrix& A, const Matrix& C,
                                 const StabilizabilityOptions& options) {
  return hidden_modes_check(name, A.transpose(), C.transpose(), options, "unobservable");
}

AssumptionCheck check_full_column_rank(const std::string& name, const Matrix& D, const Matrix& M) {
  AssumptionCheck check{name, true, "", {}};
  const Index required = D.cols();
  Matrix MD(D.rows(), M.cols() + D.cols());
  MD << M, D;
  const double scale = MD.size() > 0 ? Eigen::JacobiSVD<Matrix>(MD).singularValues()(0) : 0.0;
  Index rank = 0;
  double smin = 0.0;
  const Index k = std::min(D.rows(), D.cols());
  if (k > 0) {
    const Vector s = Eigen::JacobiSVD<Matrix>(D).singularValues();
    smin = s(k - 1);
    for (Index i = 0; i < k; ++i)
      if (s(i) > kRankTolerance * scale && s(i) > 0.0) ++rank;
  }
  check.holds = rank == required;
  check.detail = "rank " + std::to_string(rank) + " of " + std::to_string(required) + " (" +
                 std::to_string(D.rows()) + " x " + std::to_string(D.cols()) +
                 ", sigma_min = " + fmt(smin) + ", tolerance " + fmt(kRankTolerance * scale) + ")";
  return check;
}

AssumptionCheck check_no_axis_zeros(const std::string& name, const Matrix& A, const Matrix& B,
                                    const Matrix& C, const Matrix& D,
                                    const std::function<std::string(double)>& axis_point) {
  AssumptionCheck check{name, true, "", {}};
  // On the balanced states (exact power-of-2 scaling, same zeros): the error bounds then see
  // the norm of the balanced data, not a single large entry of a badly scaled realization.
  const ZerosResult zeros = invariant_zeros(balance(StateSpace(A, B, C, D)).system);
  if (zeros.status != ZerosStatus::kSuccess) {
    check.holds = false;
    check.detail = "the zeros could not be computed: " + zeros.message;
    return check;
  }
  auto point = [&](double w) {
    return axis_point ? axis_point(w) : "s = j" + fmt(w) + " (w = " + fmt(w) + " rad/s)";
  };
  std::string found;
  for (Index k = 0; k < zeros.zeros.size(); ++k) {
    const Complex z = zeros.zeros(k);
    if (locate(z, zeros.error_bounds(k), false) != ModeLocation::boundary)
      continue;
    check.witnesses.push_back(z);
    if (z.imag() < 0.0) continue;  // one of each conjugate pair in the message
    check.holds = false;
    found += (found.empty() ? "" : ", ") + point(z.imag()) + " (Re = " + fmt(z.real()) +
             ", error bound " + fmt(zeros.error_bounds(k)) + ")";
  }
  if (!check.witnesses.empty()) check.holds = false;
  check.detail = check.holds ? std::to_string(zeros.zeros.size()) +
                                   " finite zeros, none on the imaginary axis"
                             : "zero(s) at " + found;
  return check;
}

}  // namespace kestrel::lti
