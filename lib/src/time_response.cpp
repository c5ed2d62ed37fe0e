#include "kestrel/lti/time_response.hpp"

#include <cmath>
#include <sstream>

#include "kestrel/lti/discretization.hpp"

namespace kestrel::lti {

namespace {

// Checks the grid rules of lsim and returns its spacing (Ts for a discrete
// system, 0 for a single continuous sample).
double require_uniform_grid(const StateSpace& sys, const Vector& t, std::string_view what) {
  const Index nt = t.size();
  if (nt < 1) throw_invalid(what, "expected at least 1 time sample, got 0");
  for (Index k = 0; k < nt; ++k) {
    if (std::isfinite(t(k))) continue;
    std::ostringstream os;
    os << "entry " << k << " is not finite (NaN or Inf)";
    throw_invalid(what, os.str());
  }
  for (Index k = 0; k + 1 < nt; ++k) {
    if (t(k + 1) > t(k)) continue;
    std::ostringstream os;
    os << "expected strictly increasing times, got t[" << k << "] = " << t(k) << " >= t[" << k + 1
       << "] = " << t(k + 1);
    throw_invalid(what, os.str());
  }
  if (nt == 1) return sys.sample_time();
  if (!std::isfinite(t(nt - 1) - t(0))) {
    std::ostringstream os;
    os << "expected a span t[end] - t[0] that fits in a double, got " << t(0) << " .. "
       << t(nt - 1);
    throw_invalid(what, os.str());
  }
  const double dt = (t(nt - 1) - t(0)) / static_cast<double>(nt - 1);
  for (Index k = 0; k + 1 < nt; ++k) {
    const double spacing = t(k + 1) - t(k);
    if (std::abs(spacing - dt) <= kTimeGridTolerance * dt) continue;
    std::ostringstream os;
    os << "expected a uniform grid (relative tolerance " << kTimeGridTolerance << "), got spacing "
       << spacing << " at k = " << k << " vs mean spacing " << dt;
    throw_invalid(what, os.str());
  }
  if (sys.is_discrete() && std::abs(dt - sys.sample_time()) > kTimeGridTolerance * dt) {
    std::ostringstream os;
    os << "expected spacing equal to the sample time " << sys.sample_time() << ", got " << dt;
    throw_invalid(what, os.str());
  }
  return dt;
}

// x[k+1] = Phi x[k] + Gamma u[k] over one grid step.
struct OneStepMap {
  Matrix Phi;    // n x n
  Matrix Gamma;  // n x m
};

OneStepMap one_step_map(const StateSpace& sys, double dt, std::string_view what) {
  if (sys.is_discrete()) return {sys.A(), sys.B()};
  const Index n = sys.num_states(), m = sys.num_inputs();
  if (n == 0 || dt == 0.0) return {Matrix::Identity(n, n), Matrix::Zero(n, m)};
  // exp([A B; 0 0] dt) = [Phi Gamma; 0 I] (Van Loan 1978), stiff-safe.
  HoldIntegrals hold = hold_integrals(sys.A(), sys.B(), dt, false, what);
  return {std::move(hold.Phi), std::move(hold.Gamma0)};
}

// Throws unless every sample of y and x is finite: an unstable model (or a huge input) can
// overflow a double, and such a response must not be returned as if it were one.
void require_finite_response(const Vector& t, const Matrix& y, const Matrix& x,
                             std::string_view what) {
  for (Index k = 0; k < t.size(); ++k) {
    if (y.row(k).allFinite() && x.row(k).allFinite()) continue;
    std::ostringstream os;
    os << "the response overflows a double at sample " << k << " (t = " << t(k)
       << "): the state grows beyond 1.8e308 (unstable model, or input too large)";
    throw_invalid(what, os.str());
  }
}

// Simulates all input channels at once: column j of X[k] is the state driven
// by the input u[k] = U[k] e_j, where U[k] = I when input_on(k) and 0 otherwise:
//   Y[k] = C X[k] + D U[k],  X[k+1] = Phi X[k] + Gamma U[k],
// then splits the columns into one TimeResponse per channel.
template <typename InputOn>
std::vector<TimeResponse> channel_responses(const StateSpace& sys, const Vector& t,
                                            const OneStepMap& map, Matrix X, InputOn input_on,
                                            std::string_view what) {
  const Index nt = t.size(), n = sys.num_states(), m = sys.num_inputs();
  const Index p = sys.num_outputs();
  std::vector<TimeResponse> responses(static_cast<std::size_t>(m));
  for (auto& r : responses) r = {t, Matrix(nt, p), Matrix(nt, n)};
  for (Index k = 0; k < nt; ++k) {
    const bool on = input_on(k);
    Matrix Y = sys.C() * X;
    if (on) Y += sys.D();
    for (Index j = 0; j < m; ++j) {
      auto& r = responses[static_cast<std::size_t>(j)];
      r.y.row(k) = Y.col(j).transpose();
      r.x.row(k) = X.col(j).transpose();
    }
    if (k + 1 == nt) break;
    X = map.Phi * X;
    if (on) X += map.Gamma;
  }
  for (const auto& r : responses) require_finite_response(t, r.y, r.x, what);
  return responses;
}

void require_starts_at_zero(const Vector& t, std::string_view what) {
  if (t(0) == 0.0) return;
  std::ostringstream os;
  os << "expected the grid to start at t = 0, got t[0] = " << t(0);
  throw_invalid(what, os.str());
}

}  // namespace

TimeResponse lsim(const StateSpace& sys, const Matrix& u, const Vector& t, const Vector& x0) {
  const double dt = require_uniform_grid(sys, t, "lsim: t");
  const Index nt = t.size(), n = sys.num_states(), m = sys.num_inputs();
  require_shape(u, nt, m, "lsim: u");
  require_finite(u, "lsim: u");
  Vector x = Vector::Zero(n);
  if (x0.size() != 0) {
    require_shape(Matrix(x0), n, 1, "lsim: x0");
    require_finite(Matrix(x0), "lsim: x0");
    x = x0;
  }
  const OneStepMap map = one_step_map(sys, dt, "lsim: t");
  // Column k of X holds x[k] (contiguous in column-major storage).
  const Matrix U = u.transpose();
  Matrix X(n, nt);
  if (n > 0) {
    X.col(0) = x;
    for (Index k = 0; k + 1 < nt; ++k) {
      X.col(k + 1).noalias() = map.Phi * X.col(k);
      X.col(k + 1).noalias() += map.Gamma * U.col(k);
    }
  }
  // Y = C X + D U for all samples at once.
  Matrix Y = sys.C() * X;
  Y.noalias() += sys.D() * U;
  TimeResponse response{t, Y.transpose(), X.transpose()};
  require_finite_response(t, response.y, response.x, "lsim");
  return response;
}

std::vector<TimeResponse> step(const StateSpace& sys, const Vector& t) {
  const double dt = require_uniform_grid(sys, t, "step: t");
  require_starts_at_zero(t, "step: t");
  return channel_responses(
      sys, t, one_step_map(sys, dt, "step: t"), Matrix::Zero(sys.num_states(), sys.num_inputs()),
      [](Index) { return true; }, "step");
}

std::vector<TimeResponse> impulse(const StateSpace& sys, const Vector& t) {
  const double dt = require_uniform_grid(sys, t, "impulse: t");
  require_starts_at_zero(t, "impulse: t");
  const OneStepMap map = one_step_map(sys, dt, "impulse: t");
  if (sys.is_discrete()) {
    // Unit pulse u[0] = e_j: y[0] = D, x[1] = B, then x[k+1] = A x[k].
    return channel_responses(
        sys, t, map, Matrix::Zero(sys.num_states(), sys.num_inputs()),
        [](Index k) { return k == 0; }, "impulse");
  }
  // The Dirac impulse moves the state to x(0+) = B at once; afterwards x = e^{At} B
  // with no input. The D delta(t) term is omitted (it has no samples).
  return channel_responses(
      sys, t, map, sys.B(), [](Index) { return false; }, "impulse");
}

}  // namespace kestrel::lti
