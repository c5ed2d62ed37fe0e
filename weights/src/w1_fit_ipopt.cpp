// W1 fit, convex start (Ipopt): log-Chebyshev fit of the power spectrum |W|^2 = N(xi)/D(xi),
// then spectral factorization (w1_fit_spectral_factor.cpp) to theta.
#include <algorithm>
#include <cmath>
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpTNLP.hpp>
#include <string>
#include <vector>

#include "w1_fit_backends.hpp"

namespace kestrel::weights::w1 {
namespace {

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

}  // namespace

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

}  // namespace kestrel::weights::w1
