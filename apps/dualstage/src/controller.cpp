#include "kestrel/dualstage/controller.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/discretization.hpp"

namespace kestrel::dualstage {

namespace {

Matrix error_D() {
  Matrix D = Matrix::Zero(4, 2);
  D(1, 0) = 1.0;
  D(3, 0) = 1.0;
  D(3, 1) = 1.0;
  return D;
}

// Ce x = [e; ec].
Matrix error_Ce() {
  Matrix Ce = Matrix::Zero(2, 4);
  Ce(0, 2) = 1.0;
  Ce(1, 0) = 1.0;
  return Ce;
}

void require_weight(const lti::StateSpace& W, const char* name) {
  if (W.num_inputs() != 2 || W.num_outputs() != 2)
    throw_invalid(name, "expected 2 inputs and 2 outputs, got " + std::to_string(W.num_inputs()) +
                            " and " + std::to_string(W.num_outputs()));
  if (W.is_discrete()) throw_invalid(name, "expected a continuous-time weight");
}

double max_abs(const ComplexVector& values) {
  double m = 0.0;
  for (Index i = 0; i < values.size(); ++i) m = std::max(m, std::abs(values(i)));
  return m;
}

}  // namespace

const char* to_string(Compensation compensation) {
  switch (compensation) {
    case Compensation::adaptive:
      return "adaptive";
    case Compensation::nominal_linear:
      return "nominal_linear";
    case Compensation::none:
      return "none";
  }
  return "?";
}

Compensation compensation_from_string(const std::string& name) {
  for (Compensation c : {Compensation::adaptive, Compensation::nominal_linear, Compensation::none})
    if (name == to_string(c)) return c;
  throw_invalid("compensation", "expected adaptive, nominal_linear or none, got '" + name + "'");
}

ControllerModel make_controller(const Design& design, const ControllerOptions& options) {
  ControllerModel m;
  m.compensation = options.compensation;
  m.Ts = options.control_period == 0.0 ? design.control_period : options.control_period;
  if (!(m.Ts > 0.0) || !std::isfinite(m.Ts))
    throw_invalid("control_period", "expected a finite value > 0, got " + format_double(m.Ts));
  require_weight(design.W1, "W1");
  require_weight(design.W2, "W2");
  m.n_w1 = design.W1.num_states();
  m.n_w2 = design.W2.num_states();
  m.n_e = 4 + m.n_w1 + m.n_w2;
  require_shape(design.K, 2, m.n_e, "K");
  require_shape(design.P, m.n_e, m.n_e, "P");
  require_finite(design.K, "K");
  require_finite(design.P, "P");
  validate(design.adaptation);  // bounds, gains, theta_yu and theta_fu away from 0 (config.hpp)
  if (!(design.nominal.gimbal.theta_yu() > 0.0) || !(design.nominal.lens.theta_fu() > 0.0) ||
      !(design.nominal.lens.los_gain > 0.0))
    throw_invalid("nominal", "theta_yu, theta_fu and Ag must be > 0");

  m.K = design.K;
  Matrix De = Matrix::Zero(m.n_e, 2);
  De.topRows(4) = error_D();
  m.sigma_gain = De.transpose() * design.P;
  const lti::StateSpace W1d = lti::c2d(design.W1, m.Ts);
  const lti::StateSpace W2d = lti::c2d(design.W2, m.Ts);
  m.AW1 = W1d.A();
  m.BW1 = W1d.B();
  m.AW2 = W2d.A();
  m.BW2 = W2d.B();
  m.nominal = nominal_parameter_vector(design.nominal);
  m.adaptation = design.adaptation;
  m.los_gain = design.nominal.lens.los_gain;
  m.umy_limit = design.nominal.gimbal.voltage_limit;
  m.uf_limit = design.nominal.lens.voltage_limit;

  // Continuous nominal loop Ae + B2e K (the fastest pole) and its sampled counterpart, on the
  // error dynamics the compensation leaves (double integrators, or the uncompensated plant).
  const Matrix A = error_dynamics(design.nominal, m.compensation), B = -error_D(), Ce = error_Ce();
  Matrix Ae = Matrix::Zero(m.n_e, m.n_e), B2e = Matrix::Zero(m.n_e, 2);
  Ae.topLeftCorner(4, 4) = A;
  Ae.block(4, 4, m.n_w1, m.n_w1) = design.W1.A();
  Ae.block(4 + m.n_w1, 0, m.n_w2, 4) = design.W2.B() * Ce;
  Ae.bottomRightCorner(m.n_w2, m.n_w2) = design.W2.A();
  B2e.topRows(4) = B;
  B2e.middleRows(4, m.n_w1) = design.W1.B();
  m.fastest_pole = max_abs(lti::sorted_eigenvalues(Ae + B2e * m.K));

  const lti::StateSpace error_d =
      lti::c2d(lti::StateSpace(A, B, Matrix::Identity(4, 4), Matrix::Zero(4, 2)), m.Ts);
  Matrix M = Matrix::Zero(m.n_e, m.n_e);
  M.topLeftCorner(4, 4) = error_d.A();
  M.topRows(4) += error_d.B() * m.K;
  M.block(4, 4, m.n_w1, m.n_w1) = m.AW1;
  M.middleRows(4, m.n_w1) += m.BW1 * m.K;
  M.block(4 + m.n_w1, 0, m.n_w2, 4) = m.BW2 * Ce;
  M.bottomRightCorner(m.n_w2, m.n_w2) = m.AW2;
  m.spectral_radius = max_abs(lti::sorted_eigenvalues(M));
  if (!(m.spectral_radius < options.max_spectral_radius))
    throw_invalid(
        "control_period",
        format_double(m.Ts) + " s is too slow for the fastest closed-loop pole (|lambda| = " +
            format_double(m.fastest_pole) + " 1/s, Ts |lambda| = " +
            format_double(m.Ts * m.fastest_pole) + "): the sampled loop has spectral radius " +
            format_double(m.spectral_radius) + " >= " + format_double(options.max_spectral_radius));
  return m;
}

ControllerData make_controller_data(const ControllerModel& model) {
  ControllerData d;
  d.xe = Vector::Zero(model.n_e);
  d.w1 = Vector::Zero(model.n_w1);
  d.w2 = Vector::Zero(model.n_w2);
  d.w1_next = Vector::Zero(model.n_w1);
  d.w2_next = Vector::Zero(model.n_w2);
  d.v = Vector::Zero(2);
  d.sigma = Vector::Zero(2);
  d.w2_input = Vector::Zero(2);
  reset(model, d);
  return d;
}

void reset(const ControllerModel& model, ControllerData& data) {
  data.xe.setZero();
  data.w1.setZero();
  data.w2.setZero();
  data.theta_hat =
      model.compensation == Compensation::adaptive ? model.adaptation.initial : model.nominal;
  data.umy = data.uf = 0.0;
  data.umy_saturated = data.uf_saturated = false;
}

ControlOutput controller_step(const ControllerModel& m, ControllerData& d, const Measurements& y,
                              const Reference& r) {
  const double ag = m.los_gain;
  const double ec = r.yd - y.theta;
  const double ec_rate = r.yd_rate - y.omega;
  const double e = ec - ag * y.eta;
  const double e_rate = ec_rate - ag * y.eta_rate;
  d.xe(0) = ec;
  d.xe(1) = ec_rate;
  d.xe(2) = e;
  d.xe(3) = e_rate;
  d.xe.segment(4, m.n_w1) = d.w1;
  d.xe.tail(m.n_w2) = d.w2;
  d.v.noalias() = m.K * d.xe;
  const double vy = d.v(0), vf = d.v(1);

  const ParameterVector& th = d.theta_hat;
  const double sgn = std::tanh(y.relative_rate / m.adaptation.sign_regularization);
  double umy = 0.0, uf = 0.0;
  switch (m.compensation) {
    case Compensation::adaptive:
      umy = (r.yd_accel + th[kThetaY1] * y.relative_rate + th[kThetaY2] * sgn + th[kThetaY3] + vy) /
            th[kThetaYu];
      uf = (th[kThetaF1] * y.eta + th[kThetaF2] * y.eta_rate - th[kThetaF3] + vf / ag) /
           th[kThetaFu];
      break;
    case Compensation::nominal_linear:
      umy = (th[kThetaY1] * y.relative_rate + vy) / th[kThetaYu];
      uf = (th[kThetaF1] * y.eta + th[kThetaF2] * y.eta_rate + vf / ag) / th[kThetaFu];
      break;
    case Compensation::none:
      umy = vy / th[kThetaYu];
      uf = vf / (ag * th[kThetaFu]);
      break;
  }
  d.umy_saturated = std::abs(umy) > m.umy_limit;
  d.uf_saturated = std::abs(uf) > m.uf_limit;
  umy = std::clamp(umy, -m.umy_limit, m.umy_limit);
  uf = std::clamp(uf, -m.uf_limit, m.uf_limit);
  d.umy = umy;
  d.uf = uf;

  if (m.compensation == Compensation::adaptive) {
    d.sigma.noalias() = m.sigma_gain * d.xe;
    const double sy = d.sigma(0), sf = d.sigma(1);
    ParameterVector tau;
    tau[kThetaYu] = -umy * sy;
    tau[kThetaY1] = y.relative_rate * sy;
    tau[kThetaY2] = sgn * sy;
    tau[kThetaY3] = sy;
    tau[kThetaFu] = -ag * uf * sf;
    tau[kThetaF1] = ag * y.eta * sf;
    tau[kThetaF2] = ag * y.eta_rate * sf;
    tau[kThetaF3] = -ag * sf;
    const AdaptationSettings& a = m.adaptation;
    for (std::size_t i = 0; i < kNumAdaptedParameters; ++i) {
      if (a.gains[i] == 0.0) continue;
      d.theta_hat[i] = std::clamp(th[i] + m.Ts * a.gains[i] * tau[i], a.lower[i], a.upper[i]);
    }
  }

  d.w2_input(0) = e;
  d.w2_input(1) = ec;
  d.w1_next.noalias() = m.AW1 * d.w1;
  d.w1_next.noalias() += m.BW1 * d.v;
  d.w2_next.noalias() = m.AW2 * d.w2;
  d.w2_next.noalias() += m.BW2 * d.w2_input;
  d.w1.swap(d.w1_next);
  d.w2.swap(d.w2_next);
  return {umy, uf};
}

}  // namespace kestrel::dualstage
