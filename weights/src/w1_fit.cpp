// W1 fit: Ipopt log-Chebyshev start on the power spectrum, spectral factorization, NLopt SLSQP
// polish on a pole-zero parameterization, exact certificate (weight_certificate.cpp).
#include "kestrel/weights/w1_fit.hpp"

#include <nlopt.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpTNLP.hpp>
#include <limits>
#include <numbers>
#include <sstream>
#include <unsupported/Eigen/Polynomials>
#include <vector>

#include "kestrel/lti/interconnect.hpp"
#include "power_spectrum.hpp"

namespace kestrel::weights {
namespace {

constexpr double kDbPerNeper2 = 10.0 / std::numbers::ln10;  // dB per unit of ln |W|^2
constexpr double kDbPerNeper = 20.0 / std::numbers::ln10;   // dB per unit of ln |W|
// Gain margin added over the grid envelope so that the certificate's rounding bound (~1e-14
// relative) never decides: 1e-5 dB = 1.2e-6 relative.
constexpr double kSafetyDb = 1e-5;
constexpr double kMaxDamping = 1e3;       // zeta upper bound (pairs of well-separated real roots)
constexpr double kFrequencySpread = 1e3;  // roots within [w_min / 1e3, w_max * 1e3]

// Normalized problem: w_hat = w / w0 (w0 the geometric centre of the band), r_hat = r / r_ref
// (geometric mean), and the grid envelope e_k = max(r_{k-1}, r_k, r_{k+1}).
struct Problem {
  Vector w;      // w_hat
  Vector log_r;  // ln r_hat
  Vector log_e;  // ln e_hat
  double log_w0 = 0.0;
  double log_r_ref = 0.0;
  double min_damping = 1e-3;
};

// theta = [ln g, zero quads (ln wn, ln zeta)..., zero real (ln p), pole quads..., pole real].
// W_hat(s) = g prod (s^2 + 2 zeta wn s + wn^2)(s + p) / prod (...), all in normalized units.
struct Layout {
  int zero_quads = 0, zero_reals = 0, pole_quads = 0, pole_reals = 0;
  int size() const { return 1 + 2 * zero_quads + zero_reals + 2 * pole_quads + pole_reals; }
  int zeros() const { return 2 * zero_quads + zero_reals; }
  int poles() const { return 2 * pole_quads + pole_reals; }
};

Layout make_layout(int poles, int zeros) { return {zeros / 2, zeros % 2, poles / 2, poles % 2}; }

// F_k = ln |W_hat(j w_k)| and, when J != nullptr, dF_k/dtheta into row k of J (row stride).
void log_magnitude(const Layout& layout, const double* theta, const Vector& w, double* F, double* J,
                   int stride) {
  const Index count = w.size();
  for (Index k = 0; k < count; ++k) {
    const double wk = w(k);
    double value = theta[0];
    double* row = J != nullptr ? J + k * stride : nullptr;
    if (row != nullptr) row[0] = 1.0;
    int at = 1;
    const auto quad = [&](double sign) {
      const double wn = std::exp(theta[at]), zeta = std::exp(theta[at + 1]);
      const double a = (wn - wk) * (wn + wk), b = 2.0 * zeta * wn * wk;
      const double m2 = a * a + b * b;
      value += sign * 0.5 * std::log(m2);
      if (row != nullptr) {
        row[at] = sign * (2.0 * wn * wn * a + b * b) / m2;
        row[at + 1] = sign * b * b / m2;
      }
      at += 2;
    };
    const auto real = [&](double sign) {
      const double p = std::exp(theta[at]);
      const double m2 = wk * wk + p * p;
      value += sign * 0.5 * std::log(m2);
      if (row != nullptr) row[at] = sign * p * p / m2;
      at += 1;
    };
    for (int i = 0; i < layout.zero_quads; ++i) quad(1.0);
    for (int i = 0; i < layout.zero_reals; ++i) real(1.0);
    for (int i = 0; i < layout.pole_quads; ++i) quad(-1.0);
    for (int i = 0; i < layout.pole_reals; ++i) real(-1.0);
    F[k] = value;
  }
}

// Box bounds on theta (ln g free).
void parameter_bounds(const Layout& layout, const Problem& problem, std::vector<double>& lower,
                      std::vector<double>& upper) {
  const double lw = std::log(problem.w(0) / kFrequencySpread);
  const double uw = std::log(problem.w(problem.w.size() - 1) * kFrequencySpread);
  const double lz = std::log(problem.min_damping), uz = std::log(kMaxDamping);
  lower.assign(static_cast<std::size_t>(layout.size()), -HUGE_VAL);
  upper.assign(static_cast<std::size_t>(layout.size()), HUGE_VAL);
  int at = 1;
  const auto quads = [&](int count) {
    for (int i = 0; i < count; ++i, at += 2) {
      lower[at] = lw;
      upper[at] = uw;
      lower[at + 1] = lz;
      upper[at + 1] = uz;
    }
  };
  const auto reals = [&](int count) {
    for (int i = 0; i < count; ++i, ++at) {
      lower[at] = lw;
      upper[at] = uw;
    }
  };
  quads(layout.zero_quads);
  reals(layout.zero_reals);
  quads(layout.pole_quads);
  reals(layout.pole_reals);
}

void clamp_to_bounds(const Layout& layout, const Problem& problem, std::vector<double>& theta) {
  std::vector<double> lower, upper;
  parameter_bounds(layout, problem, lower, upper);
  for (std::size_t i = 0; i < theta.size(); ++i)
    theta[i] = std::clamp(theta[i], lower[i], upper[i]);
}

// Sets ln g so that the grid constraints ln|W(jw_k)| >= ln e_k hold with kSafetyDb to spare;
// returns the max log excess over r (nepers).
double normalize_gain(const Layout& layout, const Problem& problem, std::vector<double>& theta) {
  const Index count = problem.w.size();
  std::vector<double> F(static_cast<std::size_t>(count));
  log_magnitude(layout, theta.data(), problem.w, F.data(), nullptr, 0);
  double shift = -HUGE_VAL;
  for (Index k = 0; k < count; ++k) shift = std::max(shift, problem.log_e(k) - F[k]);
  shift += kSafetyDb / kDbPerNeper;
  theta[0] += shift;
  double excess = -HUGE_VAL;
  for (Index k = 0; k < count; ++k) excess = std::max(excess, F[k] + shift - problem.log_r(k));
  return excess;
}

// ---------------------------------------------------------------------------------------------
// Convex start (Ipopt). Power spectrum in the scaled basis beta_i(u) = C(n,i) u^i (1-u)^(n-i),
// u = xi / (1 + xi), xi = w_hat^2: N(xi) = (1 + xi)^n sum_{i<=m} a_i beta_i(u), so the monomial
// coefficients are a_i C(n,i) (likewise D with b). The basis is a partition of unity with entries
// in [0, 1] over the whole band, where plain monomials would span ~1e50 at order 6.
//   min tau  s.t.  g_lo_k = N_k / e_k^2 - D_k >= 0,  g_hi_k = tau D_k - N_k / r_k^2 >= 0,
//                  mean_k D_k = 1 (removes the scale of (N, D)),  tau >= 1,
// with N_k, D_k the scaled values. For fixed tau the feasible (a, b) form a convex cone, so every
// local minimum in tau is global (quasi-convexity).
class PowerSpectrumNlp : public Ipopt::TNLP {
 public:
  PowerSpectrumNlp(const Problem& problem, int poles, int zeros)
      : n_(poles), m_(zeros), count_(problem.w.size()) {
    basis_.resize(count_, n_ + 1);
    u_.resize(count_);
    r2_.resize(count_);
    e2_.resize(count_);
    for (Index k = 0; k < count_; ++k) {
      const double xi = problem.w(k) * problem.w(k);
      const double u = xi / (1.0 + xi), v = 1.0 / (1.0 + xi);
      u_(k) = u;
      double binomial = 1.0;
      for (int i = 0; i <= n_; ++i) {
        basis_(k, i) = binomial * std::pow(u, i) * std::pow(v, n_ - i);
        binomial = binomial * (n_ - i) / (i + 1.0);
      }
      r2_(k) = std::exp(2.0 * problem.log_r(k));
      e2_(k) = std::exp(2.0 * problem.log_e(k));
    }
    x_.assign(static_cast<std::size_t>(num_vars()), 0.0);
    // Start: D = 1 (partition of unity), N = c sum_{i<=m} beta_i with c making g_lo >= 0.
    for (Index k = 0; k < count_; ++k)
      start_c_ = std::max(start_c_, e2_(k) / basis_.row(k).head(m_ + 1).sum());
    double tau = 1.0;
    for (Index k = 0; k < count_; ++k)
      tau = std::max(tau, start_c_ * basis_.row(k).head(m_ + 1).sum() / r2_(k));
    start_tau_ = 1.05 * tau;
  }

  int num_vars() const { return (m_ + 1) + (n_ + 1) + 1; }
  int tau_index() const { return num_vars() - 1; }
  const std::vector<double>& solution() const { return x_; }
  // Monomial coefficients of N(xi) and D(xi), increasing powers.
  Vector numerator() const {
    Vector c(m_ + 1);
    double binomial = 1.0;
    for (int i = 0; i <= m_; ++i) {
      c(i) = x_[i] * binomial;
      binomial = binomial * (n_ - i) / (i + 1.0);
    }
    return c;
  }
  Vector denominator() const {
    Vector c(n_ + 1);
    double binomial = 1.0;
    for (int i = 0; i <= n_; ++i) {
      c(i) = x_[m_ + 1 + i] * binomial;
      binomial = binomial * (n_ - i) / (i + 1.0);
    }
    return c;
  }
  double tau() const { return x_[tau_index()]; }

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g,
                    Ipopt::Index& nnz_h_lag, IndexStyleEnum& index_style) override {
    n = num_vars();
    m = static_cast<Ipopt::Index>(2 * count_ + 1);
    nnz_jac_g = static_cast<Ipopt::Index>(count_ * (m_ + n_ + 2) + count_ * (m_ + n_ + 3) + n_ + 1);
    nnz_h_lag = n_ + 1;
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    for (Ipopt::Index i = 0; i < n; ++i) {
      x_l[i] = -kInfinity;
      x_u[i] = kInfinity;
    }
    x_l[tau_index()] = 1.0;
    for (Ipopt::Index j = 0; j < m; ++j) {
      g_l[j] = 0.0;
      g_u[j] = kInfinity;
    }
    g_l[m - 1] = g_u[m - 1] = 1.0;
    return true;
  }

  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    for (Ipopt::Index i = 0; i < n; ++i) x[i] = 0.0;
    for (int i = 0; i <= m_; ++i) x[i] = start_c_;
    for (int i = 0; i <= n_; ++i) x[m_ + 1 + i] = 1.0;
    x[tau_index()] = start_tau_;
    return true;
  }

  // Variable scaling (W1FitOptions::scaled_start, nlp_scaling_method user-scaling): a_i near the
  // envelope e^2 where beta_i peaks (u = i/n), since N ~ e^2 D there; a radius spanning 150 dB
  // makes the a_i span 1e15, which Ipopt's gradient-based row scaling alone leaves badly
  // conditioned. tau and the g_hi rows on the scale of the start's tau.
  bool get_scaling_parameters(Ipopt::Number& obj_scaling, bool& use_x_scaling, Ipopt::Index n,
                              Ipopt::Number* x_scaling, bool& use_g_scaling, Ipopt::Index m,
                              Ipopt::Number* g_scaling) override {
    obj_scaling = 1.0 / start_tau_;
    use_x_scaling = true;
    for (Ipopt::Index i = 0; i < n; ++i) x_scaling[i] = 1.0;
    for (int i = 0; i <= m_; ++i) {
      const double u = n_ > 0 ? static_cast<double>(i) / n_ : 0.5;
      Index nearest = 0;
      for (Index k = 0; k < count_; ++k)
        if (std::abs(u_(k) - u) < std::abs(u_(nearest) - u)) nearest = k;
      x_scaling[i] = 1.0 / e2_(nearest);
    }
    x_scaling[tau_index()] = 1.0 / start_tau_;
    use_g_scaling = true;
    for (Ipopt::Index j = 0; j < m; ++j) g_scaling[j] = 1.0;
    for (Index k = 0; k < count_; ++k) g_scaling[count_ + k] = 1.0 / start_tau_;
    return true;
  }

  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& obj_value) override {
    obj_value = x[tau_index()];
    return true;
  }

  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number*, bool, Ipopt::Number* grad_f) override {
    for (Ipopt::Index i = 0; i < n; ++i) grad_f[i] = 0.0;
    grad_f[tau_index()] = 1.0;
    return true;
  }

  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index m,
              Ipopt::Number* g) override {
    double mean_d = 0.0;
    const double tau = x[tau_index()];
    for (Index k = 0; k < count_; ++k) {
      double nk = 0.0, dk = 0.0;
      for (int i = 0; i <= m_; ++i) nk += x[i] * basis_(k, i);
      for (int i = 0; i <= n_; ++i) dk += x[m_ + 1 + i] * basis_(k, i);
      g[k] = nk / e2_(k) - dk;
      g[count_ + k] = tau * dk - nk / r2_(k);
      mean_d += dk;
    }
    g[m - 1] = mean_d / static_cast<double>(count_);
    return true;
  }

  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index,
                  Ipopt::Index* iRow, Ipopt::Index* jCol, Ipopt::Number* values) override {
    Ipopt::Index at = 0;
    const auto b_col = [&](int i) { return static_cast<Ipopt::Index>(m_ + 1 + i); };
    if (values == nullptr) {
      for (Index k = 0; k < count_; ++k) {
        const auto row_lo = static_cast<Ipopt::Index>(k),
                   row_hi = static_cast<Ipopt::Index>(count_ + k);
        for (int i = 0; i <= m_; ++i) iRow[at] = row_lo, jCol[at++] = i;
        for (int i = 0; i <= n_; ++i) iRow[at] = row_lo, jCol[at++] = b_col(i);
        for (int i = 0; i <= m_; ++i) iRow[at] = row_hi, jCol[at++] = i;
        for (int i = 0; i <= n_; ++i) iRow[at] = row_hi, jCol[at++] = b_col(i);
        iRow[at] = row_hi, jCol[at++] = tau_index();
      }
      for (int i = 0; i <= n_; ++i)
        iRow[at] = static_cast<Ipopt::Index>(2 * count_), jCol[at++] = b_col(i);
      return true;
    }
    const double tau = x[tau_index()];
    const double inv_count = 1.0 / static_cast<double>(count_);
    for (Index k = 0; k < count_; ++k) {
      double dk = 0.0;
      for (int i = 0; i <= n_; ++i) dk += x[m_ + 1 + i] * basis_(k, i);
      for (int i = 0; i <= m_; ++i) values[at++] = basis_(k, i) / e2_(k);
      for (int i = 0; i <= n_; ++i) values[at++] = -basis_(k, i);
      for (int i = 0; i <= m_; ++i) values[at++] = -basis_(k, i) / r2_(k);
      for (int i = 0; i <= n_; ++i) values[at++] = tau * basis_(k, i);
      values[at++] = dk;
    }
    for (int i = 0; i <= n_; ++i) values[at++] = basis_.col(i).sum() * inv_count;
    return true;
  }

  bool eval_h(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Number, Ipopt::Index,
              const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* iRow,
              Ipopt::Index* jCol, Ipopt::Number* values) override {
    // Only d^2 (tau D_k) / d tau d b_i = beta_i(u_k) is nonzero (lower triangle: row tau).
    for (int i = 0; i <= n_; ++i) {
      if (values == nullptr) {
        iRow[i] = tau_index();
        jCol[i] = static_cast<Ipopt::Index>(m_ + 1 + i);
      } else {
        double sum = 0.0;
        for (Index k = 0; k < count_; ++k) sum += lambda[count_ + k] * basis_(k, i);
        values[i] = sum;
      }
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    x_.assign(x, x + n);
  }

 private:
  static constexpr double kInfinity = 1e19;  // Ipopt's default nlp_{lower,upper}_bound_inf
  int n_, m_;
  Index count_;
  Matrix basis_;
  Vector r2_, e2_, u_;
  double start_c_ = 0.0, start_tau_ = 1.0;
  std::vector<double> x_;
};

std::string ipopt_status_name(Ipopt::ApplicationReturnStatus status) {
  switch (status) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates:
      return "Diverging_Iterates";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    default:
      return "ApplicationReturnStatus " + std::to_string(static_cast<int>(status));
  }
}

// Roots of sum_i c_i xi^i mapped to the LHP spectral factor: s = -sqrt(-xi) (the LHP root of
// P(-s^2)). Complex pairs become (wn, zeta) sections, real roots real factors p = sqrt(|xi|)
// (xi > 0, a sign change of N on the axis, cannot be factored: the real factor of the same corner
// frequency is the nearest realizable start); reals are then paired up into quadratic sections.
// Missing roots (a negligible leading coefficient) are placed at the upper frequency bound.
void spectral_factor(const Vector& coefficients, int quads, int reals, const Problem& problem,
                     std::vector<double>& out) {
  const int degree = 2 * quads + reals;
  std::vector<double> real_roots;
  std::vector<Complex> pairs;
  int effective = degree;
  const double largest = coefficients.cwiseAbs().maxCoeff();
  while (effective > 0 && std::abs(coefficients(effective)) <= 1e-13 * largest) --effective;
  if (effective > 0) {
    Eigen::PolynomialSolver<double, Eigen::Dynamic> solver;
    solver.compute(coefficients.head(effective + 1));
    const auto& roots = solver.roots();
    for (Index i = 0; i < roots.size(); ++i) {
      const Complex xi = roots(i);
      if (std::abs(xi.imag()) <= 1e-9 * std::abs(xi)) {
        real_roots.push_back(std::sqrt(std::abs(xi.real())));
      } else if (xi.imag() > 0.0) {
        pairs.push_back(-std::sqrt(-xi));
      }
    }
  }
  const double far = problem.w(problem.w.size() - 1) * kFrequencySpread;
  while (static_cast<int>(real_roots.size() + 2 * pairs.size()) < degree) real_roots.push_back(far);
  std::sort(real_roots.begin(), real_roots.end());
  for (const Complex& s : pairs) {
    out.push_back(std::log(std::abs(s)));
    out.push_back(std::log(std::max(-s.real() / std::abs(s), problem.min_damping)));
  }
  std::size_t next = 0;
  for (int i = static_cast<int>(pairs.size()); i < quads; ++i, next += 2) {
    const double p1 = std::max(real_roots[next], 1e-300),
                 p2 = std::max(real_roots[next + 1], 1e-300);
    const double wn = std::sqrt(p1) * std::sqrt(p2);
    out.push_back(std::log(wn));
    out.push_back(std::log(std::max((p1 + p2) / (2.0 * wn), problem.min_damping)));
  }
  for (int i = 0; i < reals; ++i, ++next)
    out.push_back(std::log(std::max(real_roots[next], 1e-300)));
}

struct StartResult {
  std::vector<double> theta;
  std::string status;
};

// At most max_points grid points for the start: the grid split into max_points / 2 runs of
// equal log-frequency width, from each the point with the largest envelope (where the over-bound
// binds) and the one with the smallest radius (where the excess binds, e.g. an antiresonance);
// e stays the full grid's. The polish and the certificate use every point.
Problem subsample(const Problem& problem, int max_points) {
  const Index count = problem.w.size();
  if (max_points <= 0 || count <= max_points) return problem;
  const int bins = std::max(1, max_points / 2);
  const double lo = std::log(problem.w(0)), hi = std::log(problem.w(count - 1));
  std::vector<Index> keep;
  Index k = 0;
  for (int bin = 0; bin < bins && k < count; ++bin) {
    const double edge = lo + (hi - lo) * (bin + 1.0) / bins;
    Index top = k, bottom = k;
    for (; k < count && (std::log(problem.w(k)) <= edge || bin + 1 == bins); ++k) {
      if (problem.log_e(k) > problem.log_e(top)) top = k;
      if (problem.log_r(k) < problem.log_r(bottom)) bottom = k;
    }
    if (top >= count) continue;
    keep.push_back(std::min(top, bottom));
    if (top != bottom) keep.push_back(std::max(top, bottom));
  }
  Problem sub = problem;
  const auto size = static_cast<Index>(keep.size());
  sub.w.resize(size);
  sub.log_r.resize(size);
  sub.log_e.resize(size);
  for (Index i = 0; i < size; ++i) {
    sub.w(i) = problem.w(keep[static_cast<std::size_t>(i)]);
    sub.log_r(i) = problem.log_r(keep[static_cast<std::size_t>(i)]);
    sub.log_e(i) = problem.log_e(keep[static_cast<std::size_t>(i)]);
  }
  return sub;
}

StartResult ipopt_start(const Problem& full_problem, const Layout& layout, int max_iterations,
                        int max_points, bool scaled) {
  const Problem problem = subsample(full_problem, max_points);
  const int n = layout.poles(), m = layout.zeros();
  Ipopt::SmartPtr<PowerSpectrumNlp> nlp = new PowerSpectrumNlp(problem, n, m);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetNumericValue("tol", 1e-9);
  app->Options()->SetIntegerValue("max_iter", max_iterations);
  app->Options()->SetStringValue("mu_strategy", "adaptive");
  if (scaled) app->Options()->SetStringValue("nlp_scaling_method", "user-scaling");
  StartResult start;
  Ipopt::ApplicationReturnStatus status = app->Initialize();
  if (status == Ipopt::Solve_Succeeded) status = app->OptimizeTNLP(nlp);
  start.status = ipopt_status_name(status);
  if (nlp->solution().empty() || !std::isfinite(nlp->tau())) {
    start.status += " (no iterate)";
    return start;
  }
  start.theta.push_back(0.0);
  spectral_factor(nlp->numerator(), layout.zero_quads, layout.zero_reals, problem, start.theta);
  spectral_factor(nlp->denominator(), layout.pole_quads, layout.pole_reals, problem, start.theta);
  for (double v : start.theta) {
    if (!std::isfinite(v)) {  // e.g. a NaN iterate: fall back to the neutral start
      start.theta.clear();
      start.status += " (non-finite spectral factor, neutral start used)";
      break;
    }
  }
  return start;
}

// Neutral start: sections spread log-uniformly over the band (zeta = 0.7), zeros a factor 1.5
// above the poles, so W is nearly flat and every section has a gradient.
std::vector<double> neutral_start(const Problem& problem, const Layout& layout) {
  const double lo = std::log(problem.w(0)), hi = std::log(problem.w(problem.w.size() - 1));
  std::vector<double> theta{0.0};
  const auto place = [&](int quads, int reals, double offset) {
    const int sections = quads + reals;
    for (int i = 0; i < sections; ++i) {
      const double at = lo + (hi - lo) * (i + 0.5) / sections + offset;
      theta.push_back(at);
      if (i < quads) theta.push_back(std::log(0.7));
    }
  };
  place(layout.zero_quads, layout.zero_reals, std::log(1.5));
  place(layout.pole_quads, layout.pole_reals, 0.0);
  return theta;
}

// ---------------------------------------------------------------------------------------------
// NLopt SLSQP polish on z = [theta, t]: min t s.t. ln e_k - F_k <= 0, F_k - ln r_k - t <= 0.
struct PolishData {
  const Problem* problem;
  Layout layout;
  int params;
  std::vector<double> F, J;
};

// Objective t (the last variable).
double polish_objective(unsigned dim, const double* z, double* grad, void*) {
  if (grad != nullptr) {
    for (unsigned i = 0; i < dim; ++i) grad[i] = 0.0;
    grad[dim - 1] = 1.0;
  }
  return z[dim - 1];
}

void polish_constraints(unsigned m, double* result, unsigned dim, const double* z, double* grad,
                        void* raw) {
  auto& d = *static_cast<PolishData*>(raw);
  const Index count = d.problem->w.size();
  log_magnitude(d.layout, z, d.problem->w, d.F.data(), grad != nullptr ? d.J.data() : nullptr,
                d.params);
  const double t = z[dim - 1];
  for (Index k = 0; k < count; ++k) {
    result[k] = d.problem->log_e(k) - d.F[k];
    result[count + k] = d.F[k] - d.problem->log_r(k) - t;
  }
  if (grad != nullptr) {
    for (Index k = 0; k < count; ++k) {
      double* lo = grad + k * dim;
      double* hi = grad + (count + k) * dim;
      for (int i = 0; i < d.params; ++i) {
        lo[i] = -d.J[k * d.params + i];
        hi[i] = d.J[k * d.params + i];
      }
      lo[dim - 1] = 0.0;
      hi[dim - 1] = -1.0;
    }
  }
  (void)m;
}

std::string nlopt_status_name(nlopt_result result) {
  const char* name = nlopt_result_to_string(result);
  return name != nullptr ? std::string(name) : "nlopt_result " + std::to_string(result);
}

std::string polish(const Problem& problem, const Layout& layout, int max_evaluations,
                   std::vector<double>& theta) {
  const int params = layout.size();
  const unsigned dim = static_cast<unsigned>(params + 1);
  const Index count = problem.w.size();
  PolishData data{&problem, layout, params, std::vector<double>(static_cast<std::size_t>(count)),
                  std::vector<double>(static_cast<std::size_t>(count * params))};
  std::vector<double> lower, upper;
  parameter_bounds(layout, problem, lower, upper);
  lower.push_back(-HUGE_VAL);
  upper.push_back(HUGE_VAL);
  std::vector<double> z = theta;
  z.push_back(normalize_gain(layout, problem, z));  // feasible start, t = max excess

  nlopt_opt opt = nlopt_create(NLOPT_LD_SLSQP, dim);
  if (opt == nullptr) return "nlopt_create failed";
  nlopt_set_lower_bounds(opt, lower.data());
  nlopt_set_upper_bounds(opt, upper.data());
  nlopt_set_min_objective(opt, polish_objective, nullptr);
  const std::vector<double> tolerances(static_cast<std::size_t>(2 * count), 1e-10);
  nlopt_add_inequality_mconstraint(opt, static_cast<unsigned>(2 * count), polish_constraints, &data,
                                   tolerances.data());
  // No ftol: SLSQP's minimax steps can leave t unchanged for a few iterations while the active
  // set changes, and an ftol stop there left the start untouched.
  nlopt_set_xtol_rel(opt, 1e-8);
  nlopt_set_maxeval(opt, max_evaluations);
  double value = 0.0;
  const nlopt_result result = nlopt_optimize(opt, z.data(), &value);
  nlopt_destroy(opt);
  // Whatever the return code, z is the last iterate: keep it if finite (the caller re-normalizes
  // the gain and compares it with the start).
  bool finite = true;
  for (double v : z) finite = finite && std::isfinite(v);
  if (finite) theta.assign(z.begin(), z.begin() + params);
  return nlopt_status_name(result);
}

// ---------------------------------------------------------------------------------------------
// Physical weight from normalized theta: roots times w0, gain r_ref g w0^(n - m).
detail::PowerSpectrum physical_spectrum(const Problem& problem, const Layout& layout,
                                        const std::vector<double>& theta) {
  detail::PowerSpectrum s;
  const double w0 = std::exp(problem.log_w0);
  s.log_gain2 =
      2.0 * (problem.log_r_ref + theta[0] + (layout.poles() - layout.zeros()) * problem.log_w0);
  int at = 1;
  const auto quads = [&](int count, std::vector<detail::PowerFactor>& out) {
    for (int i = 0; i < count; ++i, at += 2) {
      const double wn = w0 * std::exp(theta[at]), zeta = std::exp(theta[at + 1]);
      out.push_back({true, wn * wn, 4.0 * zeta * zeta * wn * wn});
    }
  };
  const auto reals = [&](int count, std::vector<detail::PowerFactor>& out) {
    for (int i = 0; i < count; ++i, ++at) {
      const double p = w0 * std::exp(theta[at]);
      out.push_back({false, p * p, 0.0});
    }
  };
  quads(layout.zero_quads, s.num);
  reals(layout.zero_reals, s.num);
  quads(layout.pole_quads, s.den);
  reals(layout.pole_reals, s.den);
  return s;
}

struct Section {
  bool quadratic;
  double wn, zeta;  // real: wn = p
};

std::vector<Section> sections(const Problem& problem, const std::vector<double>& theta, int& at,
                              int quads, int reals) {
  const double w0 = std::exp(problem.log_w0);
  std::vector<Section> out;
  for (int i = 0; i < quads; ++i, at += 2)
    out.push_back({true, w0 * std::exp(theta[at]), std::exp(theta[at + 1])});
  for (int i = 0; i < reals; ++i, ++at) out.push_back({false, w0 * std::exp(theta[at]), 0.0});
  return out;
}

void append_roots(const std::vector<Section>& list, std::vector<Complex>& out) {
  for (const Section& s : list) {
    if (!s.quadratic) {
      out.emplace_back(-s.wn, 0.0);
    } else if (s.zeta < 1.0) {
      const double im = s.wn * std::sqrt(1.0 - s.zeta * s.zeta);
      out.emplace_back(-s.zeta * s.wn, im);
      out.emplace_back(-s.zeta * s.wn, -im);
    } else {
      // Two real roots -wn (zeta -+ sqrt(zeta^2 - 1)); the small one as wn / (zeta + sqrt(.)).
      const double root = std::sqrt(s.zeta * s.zeta - 1.0);
      out.emplace_back(-s.wn / (s.zeta + root), 0.0);
      out.emplace_back(-s.wn * (s.zeta + root), 0.0);
    }
  }
}

// One stage num(s)/den(s), den monic of degree 1 or 2, deg num <= deg den; the quadratic stage in
// the scaled companion form z1 = wn x1 (A = [0 wn; -wn -2 zeta wn]) so that A is balanced.
lti::StateSpace realize_stage(const Section& pole, const std::vector<double>& num) {
  if (!pole.quadratic) {
    const double p = pole.wn;
    const double b1 = num.size() > 1 ? num[1] : 0.0, b0 = num[0];
    return lti::StateSpace(Matrix::Constant(1, 1, -p), Matrix::Ones(1, 1),
                           Matrix::Constant(1, 1, b0 - b1 * p), Matrix::Constant(1, 1, b1));
  }
  const double wn = pole.wn, a1 = 2.0 * pole.zeta * wn, a0 = wn * wn;
  const double b2 = num.size() > 2 ? num[2] : 0.0, b1 = num.size() > 1 ? num[1] : 0.0, b0 = num[0];
  const double r0 = b0 - b2 * a0, r1 = b1 - b2 * a1;
  Matrix A(2, 2), B(2, 1), C(1, 2);
  A << 0.0, wn, -wn, -a1;
  B << 0.0, 1.0;
  C << r0 / wn, r1;
  return lti::StateSpace(A, B, C, Matrix::Constant(1, 1, b2));
}

lti::StateSpace realize(const Problem& problem, const Layout& layout,
                        const std::vector<double>& theta, ComplexVector& poles,
                        ComplexVector& zeros) {
  int at = 1;
  std::vector<Section> zero_list =
      sections(problem, theta, at, layout.zero_quads, layout.zero_reals);
  std::vector<Section> pole_list =
      sections(problem, theta, at, layout.pole_quads, layout.pole_reals);
  std::vector<Complex> p, z;
  append_roots(pole_list, p);
  append_roots(zero_list, z);
  poles = Eigen::Map<ComplexVector>(p.data(), static_cast<Index>(p.size()));
  zeros = Eigen::Map<ComplexVector>(z.data(), static_cast<Index>(z.size()));
  const double gain =
      std::exp(problem.log_r_ref + theta[0] + (layout.poles() - layout.zeros()) * problem.log_w0);
  if (pole_list.empty()) return lti::StateSpace::gain(Matrix::Constant(1, 1, gain));
  // Zero sections to pole stages: quadratic zeros to quadratic stages first, then the real zero
  // to the first stage with room (there are never more zero quads than pole quads).
  std::vector<std::vector<double>> nums(pole_list.size(), std::vector<double>{1.0});
  std::vector<int> room(pole_list.size());
  for (std::size_t i = 0; i < pole_list.size(); ++i) room[i] = pole_list[i].quadratic ? 2 : 1;
  const auto assign = [&](const Section& zs) {
    const int degree = zs.quadratic ? 2 : 1;
    for (std::size_t i = 0; i < pole_list.size(); ++i) {
      if (room[i] < degree) continue;
      std::vector<double> factor =
          zs.quadratic ? std::vector<double>{zs.wn * zs.wn, 2.0 * zs.zeta * zs.wn, 1.0}
                       : std::vector<double>{zs.wn, 1.0};
      std::vector<double> product(nums[i].size() + factor.size() - 1, 0.0);
      for (std::size_t a = 0; a < nums[i].size(); ++a)
        for (std::size_t b = 0; b < factor.size(); ++b) product[a + b] += nums[i][a] * factor[b];
      nums[i] = product;
      room[i] -= degree;
      return;
    }
  };
  for (const Section& zs : zero_list) assign(zs);
  lti::StateSpace system = realize_stage(pole_list[0], nums[0]);
  for (std::size_t i = 1; i < pole_list.size(); ++i)
    system = lti::series(system, realize_stage(pole_list[i], nums[i]));
  return lti::StateSpace(system.A(), system.B(), gain * system.C(), gain * system.D());
}

// theta of order n + 1 with the same W as theta of order n: one pole and one zero added at the
// same frequency (the band centre, w_hat = 1), merged with an existing real section into a
// quadratic one (zeta >= 1) when the count becomes even. Warm start for the next order, so that
// the polished excess does not grow with the order.
std::vector<double> extend_by_one(const std::vector<double>& theta, const Layout& from,
                                  const Layout& to) {
  std::vector<double> out{theta[0]};
  int at = 1;
  const auto extend = [&](int quads, int reals, int new_quads) {
    for (int i = 0; i < 2 * quads; ++i) out.push_back(theta[at++]);
    if (reals == 1 && new_quads > quads) {  // (s + p)(s + 1) as wn = sqrt(p), zeta = (p+1)/(2 wn)
      const double p = std::exp(theta[at++]);
      const double wn = std::sqrt(p);
      out.push_back(std::log(wn));
      out.push_back(std::log((p + 1.0) / (2.0 * wn)));
    } else {
      for (int i = 0; i < reals; ++i) out.push_back(theta[at++]);
      out.push_back(0.0);  // new real section at w_hat = 1
    }
  };
  extend(from.zero_quads, from.zero_reals, to.zero_quads);
  extend(from.pole_quads, from.pole_reals, to.pole_quads);
  return out;
}

// ---------------------------------------------------------------------------------------------
struct OrderFit {
  Layout layout;
  std::vector<double> theta;
  WeightCertificate certificate;
  W1OrderRow row;
  double gain_raise_db = 0.0;
};

OrderFit fit_order(const Problem& problem, const Vector& w, const Vector& radius, int order,
                   const W1FitOptions& options, const OrderFit* previous) {
  const auto start_time = std::chrono::steady_clock::now();
  OrderFit fit;
  fit.layout = make_layout(order, order - options.relative_degree);
  fit.row.order = order;
  fit.row.start_status = "not run";
  fit.row.polish_status = "not run";
  std::vector<double> theta;
  if (order == 0) {
    theta = {0.0};
    fit.row.start_status = "closed form (constant weight)";
  } else {
    if (options.optimizer != W1Optimizer::kNlopt) {
      StartResult start = ipopt_start(problem, fit.layout, options.max_start_iterations,
                                      options.max_start_points, options.scaled_start);
      fit.row.start_status = start.status;
      theta = std::move(start.theta);
    }
    const bool have_start = !theta.empty();
    if (!have_start) theta = neutral_start(problem, fit.layout);
    clamp_to_bounds(fit.layout, problem, theta);
    double best_excess = normalize_gain(fit.layout, problem, theta);
    if (options.optimizer != W1Optimizer::kIpopt) {
      // Polish the start; with kBoth also the neutral start (NLopt costs milliseconds, and the
      // two local minima differ on resonant radii). Keep the smallest max excess.
      std::vector<std::vector<double>> starts{theta};
      if (have_start) {
        // Exactly the kNlopt start (clamped, gain normalized): SLSQP is sensitive enough to its
        // starting point that an un-normalized copy polished to a different (worse) minimum.
        std::vector<double> neutral = neutral_start(problem, fit.layout);
        clamp_to_bounds(fit.layout, problem, neutral);
        normalize_gain(fit.layout, problem, neutral);
        starts.push_back(std::move(neutral));
      }
      if (previous != nullptr && previous->layout.poles() + 1 == order &&
          previous->layout.zeros() + 1 == fit.layout.zeros()) {
        std::vector<double> warm = extend_by_one(previous->theta, previous->layout, fit.layout);
        warm[0] -= previous->gain_raise_db / kDbPerNeper;  // polish from the un-raised weight
        starts.push_back(std::move(warm));
      }
      bool improved = false;
      std::string statuses;
      for (std::vector<double>& polished : starts) {
        clamp_to_bounds(fit.layout, problem, polished);
        const std::string status =
            polish(problem, fit.layout, options.max_polish_evaluations, polished);
        const std::size_t index = static_cast<std::size_t>(&polished - starts.data());
        static constexpr const char* kNames[] = {"", "; neutral start: ", "; previous order: "};
        statuses += (have_start || index == 0 ? kNames[index] : kNames[index + 1]) + status;
        clamp_to_bounds(fit.layout, problem, polished);
        const double excess = normalize_gain(fit.layout, problem, polished);
        if (std::isfinite(excess) && excess <= best_excess) {
          theta = polished;
          best_excess = excess;
          improved = true;
        }
      }
      fit.row.polish_status = statuses + (improved ? "" : " (start kept: no improvement)");
    }
  }
  normalize_gain(fit.layout, problem, theta);

  // Certificate; on failure raise the gain by the missing margin (plus a growing safety).
  detail::PowerSpectrum spectrum = physical_spectrum(problem, fit.layout, theta);
  fit.certificate = detail::certify_power_spectrum(spectrum, w, radius);
  for (int attempt = 0; attempt < 8 && !fit.certificate.certified; ++attempt) {
    const double raise_db =
        std::max(0.0, -fit.certificate.min_margin_db) + kSafetyDb * std::pow(4.0, attempt);
    theta[0] += raise_db / kDbPerNeper;
    spectrum.log_gain2 += raise_db / kDbPerNeper2;
    fit.gain_raise_db += raise_db;
    fit.certificate = detail::certify_power_spectrum(spectrum, w, radius);
  }
  fit.theta = std::move(theta);
  fit.row.min_margin_db = fit.certificate.min_margin_db;
  fit.row.max_excess_db = fit.certificate.max_excess_db;
  fit.row.max_envelope_excess_db = fit.certificate.max_envelope_excess_db;
  fit.row.area_db_decade = fit.certificate.area_db_decade;
  fit.row.certified = fit.certificate.certified;
  fit.row.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return fit;
}

void validate_options(const W1FitOptions& o) {
  const auto fail = [](const std::string& what) { throw InvalidInput("options." + what); };
  if (o.max_order < 0 || o.max_order > 20)
    fail("max_order: expected 0..20, got " + std::to_string(o.max_order));
  if (o.order < -1 || o.order > o.max_order)
    fail("order: expected -1 (automatic) or 0..max_order = " + std::to_string(o.max_order) +
         ", got " + std::to_string(o.order));
  if (o.relative_degree < 0 || o.relative_degree > o.max_order)
    fail("relative_degree: expected 0..max_order = " + std::to_string(o.max_order) + ", got " +
         std::to_string(o.relative_degree));
  if (o.order >= 0 && o.relative_degree > o.order)
    fail("relative_degree: expected <= order = " + std::to_string(o.order) + ", got " +
         std::to_string(o.relative_degree));
  if (!(o.target_excess_db > 0.0) || !std::isfinite(o.target_excess_db))
    fail("target_excess_db: expected a finite value > 0, got " +
         std::to_string(o.target_excess_db));
  if (o.max_polish_evaluations < 1)
    fail("max_polish_evaluations: expected >= 1, got " + std::to_string(o.max_polish_evaluations));
  if (o.max_start_points < 0 || o.max_start_points == 1)
    fail("max_start_points: expected 0 (all) or >= 2, got " + std::to_string(o.max_start_points));
  if (o.max_start_iterations < 1)
    fail("max_start_iterations: expected >= 1, got " + std::to_string(o.max_start_iterations));
  if (!(o.min_damping > 0.0 && o.min_damping < 1.0))
    fail("min_damping: expected a value in (0, 1), got " + std::to_string(o.min_damping));
}

}  // namespace

std::string_view to_string(W1Optimizer optimizer) {
  switch (optimizer) {
    case W1Optimizer::kIpopt:
      return "ipopt";
    case W1Optimizer::kNlopt:
      return "nlopt";
    case W1Optimizer::kBoth:
      return "both";
  }
  return "unknown";
}

std::string_view to_string(W1FitStatus status) {
  switch (status) {
    case W1FitStatus::kSuccess:
      return "success";
    case W1FitStatus::kTargetNotReached:
      return "target_not_reached";
    case W1FitStatus::kCertificateFailed:
      return "certificate_failed";
  }
  return "unknown";
}

W1FitResult fit_uncertainty_weight(const Vector& w, const Vector& radius,
                                   const W1FitOptions& options) {
  detail::validate_grid(w, radius);
  validate_options(options);
  const auto start_time = std::chrono::steady_clock::now();

  Problem problem;
  const Index count = w.size();
  problem.log_w0 = 0.5 * (std::log(w(0)) + std::log(w(count - 1)));
  problem.log_r_ref = radius.array().log().mean();
  problem.min_damping = options.min_damping;
  problem.w = (w.array().log() - problem.log_w0).exp();
  problem.log_r = radius.array().log() - problem.log_r_ref;
  problem.log_e.resize(count);
  for (Index k = 0; k < count; ++k) {
    double e = problem.log_r(k);
    if (!options.envelope_constraints) {
      problem.log_e(k) = e;
      continue;
    }
    if (k > 0) e = std::max(e, problem.log_r(k - 1));
    if (k + 1 < count) e = std::max(e, problem.log_r(k + 1));
    problem.log_e(k) = e;
  }

  std::vector<OrderFit> fits;
  fits.reserve(static_cast<std::size_t>(options.max_order) + 1);  // fit_order keeps &fits.back()
  int chosen = -1;
  if (options.order >= 0) {
    fits.push_back(fit_order(problem, w, radius, options.order, options, nullptr));
    chosen = 0;
  } else {
    for (int order = options.relative_degree; order <= options.max_order; ++order) {
      fits.push_back(
          fit_order(problem, w, radius, order, options, fits.empty() ? nullptr : &fits.back()));
      const OrderFit& f = fits.back();
      if (f.certificate.certified && f.certificate.max_excess_db <= options.target_excess_db) {
        chosen = static_cast<int>(fits.size()) - 1;
        break;
      }
    }
  }
  W1FitResult result;
  result.optimizer = options.optimizer;
  bool target_met = chosen >= 0;
  if (chosen < 0) {  // smallest certified max excess
    for (std::size_t i = 0; i < fits.size(); ++i) {
      if (!fits[i].certificate.certified) continue;
      if (chosen < 0 || fits[i].certificate.max_excess_db <
                            fits[static_cast<std::size_t>(chosen)].certificate.max_excess_db)
        chosen = static_cast<int>(i);
    }
  }
  for (const OrderFit& f : fits) result.orders.push_back(f.row);
  if (chosen < 0) chosen = 0;
  const OrderFit& best = fits[static_cast<std::size_t>(chosen)];
  result.weight = realize(problem, best.layout, best.theta, result.poles, result.zeros);
  result.order = best.row.order;
  result.min_margin_db = best.certificate.min_margin_db;
  result.max_excess_db = best.certificate.max_excess_db;
  result.max_excess_frequency = best.certificate.max_excess_frequency;
  result.excess_lower_bound_db = best.certificate.excess_lower_bound_db;
  result.max_envelope_excess_db = best.certificate.max_envelope_excess_db;
  result.mean_excess_db = best.certificate.mean_excess_db;
  result.area_db_decade = best.certificate.area_db_decade;
  result.certified = best.certificate.certified;
  result.tightest_frequency = best.certificate.tightest_frequency;
  result.gain_raise_db = best.gain_raise_db;
  std::ostringstream os;
  if (!result.certified) {
    result.status = W1FitStatus::kCertificateFailed;
    os << "no certified weight: " << best.certificate.message;
  } else if (options.order < 0 && !target_met) {
    result.status = W1FitStatus::kTargetNotReached;
    os << "no order up to " << options.max_order
       << " reaches max excess <= " << options.target_excess_db << " dB; best order "
       << result.order << " has " << result.max_excess_db << " dB";
    if (result.excess_lower_bound_db > options.target_excess_db)
      os << " (no weight of any order can: the radius jumps by " << result.excess_lower_bound_db
         << " dB between neighbouring grid points)";
    os << "; " << best.certificate.message;
  } else {
    result.status = W1FitStatus::kSuccess;
    os << "order " << result.order << ", max excess " << result.max_excess_db << " dB; "
       << best.certificate.message;
  }
  if (best.gain_raise_db > 0.0) os << "; gain raised by " << best.gain_raise_db << " dB to certify";
  result.message = os.str();
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return result;
}

nlohmann::json to_json(const W1FitResult& result) {
  nlohmann::json orders = nlohmann::json::array();
  for (const W1OrderRow& row : result.orders) {
    orders.push_back({{"order", row.order},
                      {"min_margin_db", row.min_margin_db},
                      {"max_excess_db", row.max_excess_db},
                      {"max_envelope_excess_db", row.max_envelope_excess_db},
                      {"area_db_decade", row.area_db_decade},
                      {"seconds", row.seconds},
                      {"certified", row.certified},
                      {"start_status", row.start_status},
                      {"polish_status", row.polish_status}});
  }
  return {{"order", result.order},
          {"min_margin_db", result.min_margin_db},
          {"max_excess_db", result.max_excess_db},
          {"max_excess_frequency", result.max_excess_frequency},
          {"excess_lower_bound_db", result.excess_lower_bound_db},
          {"max_envelope_excess_db", result.max_envelope_excess_db},
          {"mean_excess_db", result.mean_excess_db},
          {"area_db_decade", result.area_db_decade},
          {"certified", result.certified},
          {"tightest_frequency", result.tightest_frequency},
          {"optimizer", std::string(to_string(result.optimizer))},
          {"seconds", result.seconds},
          {"status", std::string(to_string(result.status))},
          {"message", result.message},
          {"gain_raise_db", result.gain_raise_db},
          {"orders", orders}};
}

}  // namespace kestrel::weights
