// Reference for kestrel_w1_fit_benchmark: the uncertified, grid-only least-squares fit of a
// weight of the same order, written independently of weights/ (its own parameterization and
// evaluation, Eigen's Levenberg-Marquardt with forward differences instead of NLopt/Ipopt):
//   min_theta sum_k (ln |W(j w_k)| - ln r_k)^2,
//   W(s) = g prod_zero-sections / prod_pole-sections, sections s^2 + 2 zeta wn s + wn^2 (pairs)
//   or s + p (one real section when the count is odd), wn, zeta, p = exp(parameters), so W is
//   stable and minimum phase by construction;
// then the gain raised until |W(j w_k)| >= r_k at every grid point, which is all a grid-only fit
// can promise (MATLAB fitmagfrd + a gain margin): nothing is proven between the points.
// Two starts (sections spread log-uniformly over the band, zeros 1.5x above or below the
// poles, zeta 0.5); the smaller least-squares cost is kept.
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>
#include <vector>

#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/transfer_function.hpp"

namespace kestrel::benchmark_reference {

struct LeastSquaresFit {
  lti::StateSpace weight = lti::StateSpace::gain(Matrix::Ones(1, 1));
  double max_excess_db = 0.0;   // over r at the grid points (after the gain raise)
  double mean_excess_db = 0.0;  // over r at the grid points
  double rms_log_error_db = 0.0;  // of the least-squares fit before the gain raise
  int lm_status = 0;            // Eigen::LevenbergMarquardtSpace::Status of the kept start
};

namespace detail {

// x = [ln g, zero sections..., pole sections...], each pair (ln wn, ln zeta), each real (ln p);
// frequencies normalized by w0.
struct Shape {
  int zero_pairs = 0, zero_real = 0, pole_pairs = 0, pole_real = 0;
  int size() const { return 1 + 2 * zero_pairs + zero_real + 2 * pole_pairs + pole_real; }
};

inline double log_abs_w(const Shape& shape, const Eigen::VectorXd& x, double w) {
  double value = x(0);
  int at = 1;
  const auto pair = [&](double sign) {
    const double wn = std::exp(x(at)), zeta = std::exp(x(at + 1));
    value += sign * 0.5 * std::log(std::norm(std::complex<double>(wn * wn - w * w, 2 * zeta * wn * w)));
    at += 2;
  };
  const auto real = [&](double sign) {
    const double p = std::exp(x(at));
    value += sign * 0.5 * std::log(p * p + w * w);
    at += 1;
  };
  for (int i = 0; i < shape.zero_pairs; ++i) pair(1.0);
  for (int i = 0; i < shape.zero_real; ++i) real(1.0);
  for (int i = 0; i < shape.pole_pairs; ++i) pair(-1.0);
  for (int i = 0; i < shape.pole_real; ++i) real(-1.0);
  return value;
}

struct Residual {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  Shape shape;
  Eigen::VectorXd w, log_r;
  int inputs() const { return shape.size(); }
  int values() const { return static_cast<int>(w.size()); }
  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    for (Index k = 0; k < w.size(); ++k) f(k) = log_abs_w(shape, x, w(k)) - log_r(k);
    return 0;
  }
};

}  // namespace detail

// w: rad/s, strictly increasing; r > 0; poles >= zeros.
inline LeastSquaresFit least_squares_fit(const Vector& w, const Vector& r, int poles, int zeros) {
  const double log_w0 = 0.5 * (std::log(w(0)) + std::log(w(w.size() - 1)));
  const double w0 = std::exp(log_w0);
  detail::Residual residual;
  residual.shape = {zeros / 2, zeros % 2, poles / 2, poles % 2};
  residual.w = w / w0;
  residual.log_r = r.array().log();
  const double lo = std::log(residual.w(0)), hi = std::log(residual.w(w.size() - 1));
  Eigen::VectorXd best;
  double best_cost = HUGE_VAL;
  int best_status = 0;
  for (const double zero_offset : {std::log(1.5), -std::log(1.5)}) {
    Eigen::VectorXd x(residual.shape.size());
    x(0) = residual.log_r.mean();
    int at = 1;
    const auto place = [&](int pairs, int reals, double offset) {
      const int sections = pairs + reals;
      for (int i = 0; i < sections; ++i) {
        x(at++) = lo + (hi - lo) * (i + 0.5) / sections + offset;
        if (i < pairs) x(at++) = std::log(0.5);
      }
    };
    place(residual.shape.zero_pairs, residual.shape.zero_real, zero_offset);
    place(residual.shape.pole_pairs, residual.shape.pole_real, 0.0);
    Eigen::NumericalDiff<detail::Residual> numerical(residual);
    Eigen::LevenbergMarquardt<Eigen::NumericalDiff<detail::Residual>> lm(numerical);
    lm.parameters.maxfev = 400 * (residual.shape.size() + 1);
    const int status = lm.minimize(x);
    Eigen::VectorXd f(w.size());
    residual(x, f);
    const double cost = f.squaredNorm();
    if (std::isfinite(cost) && cost < best_cost) {
      best_cost = cost;
      best = x;
      best_status = status;
    }
  }
  LeastSquaresFit fit;
  fit.lm_status = best_status;
  Eigen::VectorXd f(w.size());
  residual(best, f);
  fit.rms_log_error_db = 20.0 / std::log(10.0) * std::sqrt(f.squaredNorm() / f.size());
  best(0) -= f.minCoeff();  // the gain raise: |W(j w_k)| >= r_k at every grid point
  residual(best, f);
  const double db = 20.0 / std::log(10.0);
  fit.max_excess_db = db * f.maxCoeff();
  fit.mean_excess_db = db * f.mean();
  // State space in physical units: sections in w, gain g w0^(poles - zeros).
  lti::StateSpace W = lti::StateSpace::gain(
      Matrix::Constant(1, 1, std::exp(best(0) + (poles - zeros) * log_w0)));
  int at = 1;
  std::vector<Vector> num, den;
  const auto collect = [&](int pairs, int reals, std::vector<Vector>& out) {
    for (int i = 0; i < pairs; ++i, at += 2) {
      const double wn = w0 * std::exp(best(at)), zeta = std::exp(best(at + 1));
      out.push_back((Vector(3) << 1.0, 2.0 * zeta * wn, wn * wn).finished());
    }
    for (int i = 0; i < reals; ++i, ++at)
      out.push_back((Vector(2) << 1.0, w0 * std::exp(best(at))).finished());
  };
  collect(residual.shape.zero_pairs, residual.shape.zero_real, num);
  collect(residual.shape.pole_pairs, residual.shape.pole_real, den);
  for (std::size_t i = 0; i < den.size(); ++i) {
    // Section i of the zeros over section i of the poles: proper, since the zeros' pairs come
    // first and there are never more of them than the poles' pairs.
    const Vector n = i < num.size() ? num[i] : Vector::Ones(1);
    W = lti::series(W, lti::transfer_function(n, den[i]));
  }
  fit.weight = W;
  return fit;
}

}  // namespace kestrel::benchmark_reference
