#include "kestrel/lti/analysis.hpp"

#include "kestrel/lti/assumptions.hpp"

#include <lapacke.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

namespace kestrel::lti {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();

void sort_complex(ComplexVector& values) {
  std::sort(values.data(), values.data() + values.size(), [](const Complex& a, const Complex& b) {
    if (a.real() != b.real()) return a.real() < b.real();
    return a.imag() < b.imag();
  });
}

double validated_tolerance(double tolerance, std::string_view name) {
  if (!std::isfinite(tolerance) || tolerance < 0.0) {
    std::ostringstream os;
    os << "expected 0 (default) or a positive finite tolerance, got " << tolerance;
    throw_invalid(name, os.str());
  }
  return tolerance;
}

Index numerical_rank(const Eigen::JacobiSVD<Matrix>& svd, double tolerance) {
  const Vector& s = svd.singularValues();
  Index rank = 0;
  while (rank < s.size() && s(rank) > tolerance) ++rank;
  return rank;
}

// Orthogonal staircase of the pair (A, B): Q' A Q block upper Hessenberg with
// full-row-rank sub-diagonal blocks, Q' B = [B1; 0] (Van Dooren 1981).
struct PairStaircase {
  Matrix Q, A, B;
  Index dimension = 0;
  std::vector<Index> block_sizes;
};

PairStaircase pair_staircase(const Matrix& A, const Matrix& B, double tolerance) {
  const Index n = A.rows();
  PairStaircase s{Matrix::Identity(n, n), A, B, 0, {}};
  Index done = 0;         // leading states already in the staircase
  Index last_start = -1;  // columns of the previous block (-1: the panel is B)
  Index last_size = 0;
  while (done < n) {
    const Index rest = n - done;
    const Matrix panel = last_start < 0 ? Matrix(s.B.bottomRows(rest))
                                        : Matrix(s.A.block(done, last_start, rest, last_size));
    if (panel.cols() == 0) break;
    Eigen::JacobiSVD<Matrix> svd(panel, Eigen::ComputeFullU);
    const Index rank = numerical_rank(svd, tolerance);
    if (rank == 0) break;
    const Matrix& U = svd.matrixU();
    s.A.bottomRows(rest) = U.transpose() * s.A.bottomRows(rest);
    s.A.rightCols(rest) = s.A.rightCols(rest) * U;
    s.B.bottomRows(rest) = U.transpose() * s.B.bottomRows(rest);
    s.Q.rightCols(rest) = s.Q.rightCols(rest) * U;
    // The rows below the rank are <= tolerance: make the form exact.
    if (last_start < 0) {
      s.B.bottomRows(rest - rank).setZero();
    } else {
      s.A.block(done + rank, last_start, rest - rank, last_size).setZero();
    }
    s.block_sizes.push_back(rank);
    last_start = done;
    last_size = rank;
    done += rank;
  }
  s.dimension = done;
  // Below the staircase everything is zero up to the tolerance: make it exact.
  s.A.bottomLeftCorner(n - done, done).setZero();
  s.B.bottomRows(n - done).setZero();
  return s;
}

// sigma_min([A - lambda I, B]) at each eigenvalue of A, relative to scale.
std::vector<PbhCheck> pbh_checks(const Matrix& A, const Matrix& B, const ComplexVector& eigenvalues,
                                 double scale, double threshold) {
  const Index n = A.rows(), m = B.cols();
  std::vector<PbhCheck> checks;
  for (Index k = 0; k < eigenvalues.size(); ++k) {
    ComplexMatrix pencil(n, n + m);
    pencil.leftCols(n) = A.cast<Complex>();
    pencil.leftCols(n).diagonal().array() -= eigenvalues(k);
    pencil.rightCols(m) = B.cast<Complex>();
    Eigen::JacobiSVD<ComplexMatrix> svd(pencil);
    const double sigma = svd.singularValues()(n - 1) / std::max(scale, 1e-300);
    checks.push_back({eigenvalues(k), sigma, sigma > threshold});
  }
  return checks;
}

// Common part of controllability/observability on the pair (A, B).
StructureForm pair_structure(const Matrix& A, const Matrix& B, const StructureOptions& options) {
  const Index n = A.rows();
  const double given = validated_tolerance(options.tolerance, "options.tolerance");
  const double given_pbh = validated_tolerance(options.pbh_tolerance, "options.pbh_tolerance");
  Matrix AB(n, n + B.cols());
  AB << A, B;
  const double scale = AB.norm();
  StructureForm form;
  form.tolerance = given > 0.0 ? given : 10.0 * double(n) * double(n) * kEps * scale;
  form.pbh_tolerance = given_pbh > 0.0 ? given_pbh : std::sqrt(kEps);
  PairStaircase s = pair_staircase(A, B, form.tolerance);
  form.dimension = s.dimension;
  form.block_sizes = std::move(s.block_sizes);
  form.Q = std::move(s.Q);
  form.A = std::move(s.A);
  form.B = std::move(s.B);
  const Index nu = n - form.dimension;
  form.hidden_modes = sorted_eigenvalues(form.A.bottomRightCorner(nu, nu));
  const ComplexVector eigenvalues = sorted_eigenvalues(A);
  form.pbh = pbh_checks(A, B, eigenvalues, scale, form.pbh_tolerance);
  const double match = std::sqrt(kEps) * std::max(1.0, A.norm());
  auto near_hidden = [&](const Complex& lambda) {
    for (Index k = 0; k < form.hidden_modes.size(); ++k)
      if (std::abs(form.hidden_modes(k) - lambda) <= match) return true;
    return false;
  };
  for (const PbhCheck& check : form.pbh)
    if (!check.full_rank && !near_hidden(check.eigenvalue)) form.pbh_consistent = false;
  for (Index k = 0; k < form.hidden_modes.size(); ++k) {
    bool found = false;
    for (const PbhCheck& check : form.pbh)
      if (!check.full_rank && std::abs(check.eigenvalue - form.hidden_modes(k)) <= match)
        found = true;
    if (!found) form.pbh_consistent = false;
  }
  return form;
}

// The system matrices during the zero reduction (plain matrices, any sizes).
struct Quadruple {
  Matrix A, B, C, D;
};

// One pass of the Emami-Naeini & Van Dooren reduction: returns a system with the
// same finite zeros and normal rank of G whose D has full row rank.
//   Qd' D = [0; Dt] (Dt full row rank r), Qd' C = [C1; C2].
//   C1 V = [0 Ch] (Ch full column rank rho): the rho states x2 are fixed by the
//   outputs C1, so they leave; their derivative rows become outputs:
//   (A, B, C, D) <- (A11, B1, [A21; C21], [B2; Dt]).
Quadruple reduce_to_full_row_rank(Quadruple s, double tolerance) {
  while (true) {
    const Index n = s.A.rows(), m = s.B.cols(), p = s.C.rows();
    if (p == 0) return s;
    Matrix Ud = Matrix::Identity(p, p);
    Index r = 0;
    if (m > 0) {
      Eigen::JacobiSVD<Matrix> svd(s.D, Eigen::ComputeFullU);
      r = numerical_rank(svd, tolerance);
      Ud = svd.matrixU();
    }
    if (r == p) return s;
    Matrix Qd(p, p);
    Qd << Ud.rightCols(p - r), Ud.leftCols(r);
    const Matrix Cq = Qd.transpose() * s.C;
    const Matrix Dt = (Qd.transpose() * s.D).bottomRows(r);
    const Matrix C1 = Cq.topRows(p - r);
    const Matrix C2 = Cq.bottomRows(r);
    Index rho = 0;
    Matrix V;
    if (n > 0) {
      Eigen::JacobiSVD<Matrix> svd(C1, Eigen::ComputeFullV);
      rho = numerical_rank(svd, tolerance);
      V = svd.matrixV();
    }
    if (rho == 0) {
      // The rows [C1 0] of the pencil vanish: they carry no zeros.
      s.C = C2;
      s.D = Dt;
      continue;
    }
    const Index k = n - rho;
    Matrix Vr(n, n);
    Vr << V.rightCols(k), V.leftCols(rho);
    const Matrix At = Vr.transpose() * s.A * Vr;
    const Matrix Bt = Vr.transpose() * s.B;
    const Matrix C2t = C2 * Vr;
    Quadruple next;
    next.A = At.topLeftCorner(k, k);
    next.B = Bt.topRows(k);
    next.C.resize(rho + r, k);
    next.C << At.bottomLeftCorner(rho, k), C2t.leftCols(k);
    next.D.resize(rho + r, m);
    next.D << Bt.bottomRows(rho), Dt;
    s = std::move(next);
  }
}

Quadruple transposed(const Quadruple& s) {
  return {s.A.transpose(), s.C.transpose(), s.B.transpose(), s.D.transpose()};
}

// Generalized eigenvalues alpha / beta of (Af, Bf) by LAPACK dggevx (no balancing), |beta| in
// beta_abs and the reciprocal condition numbers RCONDE in rcond (the chordal distance of a
// computed eigenvalue to an exact one is at most ||(dA, dB)||_F / rcond to first order).
// Complex pairs are made exactly conjugate so that sorting is deterministic.
ComplexVector generalized_eigenvalues(Matrix Af, Matrix Bf, Vector& beta_abs, Vector& rcond,
                                      lapack_int& info) {
  const Index n = Af.rows();
  const lapack_int ld = static_cast<lapack_int>(std::max<Index>(1, n));
  Vector alphar(n), alphai(n), beta(n), lscale(n), rscale(n), rconde(n), rcondv(n);
  Matrix VL(std::max<Index>(1, n), std::max<Index>(1, n)), VR(VL.rows(), VL.cols());
  lapack_int ilo = 0, ihi = 0;
  double abnrm = 0.0, bbnrm = 0.0;
  info = LAPACKE_dggevx(LAPACK_COL_MAJOR, 'N', 'V', 'V', 'E', static_cast<lapack_int>(n),
                        Af.data(), ld, Bf.data(), ld, alphar.data(), alphai.data(), beta.data(),
                        VL.data(), ld, VR.data(), ld, &ilo, &ihi, lscale.data(), rscale.data(),
                        &abnrm, &bbnrm, rconde.data(), rcondv.data());
  beta_abs = beta.cwiseAbs();
  rcond = rconde;
  ComplexVector values(n);
  for (Index i = 0; i < n; ++i) {
    values(i) = Complex(alphar(i), alphai(i)) / beta(i);
    if (alphai(i) > 0.0 && i + 1 < n) {
      // dggevx stores a pair consecutively, positive imaginary part first.
      values(i + 1) = std::conj(values(i));
      beta_abs(i + 1) = beta_abs(i);
      rcond(i + 1) = rcond(i);
      ++i;
    }
  }
  return values;
}

}  // namespace

ComplexVector sorted_eigenvalues(const Matrix& A) {
  require_square(A, "A");
  require_finite(A, "A");
  const Index n = A.rows();
  ComplexVector values(n);
  if (n == 0) return values;
  Matrix work = A;
  Vector wr(n), wi(n);
  double dummy = 0.0;
  const lapack_int info =
      LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', 'N', static_cast<lapack_int>(n), work.data(),
                    static_cast<lapack_int>(n), wr.data(), wi.data(), &dummy, 1, &dummy, 1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (Index i = 0; i < n; ++i) {
    // dgeev: info > 0 means entries info+1..n converged, the others did not.
    const bool converged = info == 0 || i >= info;
    values(i) = converged ? Complex(wr(i), wi(i)) : Complex(nan, nan);
  }
  sort_complex(values);
  return values;
}

ComplexVector poles(const StateSpace& sys) { return sorted_eigenvalues(sys.A()); }

Vector eigenvalue_error_bounds(const ComplexVector& values, const Vector& first_order,
                               double backward_error, double norm) {
  const Index k = values.size();
  Vector bounds = first_order;
  if (!(norm > 0.0) || !(backward_error > 0.0)) return bounds;
  // Order-2 Hoelder radius: how far a double eigenvalue can split under the backward error.
  const double radius = 2.0 * std::sqrt(backward_error * norm);
  for (Index i = 0; i < k; ++i) {
    Complex mean = 0.0;
    Index cluster = 0;
    for (Index j = 0; j < k; ++j) {
      if (std::abs(values(j) - values(i)) > radius) continue;
      mean += values(j);
      ++cluster;
    }
    if (cluster < 2) continue;
    mean /= double(cluster);
    double spread = 0.0;
    for (Index j = 0; j < k; ++j)
      if (std::abs(values(j) - values(i)) <= radius)
        spread = std::max(spread, std::abs(values(j) - mean));
    const double cluster_bound = 2.0 * spread + 10.0 * double(cluster) * backward_error;
    bounds(i) = std::min(bounds(i), cluster_bound);
  }
  return bounds;
}

double stability_margin(const StateSpace& sys) {
  const ComplexVector p = poles(sys);
  if (sys.is_discrete()) {
    double margin = 0.0;
    for (Index i = 0; i < p.size(); ++i) margin = std::max(margin, std::abs(p(i)));
    return margin;
  }
  double margin = -kInf;
  for (Index i = 0; i < p.size(); ++i) margin = std::max(margin, p(i).real());
  return margin;
}

bool is_stable(const StateSpace& sys) {
  return stability_margin(sys) < (sys.is_discrete() ? 1.0 : 0.0);
}

DcGainResult dc_gain(const StateSpace& sys) {
  const Index n = sys.num_states(), p = sys.num_outputs(), m = sys.num_inputs();
  const double lambda0 = sys.is_discrete() ? 1.0 : 0.0;
  DcGainResult result;
  result.gain = sys.D();
  if (n == 0) {
    result.message = "static gain";
    return result;
  }
  const double singular_tolerance =
      10.0 * double(n) * kEps * (sys.A().norm() + lambda0 * std::sqrt(double(n)));
  auto shifted = [&](const Matrix& A) {
    Matrix M = -A;
    M.diagonal().array() += lambda0;
    return M;
  };
  const Matrix M = shifted(sys.A());
  Eigen::JacobiSVD<Matrix> svd(M);
  const Vector& s = svd.singularValues();
  result.reciprocal_condition = s(0) > 0.0 ? s(n - 1) / s(0) : 0.0;
  if (s(n - 1) > singular_tolerance) {
    result.gain = sys.D() + sys.C() * M.partialPivLu().solve(sys.B());
    result.message = "finite";
    return result;
  }
  // M is singular: decide per channel on its minimal realization.
  for (Index i = 0; i < p; ++i) {
    for (Index j = 0; j < m; ++j) {
      const StateSpace channel(sys.A(), sys.B().col(j), sys.C().row(i), sys.D().block(i, j, 1, 1),
                               sys.sample_time());
      const StateSpace minimal = minimal_realization(channel);
      const Index nr = minimal.num_states();
      if (nr == 0) {
        result.gain(i, j) = sys.D()(i, j);
        continue;
      }
      const Matrix Mr = shifted(minimal.A());
      Eigen::JacobiSVD<Matrix> channel_svd(Mr);
      if (channel_svd.singularValues()(nr - 1) <= singular_tolerance) {
        result.gain(i, j) = kInf;
        result.infinite_channels.emplace_back(i, j);
      } else {
        result.gain(i, j) =
            sys.D()(i, j) + (minimal.C() * Mr.partialPivLu().solve(minimal.B()))(0, 0);
      }
    }
  }
  std::ostringstream os;
  if (result.infinite_channels.empty()) {
    os << "finite: the modes at " << (sys.is_discrete() ? "z = 1" : "s = 0")
       << " are uncontrollable or unobservable in every channel";
  } else {
    result.status = DcGainStatus::kInfinite;
    os << "pole at " << (sys.is_discrete() ? "z = 1" : "s = 0") << " in channel(s)";
    for (const auto& [i, j] : result.infinite_channels)
      os << " (y" << i + 1 << ", u" << j + 1 << ")";
  }
  result.message = os.str();
  return result;
}

ZerosResult invariant_zeros(const StateSpace& sys, const ZerosOptions& options) {
  const double given = validated_tolerance(options.rank_tolerance, "options.rank_tolerance");
  const Index n = sys.num_states(), m = sys.num_inputs(), p = sys.num_outputs();
  Matrix system(n + p, n + m);
  system << sys.A(), sys.B(), sys.C(), sys.D();
  ZerosResult result;
  result.rank_tolerance =
      given > 0.0 ? given : 10.0 * double(n + p) * double(n + m) * kEps * system.norm();
  Quadruple s{sys.A(), sys.B(), sys.C(), sys.D()};
  s = reduce_to_full_row_rank(std::move(s), result.rank_tolerance);
  // The dual has the same zeros; reducing it makes D of full column rank as well.
  s = reduce_to_full_row_rank(transposed(s), result.rank_tolerance);
  const Index nf = s.A.rows(), q = s.D.rows();
  result.normal_rank = q;
  result.reduced_order = nf;
  if (nf == 0) {
    result.message = "no finite zeros";
    return result;
  }
  // [C D] Z = [0 Df]: Z from the QR of [C D]', columns reordered so the null part leads.
  Matrix CD(q, nf + q);
  CD << s.C, s.D;
  Matrix Z = Matrix::Identity(nf + q, nf + q);
  if (q > 0) {
    Eigen::HouseholderQR<Matrix> qr(CD.transpose());
    const Matrix Qfull = qr.householderQ() * Matrix::Identity(nf + q, nf + q);
    Z << Qfull.rightCols(nf), Qfull.leftCols(q);
  }
  Matrix AB(nf, nf + q);
  AB << s.A, s.B;
  const Matrix Af = (AB * Z).leftCols(nf);
  const Matrix Bf = Z.topLeftCorner(nf, nf);
  Vector beta_abs, rcond;
  lapack_int info = 0;
  const ComplexVector values = generalized_eigenvalues(Af, Bf, beta_abs, rcond, info);
  if (info != 0) {
    result.status = ZerosStatus::kQzFailed;
    std::ostringstream os;
    os << "LAPACK dggev failed on the reduced " << nf << " x " << nf << " pencil (info = " << info
       << ")";
    result.message = os.str();
    return result;
  }
  const double infinite_tolerance = 100.0 * double(nf) * kEps * Bf.norm();
  // Backward error of the orthogonal reduction and the QZ iteration: (n + p) eps ||S||_F
  // (the entries the rank decisions zero are rounding of that size in practice; the rank
  // tolerance is only their ceiling).
  const double backward = double(n + p) * kEps * system.norm();
  std::vector<std::pair<Complex, double>> finite;
  for (Index i = 0; i < nf; ++i) {
    if (beta_abs(i) <= infinite_tolerance) {
      ++result.num_infinite;
      continue;
    }
    // Chordal bound c = 10 backward / rcond (10: it is a first-order estimate);
    // |dz| <= c (1 + |z|^2) / (1 - c sqrt(1 + |z|^2)).
    const double c = rcond(i) > 0.0 ? 10.0 * backward / rcond(i) : kInf;
    const double w = std::sqrt(1.0 + std::norm(values(i)));
    const double bound = c * w < 1.0 ? c * w * w / (1.0 - c * w) : kInf;
    finite.emplace_back(values(i), bound);
  }
  {
    ComplexVector z(static_cast<Index>(finite.size()));
    Vector first(z.size());
    for (Index i = 0; i < z.size(); ++i) {
      z(i) = finite[static_cast<std::size_t>(i)].first;
      first(i) = finite[static_cast<std::size_t>(i)].second;
    }
    const Vector bounds = eigenvalue_error_bounds(z, first, backward, system.norm());
    for (Index i = 0; i < z.size(); ++i) finite[static_cast<std::size_t>(i)].second = bounds(i);
  }
  std::sort(finite.begin(), finite.end(), [](const auto& a, const auto& b) {
    if (a.first.real() != b.first.real()) return a.first.real() < b.first.real();
    return a.first.imag() < b.first.imag();
  });
  result.zeros.resize(static_cast<Index>(finite.size()));
  result.error_bounds.resize(static_cast<Index>(finite.size()));
  for (std::size_t i = 0; i < finite.size(); ++i) {
    result.zeros(static_cast<Index>(i)) = finite[i].first;
    result.error_bounds(static_cast<Index>(i)) = finite[i].second;
  }
  std::ostringstream os;
  os << result.zeros.size() << " finite zero(s) from a reduced pencil of order " << nf;
  result.message = os.str();
  return result;
}

ZerosResult transmission_zeros(const StateSpace& sys, const ZerosOptions& options) {
  validated_tolerance(options.rank_tolerance, "options.rank_tolerance");
  return invariant_zeros(minimal_realization(sys, options.rank_tolerance), options);
}

StructureForm controllability(const StateSpace& sys, const StructureOptions& options) {
  StructureForm form = pair_structure(sys.A(), sys.B(), options);
  form.C = sys.C() * form.Q;
  return form;
}

StructureForm observability(const StateSpace& sys, const StructureOptions& options) {
  StructureForm form = pair_structure(sys.A().transpose(), sys.C().transpose(), options);
  // Back from the dual: Q' A' Q = [Ac *; 0 Au] gives Q' A Q = [Ac' 0; *' Au'].
  form.A.transposeInPlace();
  form.C = form.B.transpose();
  form.B = form.Q.transpose() * sys.B();
  return form;
}

// The decision lives in assumptions.cpp (one rule for the syntheses and the analysis).
bool is_stabilizable(const StateSpace& sys, const StructureOptions& options) {
  StabilizabilityOptions o;
  o.discrete = sys.is_discrete();
  o.staircase_tolerance = validated_tolerance(options.tolerance, "options.tolerance");
  return check_stabilizable("stabilizable", sys.A(), sys.B(), o).holds;
}

bool is_detectable(const StateSpace& sys, const StructureOptions& options) {
  StabilizabilityOptions o;
  o.discrete = sys.is_discrete();
  o.staircase_tolerance = validated_tolerance(options.tolerance, "options.tolerance");
  return check_detectable("detectable", sys.A(), sys.C(), o).holds;
}

namespace {

// The controllable part of (A, B) for minimal_realization. The staircase at the strict
// tolerance (the backward error of its orthogonal steps) can keep an exactly uncontrollable
// part: after a small but genuine sub-diagonal block the later ones carry the rounding
// amplified by ||A|| / that block (issue 20: two copies of G driven by the same u, the hidden
// block's coupling 9e-9 = 2.3e-12 ||A|| against a strict tolerance of 1.4e-13 ||A||). So the
// staircase is also run at the loose tolerance (sqrt(eps), MATLAB minreal's default), and its
// cut is taken only when PBH confirms every mode it hides: sigma_min([A - lambda I, B]) at most
// sqrt(eps) ||[A B]||_F (the threshold of StructureForm's PBH checks).
PairStaircase controllable_part(const Matrix& A, const Matrix& B, double strict, double loose) {
  PairStaircase tight = pair_staircase(A, B, strict);
  if (!(loose > strict) || tight.dimension == 0) return tight;
  PairStaircase wide = pair_staircase(A, B, loose);
  if (wide.dimension >= tight.dimension) return tight;
  const Index n = A.rows(), hidden = n - wide.dimension;
  Matrix AB(n, n + B.cols());
  AB << A, B;
  const ComplexVector modes = sorted_eigenvalues(wide.A.bottomRightCorner(hidden, hidden));
  for (const PbhCheck& check : pbh_checks(A, B, modes, AB.norm(), std::sqrt(kEps)))
    if (check.full_rank) return tight;  // the loose cut would hide a controllable mode
  return wide;
}

}  // namespace

StateSpace minimal_realization(const StateSpace& sys, double tolerance) {
  validated_tolerance(tolerance, "tolerance");
  if (sys.num_states() == 0) return sys;
  Matrix A = sys.A(), B = sys.B(), C = sys.C();
  // Uncontrollable, then unobservable parts out, again until the order stops falling: a
  // tolerance-based cut can expose more (one pass suffices only in exact arithmetic).
  for (Index previous = -1; A.rows() > 0 && A.rows() != previous;) {
    previous = A.rows();
    const Index n = A.rows();
    Matrix system = Matrix::Zero(n + C.rows(), n + B.cols());
    system << A, B, C, Matrix::Zero(C.rows(), B.cols());
    double strict =
        tolerance > 0.0 ? tolerance : 10.0 * double(n) * double(n) * kEps * system.norm();
    if (strict == 0.0) strict = std::numeric_limits<double>::min();
    const double loose = tolerance > 0.0 ? 0.0 : std::sqrt(kEps) * system.norm();
    const PairStaircase c = controllable_part(A, B, strict, loose);
    const Index nc = c.dimension;
    const Matrix Ac = c.A.topLeftCorner(nc, nc);
    const Matrix Bc = c.B.topRows(nc);
    const Matrix Cc = (C * c.Q).leftCols(nc);
    const PairStaircase o = controllable_part(Ac.transpose(), Cc.transpose(), strict, loose);
    const Index no = o.dimension;
    A = o.A.transpose().topLeftCorner(no, no);
    B = (o.Q.transpose() * Bc).topRows(no);
    C = o.B.transpose().leftCols(no);
  }
  return StateSpace(A, B, C, sys.D(), sys.sample_time(), sys.input_names(), sys.output_names());
}

}  // namespace kestrel::lti
