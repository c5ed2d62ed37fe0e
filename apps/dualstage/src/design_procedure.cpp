#include "kestrel/dualstage/design_procedure.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/discretization.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/transfer_function.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "kestrel/weights/performance_weight.hpp"
#include "kestrel/weights/uncertainty.hpp"

namespace kestrel::dualstage {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

std::string format_number(double value, int precision = 4) {
  std::ostringstream out;
  out.precision(precision);
  out << value;
  return out.str();
}

// y = [C; C A] x for a strictly proper SISO model with relative degree >= 2 (C B = 0): the
// output and its derivative.
lti::StateSpace with_derivative_output(const lti::StateSpace& sys) {
  Matrix C(2, sys.num_states());
  C << sys.C(), sys.C() * sys.A();
  const double cb = (sys.C() * sys.B()).norm();
  if (sys.D().norm() != 0.0 || cb > 1e-12 * sys.C().norm() * sys.B().norm())
    throw std::logic_error("with_derivative_output: relative degree below 2");
  return lti::StateSpace(sys.A(), sys.B(), C, Matrix::Zero(2, 1));
}

lti::StateSpace resonance_pair(const ResonancePair& pair) {
  const double wz = kTwoPi * pair.zero_hz, wp = kTwoPi * pair.pole_hz;
  Vector num(3), den(3);
  num << 1.0 / (wz * wz), 2.0 * pair.damping / wz, 1.0;
  den << 1.0 / (wp * wp), 2.0 * pair.damping / wp, 1.0;
  return lti::transfer_function(num, den);
}

// The SISO channel voltage -> angle of a [angle; rate] stage model.
lti::StateSpace angle_channel(const lti::StateSpace& stage) { return lti::select(stage, {0}, {0}); }

double max_real(const Matrix& A) { return lti::sorted_eigenvalues(A).real().maxCoeff(); }
double spectral_radius(const Matrix& A) { return lti::sorted_eigenvalues(A).cwiseAbs().maxCoeff(); }

// Continuous or discrete closed loop of plant (u -> m) and controller (m -> u), u = C m.
Matrix loop_matrix(const lti::StateSpace& plant, const lti::StateSpace& controller) {
  const Index np = plant.num_states(), nc = controller.num_states();
  Matrix A(np + nc, np + nc);
  A << plant.A() + plant.B() * controller.D() * plant.C(), plant.B() * controller.C(),
      controller.B() * plant.C(), controller.A();
  return A;
}

lti::StateSpace stage_plant(const lti::StateSpace& gimbal, const lti::StateSpace& lens) {
  return lti::append(gimbal, lens);  // inputs [umy, uf], outputs [theta, omega, phi, phi']
}

// First frequency where |T| falls below 1/sqrt(2), interpolated in log f; NaN if none.
double bandwidth(const Vector& f, const Vector& magnitude) {
  const double level = std::sqrt(0.5);
  for (Index k = 1; k < f.size(); ++k) {
    if (magnitude(k) < level && magnitude(k - 1) >= level) {
      const double t = (std::log(level) - std::log(magnitude(k - 1))) /
                       (std::log(magnitude(k)) - std::log(magnitude(k - 1)));
      return std::exp(std::log(f(k - 1)) + t * (std::log(f(k)) - std::log(f(k - 1))));
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

lti::StateSpace biquad_weight(const BiquadWeight& b) {
  const double w1 = kTwoPi * b.f1_hz, w2 = kTwoPi * b.f2_hz;
  Vector num(3), den(3);
  const double k = b.gain * (w2 * w2) / (w1 * w1);
  num << k, k * 2.0 * b.zeta1 * w1, k * w1 * w1;
  den << 1.0, 2.0 * b.zeta2 * w2, w2 * w2;
  return lti::transfer_function(num, den);
}

lti::StateSpace scaled_output(const lti::StateSpace& sys, double factor) {
  return lti::StateSpace(sys.A(), sys.B(), factor * sys.C(), factor * sys.D());
}


// W(s) = W(0) prod (zero factors) / prod (pole factors), every factor with unit DC gain:
// (s/a + 1) for a real root -a, (s^2 + 2 zeta wn s + wn^2)/wn^2 for a pair.
lti::StateSpace from_roots(double dc_gain, const ComplexVector& zeros, const ComplexVector& poles) {
  // Sections of degree 2 (pairs, or two real roots multiplied), at most one of degree 1, last;
  // numerator section i over denominator section i is then proper.
  auto sections = [](const ComplexVector& roots) {
    std::vector<Vector> out;
    std::vector<double> reals;
    for (Index k = 0; k < roots.size(); ++k) {
      const Complex r = roots(k);
      if (r.imag() < 0.0) continue;  // the conjugate carries the pair
      if (r.imag() == 0.0) {
        reals.push_back(-r.real());
      } else {
        const double wn2 = std::norm(r);
        out.push_back((Vector(3) << 1.0 / wn2, -2.0 * r.real() / wn2, 1.0).finished());
      }
    }
    for (std::size_t i = 0; i + 1 < reals.size(); i += 2) {
      const double a = reals[i], b = reals[i + 1];  // (s/a + 1)(s/b + 1)
      out.push_back((Vector(3) << 1.0 / (a * b), 1.0 / a + 1.0 / b, 1.0).finished());
    }
    if (reals.size() % 2 == 1) out.push_back((Vector(2) << 1.0 / reals.back(), 1.0).finished());
    return out;
  };
  const std::vector<Vector> num = sections(zeros), den = sections(poles);
  lti::StateSpace W = lti::StateSpace::gain(Matrix::Constant(1, 1, dc_gain));
  for (std::size_t i = 0; i < std::max(num.size(), den.size()); ++i) {
    const Vector n = i < num.size() ? num[i] : Vector::Ones(1);
    const Vector d = i < den.size() ? den[i] : Vector::Ones(1);
    W = lti::series(W, lti::transfer_function(n, d));
  }
  return W;
}

// The H-inf state-feedback loop puts closed-loop poles at the zeros of W1 (z1 = W1 v is cheap
// to keep small there), so a fitted zero far above the band -- where no data constrains it --
// becomes a pole the control rate cannot follow. Every zero faster than max_zero (real, or a
// pair with zeta <= 1) is replaced by real zeros at max_zero: |1 + j w/max_zero|^2 per root is
// >= the old factor's magnitude at every w, so the new weight overbounds the old one and keeps
// its certificate (certify_weight re-proves it).
lti::StateSpace cap_zero_frequencies(const weights::W1FitResult& fit, double max_zero, int* moved,
                                     ComplexVector* new_zeros) {
  ComplexVector& zeros = *new_zeros;
  zeros = fit.zeros;
  *moved = 0;
  for (Index k = 0; k < zeros.size(); ++k) {
    if (std::abs(zeros(k)) <= max_zero) continue;
    const double zeta = -zeros(k).real() / std::abs(zeros(k));
    if (zeta > 1.0 + 1e-12) continue;  // not a stable root: left to the certificate
    zeros(k) = Complex(-max_zero, 0.0);
    ++*moved;
  }
  if (*moved == 0) return fit.weight;
  const double dc_gain = lti::dc_gain(fit.weight).gain(0, 0);
  return from_roots(dc_gain, zeros, fit.poles);
}

// The additive radius of the runs about the nominal channel, in v units (divided by gain), and
// its certified fit.
StageWeight fit_stage_weight(const std::vector<lti::FrequencyResponse>& runs,
                             const lti::StateSpace& nominal_channel, double input_gain,
                             const StageFitSettings& config, FitTarget fit_target,
                             const char* stage) {
  const weights::UncertaintyRadius radius = weights::uncertainty_radius(runs, nominal_channel);
  if (radius.status != weights::UncertaintyStatus::kOk)
    throw InvalidInput(std::string(stage) + " FRF: " + radius.message);
  StageWeight result;
  // The fit sees the measured radius on [fit_min_hz, fit_max_hz] and, outside the band, the
  // radius at the nearer band edge held flat. Left free below, the fit puts lightly damped
  // poles near 0.04 Hz to follow the noise floor (the AREs become ill-posed); left free above,
  // W1 falls off and the loop gets poles too fast for the control rate.
  Index first = -1, last = -1;
  for (Index k = 0; k < radius.frequencies.size(); ++k) {
    const double f = radius.frequencies(k) / kTwoPi;
    if (f < config.fit_min_hz * (1 - 1e-12) || f > config.fit_max_hz * (1 + 1e-12)) continue;
    if (first < 0) first = k;
    last = k;
  }
  if (first < 0 || last - first + 1 < 10)
    throw InvalidInput(std::string("weights: fewer than 10 ") + stage +
                       " FRF points in the fit band [" + format_number(config.fit_min_hz) + ", " +
                       format_number(config.fit_max_hz) + "] Hz");
  result.frequencies = radius.frequencies;
  result.fit_min_hz = radius.frequencies(first) / kTwoPi;
  result.fit_max_hz = radius.frequencies(last) / kTwoPi;
  result.radius.resize(radius.frequencies.size());
  for (Index k = 0; k < radius.frequencies.size(); ++k)
    result.radius(k) = radius.radius(std::clamp(k, first, last)) / input_gain;
  result.fit_target = result.radius;
  if (fit_target == FitTarget::running_max)
    for (Index k = 1; k < result.fit_target.size(); ++k)
      result.fit_target(k) = std::max(result.fit_target(k), result.fit_target(k - 1));
  weights::W1FitOptions options;
  options.max_order = config.max_order;
  options.target_excess_db = config.target_excess_db;
  weights::W1FitResult fit =
      weights::fit_uncertainty_weight(result.frequencies, result.fit_target, options);
  if (!fit.certified)
    throw std::runtime_error(std::string("weights: the ") + stage +
                             " W1 fit is not certified: " + fit.message);
  ComplexVector zeros;
  result.weight =
      cap_zero_frequencies(fit, kTwoPi * config.max_zero_hz, &result.capped_zeros, &zeros);
  if (result.capped_zeros > 0) {
    const weights::WeightCertificate certificate =
        weights::certify_weight(result.weight, result.frequencies, result.fit_target);
    if (!certificate.certified)
      throw std::runtime_error(std::string("weights: the ") + stage +
                               " W1 with capped zeros is not certified: " + certificate.message);
    fit.min_margin_db = certificate.min_margin_db;
    fit.max_excess_db = certificate.max_excess_db;
    fit.mean_excess_db = certificate.mean_excess_db;
    fit.tightest_frequency = certificate.tightest_frequency;
    fit.weight = result.weight;
    fit.zeros = zeros;
  }
  result.fit = std::move(fit);
  return result;
}

}  // namespace

lti::StateSpace gimbal_nominal_model(const GimbalParameters& gimbal) {
  Matrix A(2, 2), B(2, 1);
  A << 0.0, 1.0, 0.0, -gimbal.theta_y1();
  B << 0.0, gimbal.theta_yu();
  return lti::StateSpace(A, B, Matrix::Identity(2, 2), Matrix::Zero(2, 1), 0.0, {"umy"},
                         {"theta", "omega"});
}

lti::StateSpace lens_nominal_model(const LensParameters& lens) {
  Matrix A(2, 2), B(2, 1);
  A << 0.0, 1.0, -lens.theta_f1(), -lens.theta_f2();
  B << 0.0, lens.theta_fu();
  return lti::StateSpace(A, B, lens.los_gain * Matrix::Identity(2, 2), Matrix::Zero(2, 1), 0.0,
                         {"uf"}, {"theta_f", "theta_f_rate"});
}

lti::StateSpace gimbal_measured_model(const GimbalParameters& gimbal, const UnmodeledDynamics& u) {
  lti::StateSpace channel =
      lti::series(angle_channel(gimbal_nominal_model(gimbal)), resonance_pair(u.gimbal));
  return with_derivative_output(channel);
}

lti::StateSpace lens_measured_model(const LensParameters& lens, const UnmodeledDynamics& u) {
  lti::StateSpace channel =
      lti::series(angle_channel(lens_nominal_model(lens)), resonance_pair(u.lens));
  if (u.coil_pole_hz > 0.0) {
    Vector num(1), den(2);
    num << 1.0;
    den << 1.0 / (kTwoPi * u.coil_pole_hz), 1.0;
    channel = lti::series(channel, lti::transfer_function(num, den));
  }
  if (u.delay > 0.0) channel = lti::series(channel, lti::pade_delay(u.delay, u.pade_order));
  return with_derivative_output(channel);
}

Matrix error_dynamics(const PlantParameters& nominal, Compensation compensation) {
  Matrix A = Matrix::Zero(4, 4);
  A(0, 1) = 1.0;
  A(2, 3) = 1.0;
  if (compensation != Compensation::none) return A;
  const double y1 = nominal.gimbal.theta_y1();
  const double f1 = nominal.lens.theta_f1(), f2 = nominal.lens.theta_f2();
  A(1, 1) = -y1;
  A(3, 0) = f1;
  A(3, 1) = f2 - y1;
  A(3, 2) = -f1;
  A(3, 3) = -f2;
  return A;
}

lti::StateSpace augmented_plant(const lti::StateSpace& W1, const lti::StateSpace& W2,
                                const Matrix& error_A) {
  const Index n1 = W1.num_states(), n2 = W2.num_states(), ne = 4 + n1 + n2;
  Matrix A = Matrix::Zero(4, 4), D = Matrix::Zero(4, 2), Ce = Matrix::Zero(2, 4);
  A(0, 1) = 1.0;
  A(2, 3) = 1.0;
  if (error_A.size() > 0) {
    require_shape(error_A, 4, 4, "error dynamics");
    A = error_A;
  }
  D << 0, 0, 1, 0, 0, 0, 1, 1;
  Ce << 0, 0, 1, 0, 1, 0, 0, 0;
  Matrix Ae = Matrix::Zero(ne, ne), B1e = Matrix::Zero(ne, 2), B2e = Matrix::Zero(ne, 2);
  Ae.topLeftCorner(4, 4) = A;
  Ae.block(4, 4, n1, n1) = W1.A();
  Ae.block(4 + n1, 0, n2, 4) = W2.B() * Ce;
  Ae.block(4 + n1, 4 + n1, n2, n2) = W2.A();
  B1e.topRows(4) = D;
  B2e.topRows(4) = -D;
  B2e.middleRows(4, n1) = W1.B();
  Matrix C1e = Matrix::Zero(4, ne), D12 = Matrix::Zero(4, 2);
  C1e.block(0, 4, 2, n1) = W1.C();
  C1e.block(2, 0, 2, 4) = W2.D() * Ce;
  C1e.block(2, 4 + n1, 2, n2) = W2.C();
  D12.topRows(2) = W1.D();
  Matrix B(ne, 4), Dfull = Matrix::Zero(4, 4);
  B << B1e, B2e;
  Dfull.rightCols(2) = D12;
  return lti::StateSpace(Ae, B, C1e, Dfull, 0.0, {"w_y", "w_f", "v_y", "v_f"},
                         {"z1_y", "z1_f", "z2_e", "z2_ec"});
}

Design design_with_weights(const DesignConfig& config, const lti::StateSpace& W1,
                           const lti::StateSpace& W2, lti::StateFeedbackResult* synthesis,
                           const Matrix& error_A) {
  Design design;
  design.nominal = config.nominal;
  design.W1 = W1;
  design.W2 = W2;
  design.augmented = augmented_plant(W1, W2, error_A);
  design.control_period = config.control_period;
  design.adaptation = config.adaptation;
  const lti::StateSpace& P = design.augmented;
  lti::StateFeedbackPlant plant;
  plant.A = P.A();
  plant.B1 = P.B().leftCols(2);
  plant.B2 = P.B().rightCols(2);
  plant.C1 = P.C();
  plant.D11 = P.D().leftCols(2);
  plant.D12 = P.D().rightCols(2);
  lti::HinfSynthesisOptions options;
  options.relative_tolerance = config.relative_tolerance;
  options.suboptimality = config.suboptimality;
  lti::StateFeedbackResult result = lti::hinf_state_feedback(plant, options);
  if (!result.ok())
    throw std::runtime_error(std::string("synthesis: ") + lti::to_string(result.status) + ": " +
                             result.message);
  design.K = result.K;
  design.P = result.X;
  design.gamma_opt = result.gamma_opt;
  design.gamma = result.gamma;
  design.gamma_log = result.log;
  if (synthesis) *synthesis = std::move(result);
  return design;
}

lti::StateSpace feedback_controller(const Design& design, Compensation compensation) {
  const Index n1 = design.W1.num_states(), n2 = design.W2.num_states(), nw = n1 + n2;
  const Matrix Kx = design.K.leftCols(4), Kw = design.K.rightCols(nw);
  Matrix Mq(4, 4), Ce(2, 4);
  Mq << 1, 0, 0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1, 0, 1;  // x = r - Mq m
  Ce << 0, 0, 1, 0, 1, 0, 0, 0;
  Matrix Aw = Matrix::Zero(nw, nw), Bwv = Matrix::Zero(nw, 2), Bwx = Matrix::Zero(nw, 4);
  Aw.topLeftCorner(n1, n1) = design.W1.A();
  Aw.bottomRightCorner(n2, n2) = design.W2.A();
  Bwv.topRows(n1) = design.W1.B();
  Bwx.bottomRows(n2) = design.W2.B() * Ce;
  const GimbalParameters& g = design.nominal.gimbal;
  const LensParameters& l = design.nominal.lens;
  // Nominal linear compensation: umy = (theta_y1 omega + vy) / theta_yu,
  // uf = (theta_f1 phi + theta_f2 phi' + vf) / (Ag theta_fu), phi = Ag eta.
  Matrix Lm = Matrix::Zero(2, 4), Nv = Matrix::Zero(2, 2);
  if (compensation != Compensation::none) {
    Lm(0, 1) = g.theta_y1() / g.theta_yu();
    Lm(1, 2) = l.theta_f1() / (l.los_gain * l.theta_fu());
    Lm(1, 3) = l.theta_f2() / (l.los_gain * l.theta_fu());
  }
  Nv(0, 0) = 1.0 / g.theta_yu();
  Nv(1, 1) = 1.0 / (l.los_gain * l.theta_fu());
  const Matrix Ac = Aw + Bwv * Kw;
  const Matrix Bc = -(Bwv * Kx + Bwx) * Mq;
  const Matrix Cc = Nv * Kw;
  const Matrix Dc = Lm - Nv * Kx * Mq;
  return lti::StateSpace(Ac, Bc, Cc, Dc, 0.0, {"theta", "omega", "theta_f", "theta_f_rate"},
                         {"umy", "uf"});
}

lti::StateSpace reference_loop(const Design& design, Compensation compensation) {
  const Index n1 = design.W1.num_states(), n2 = design.W2.num_states(), nw = n1 + n2;
  const Matrix Kx = design.K.leftCols(4), Kw = design.K.rightCols(nw);
  Matrix Mq(4, 4), Mr(4, 2), Ce(2, 4), Aq = Matrix::Zero(4, 4), Bq = Matrix::Zero(4, 2);
  Mq << 1, 0, 0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1, 0, 1;
  Mr << 1, 0, 0, 1, 1, 0, 0, 1;
  Ce << 0, 0, 1, 0, 1, 0, 0, 0;
  Aq(0, 1) = 1.0;
  Aq(2, 3) = 1.0;
  Bq(1, 0) = 1.0;  // theta'' = vy
  Bq(3, 1) = 1.0;  // phi'' = vf
  if (compensation == Compensation::none) {  // the nominal linear terms are not cancelled
    Aq(1, 1) = -design.nominal.gimbal.theta_y1();
    Aq(3, 2) = -design.nominal.lens.theta_f1();
    Aq(3, 3) = -design.nominal.lens.theta_f2();
  }
  Matrix Aw = Matrix::Zero(nw, nw), Bwv = Matrix::Zero(nw, 2), Bwx = Matrix::Zero(nw, 4);
  Aw.topLeftCorner(n1, n1) = design.W1.A();
  Aw.bottomRightCorner(n2, n2) = design.W2.A();
  Bwv.topRows(n1) = design.W1.B();
  Bwx.bottomRows(n2) = design.W2.B() * Ce;
  const Matrix G = Bwv * Kx + Bwx;
  Matrix A(4 + nw, 4 + nw), B(4 + nw, 2), C = Matrix::Zero(3, 4 + nw), D = Matrix::Zero(3, 2);
  A << Aq - Bq * Kx * Mq, Bq * Kw, -G * Mq, Aw + Bwv * Kw;
  B << Bq * Kx * Mr, G * Mr;
  C(0, 0) = 1.0;
  C(1, 0) = 1.0;
  C(1, 2) = 1.0;
  C(2, 0) = -1.0;
  C(2, 2) = -1.0;
  D(2, 0) = 1.0;
  return lti::StateSpace(A, B, C, D, 0.0, {"yd", "yd_rate"}, {"theta", "yT", "e"});
}

ClosedLoopAnalysis analyze_closed_loop(const Design& design, const Vector& frequencies_hz,
                                       Compensation compensation) {
  const lti::StateSpace loop = reference_loop(design, compensation);
  const Vector w = kTwoPi * frequencies_hz;
  const lti::FrequencyResponse response = lti::frequency_response(loop, w);
  ClosedLoopAnalysis analysis;
  analysis.frequencies_hz = frequencies_hz;
  const Index nf = w.size();
  analysis.coarse.resize(nf);
  analysis.overall.resize(nf);
  analysis.sensitivity.resize(nf);
  for (Index k = 0; k < nf; ++k) {
    const ComplexMatrix& H = response.at(k);
    const Complex jw(0.0, w(k));
    analysis.coarse(k) = std::abs(H(0, 0) + H(0, 1) * jw);
    analysis.overall(k) = std::abs(H(1, 0) + H(1, 1) * jw);
    analysis.sensitivity(k) = std::abs(H(2, 0) + H(2, 1) * jw);
  }
  analysis.coarse_bandwidth_hz = bandwidth(frequencies_hz, analysis.coarse);
  analysis.overall_bandwidth_hz = bandwidth(frequencies_hz, analysis.overall);
  analysis.peak_sensitivity = analysis.sensitivity.maxCoeff();
  analysis.peak_complementary = analysis.overall.maxCoeff();
  const ComplexVector poles = lti::sorted_eigenvalues(loop.A());
  analysis.max_real_pole = poles.real().maxCoeff();
  analysis.fastest_pole = poles.cwiseAbs().maxCoeff();
  return analysis;
}

double loop_max_real_pole(const Design& design, const PlantParameters& plant,
                          const UnmodeledDynamics& unmodeled) {
  const lti::StateSpace model = stage_plant(gimbal_measured_model(plant.gimbal, unmodeled),
                                            lens_measured_model(plant.lens, unmodeled));
  return max_real(loop_matrix(model, feedback_controller(design)));
}

RobustnessCheck check_robustness(const Design& design, const DesignConfig& config,
                                 const std::vector<lti::FrequencyResponse>& gimbal_frf,
                                 const std::vector<lti::FrequencyResponse>& lens_frf) {
  RobustnessCheck check;
  const lti::StateSpace controller = feedback_controller(design);
  const lti::StateSpace nominal = stage_plant(gimbal_nominal_model(design.nominal.gimbal),
                                              lens_nominal_model(design.nominal.lens));
  const lti::StateSpace measured =
      stage_plant(gimbal_measured_model(design.nominal.gimbal, config.measured),
                  lens_measured_model(design.nominal.lens, config.measured));
  check.nominal_max_real_pole = max_real(loop_matrix(nominal, controller));
  check.measured_max_real_pole = max_real(loop_matrix(measured, controller));
  check.stable_on_measured = check.measured_max_real_pole < 0.0;
  const double Ts = design.control_period;
  const lti::StateSpace controller_d = lti::c2d(controller, Ts);
  check.nominal_discrete_radius = spectral_radius(loop_matrix(lti::c2d(nominal, Ts), controller_d));
  check.measured_discrete_radius =
      spectral_radius(loop_matrix(lti::c2d(measured, Ts), controller_d));

  // FRF check: det(I - C G) on the measured grid, against the nominal loop.
  check.frf_check_passed = !gimbal_frf.empty() && gimbal_frf.size() == lens_frf.size();
  check.frf_min_ratio = std::numeric_limits<double>::infinity();
  std::ostringstream notes;
  for (std::size_t run = 0; run < gimbal_frf.size() && run < lens_frf.size(); ++run) {
    const Vector& w = gimbal_frf[run].frequencies();
    if (lens_frf[run].num_frequencies() != w.size() ||
        (lens_frf[run].frequencies() - w).cwiseAbs().maxCoeff() > 1e-9 * w.maxCoeff()) {
      check.frf_check_passed = false;
      notes << "run " << run + 1 << ": gimbal and lens FRFs are on different grids; ";
      continue;
    }
    const lti::FrequencyResponse C = lti::frequency_response(controller, w);
    const lti::FrequencyResponse G0 = lti::frequency_response(nominal, w);
    double phase = 0.0, max_step = 0.0;
    Complex previous;
    for (Index k = 0; k < w.size(); ++k) {
      const Complex jw(0.0, w(k));
      ComplexMatrix G = ComplexMatrix::Zero(4, 2);
      G(0, 0) = gimbal_frf[run].at(k)(0, 0);
      G(1, 0) = jw * G(0, 0);
      G(2, 1) = lens_frf[run].at(k)(0, 0);
      G(3, 1) = jw * G(2, 1);
      const ComplexMatrix I = ComplexMatrix::Identity(2, 2);
      const Complex ratio =
          (I - C.at(k) * G).determinant() / (I - C.at(k) * G0.at(k)).determinant();
      check.frf_min_ratio = std::min(check.frf_min_ratio, std::abs(ratio));
      if (k > 0) {
        const double step = std::arg(ratio / previous);
        phase += step;
        max_step = std::max(max_step, std::abs(step));
      }
      previous = ratio;
    }
    // The curve over w < 0 is the mirror image: the total winding is twice the phase change
    // over the positive grid (the ends sit near the positive real axis: checked).
    const int winding = static_cast<int>(std::lround(phase / std::numbers::pi));
    check.frf_winding.push_back(winding);
    const bool resolved = max_step < std::numbers::pi / 3.0;
    if (winding != 0 || !resolved) check.frf_check_passed = false;
    if (!resolved)
      notes << "run " << run + 1 << ": grid too coarse for the winding count (phase step "
            << format_number(max_step) << " rad); ";
  }
  std::ostringstream message;
  message << (check.stable_on_measured ? "stable" : "UNSTABLE") << " on the measured model (max Re "
          << format_number(check.measured_max_real_pole) << "); discrete radius at Ts = " << Ts
          << ": nominal " << format_number(check.nominal_discrete_radius, 6) << ", measured "
          << format_number(check.measured_discrete_radius, 6) << "; FRF winding check "
          << (check.frf_check_passed ? "passed" : "FAILED") << "; " << notes.str();
  check.message = message.str();
  return check;
}

DesignReport design_dualstage(const DesignConfig& config) {
  validate(config);
  DesignReport report;
  const double gimbal_gain = config.nominal.gimbal.theta_yu();
  const double lens_gain = config.nominal.lens.los_gain * config.nominal.lens.theta_fu();
  std::vector<lti::FrequencyResponse> gimbal_runs, lens_runs;
  if (!config.weights.gimbal_frf.empty())
    gimbal_runs = read_measured_runs(config.weights.gimbal_frf, config.weights.frf_csv);
  if (!config.weights.lens_frf.empty())
    lens_runs = read_measured_runs(config.weights.lens_frf, config.weights.frf_csv);
  if (config.weights.source == WeightSource::measured_frf) {
    report.gimbal_weight =
        fit_stage_weight(gimbal_runs, angle_channel(gimbal_nominal_model(config.nominal.gimbal)),
                         gimbal_gain, stage_fit_settings(config.weights, config.weights.gimbal_fit),
                         config.weights.fit_target, "gimbal");
    report.lens_weight =
        fit_stage_weight(lens_runs, angle_channel(lens_nominal_model(config.nominal.lens)),
                         lens_gain, stage_fit_settings(config.weights, config.weights.lens_fit),
                         config.weights.fit_target, "lens");
  } else {
    report.gimbal_weight.weight = biquad_weight(config.weights.gimbal_biquad);
    report.lens_weight.weight = biquad_weight(config.weights.lens_biquad);
  }
  const weights::PerformanceWeight w2 = weights::first_order_performance_weight(
      config.performance.peak_sensitivity, config.performance.bandwidth,
      config.performance.dc_sensitivity);
  const lti::StateSpace W2 = lti::append(w2.model, w2.model);
  const Vector grid_hz = lti::log_frequency_grid(0.1, 2000.0, 600);

  auto design_at = [&](double rho_g, double rho_m, double tolerance, ClosedLoopAnalysis* analysis,
                       lti::StateFeedbackResult* synthesis) {
    DesignConfig local = config;
    local.relative_tolerance = tolerance;
    const lti::StateSpace W1 = lti::append(scaled_output(report.gimbal_weight.weight, rho_g),
                                           scaled_output(report.lens_weight.weight, rho_m));
    Design design = design_with_weights(local, W1, W2, synthesis);
    *analysis = analyze_closed_loop(design, grid_hz);
    return design;
  };

  double rho_g = config.weights.rho_gimbal, rho_m = config.weights.rho_lens;
  if (config.weights.auto_rho) {
    // Newton on log(bandwidth) = f(log rho), finite-difference Jacobian: the coarse bandwidth
    // follows rho_G, the overall one rho_M.
    const Vector target = (Vector(2) << std::log(config.weights.coarse_bandwidth_hz),
                           std::log(config.weights.overall_bandwidth_hz))
                              .finished();
    auto evaluate = [&](const Vector& log_rho) {
      ClosedLoopAnalysis analysis;
      design_at(std::exp(log_rho(0)), std::exp(log_rho(1)), 1e-4, &analysis, nullptr);
      if (!std::isfinite(analysis.coarse_bandwidth_hz) ||
          !std::isfinite(analysis.overall_bandwidth_hz))
        throw std::runtime_error("weights: auto rho: no -3 dB bandwidth below 2 kHz at rho = (" +
                                 format_number(std::exp(log_rho(0))) + ", " +
                                 format_number(std::exp(log_rho(1))) + ")");
      return (Vector(2) << std::log(analysis.coarse_bandwidth_hz),
              std::log(analysis.overall_bandwidth_hz))
          .finished();
    };
    Vector log_rho(2);
    log_rho << std::log(rho_g), std::log(rho_m);
    bool converged = false;
    for (int iteration = 0; iteration < 12 && !converged; ++iteration) {
      const Vector f = evaluate(log_rho);
      std::ostringstream line;
      line << "rho = (" << format_number(std::exp(log_rho(0))) << ", "
           << format_number(std::exp(log_rho(1))) << "): bandwidths "
           << format_number(std::exp(f(0))) << " Hz, " << format_number(std::exp(f(1))) << " Hz";
      report.rho_log.push_back(line.str());
      const Vector residual = f - target;
      if (residual.cwiseAbs().maxCoeff() < 2e-3) {
        converged = true;
        break;
      }
      Matrix J(2, 2);
      const double h = 0.05;
      for (int j = 0; j < 2; ++j) {
        Vector step = log_rho;
        step(j) += h;
        J.col(j) = (evaluate(step) - f) / h;
      }
      Vector delta = J.fullPivLu().solve(-residual);
      const double length = delta.cwiseAbs().maxCoeff();
      if (!std::isfinite(length)) break;
      if (length > 1.0) delta /= length;  // at most a factor e per step
      log_rho += delta;
    }
    if (!converged)
      throw std::runtime_error("weights: auto rho did not reach the bandwidth targets (" +
                               report.rho_log.back() + ")");
    rho_g = std::exp(log_rho(0));
    rho_m = std::exp(log_rho(1));
  }
  report.rho_gimbal = rho_g;
  report.rho_lens = rho_m;
  report.design =
      design_at(rho_g, rho_m, config.relative_tolerance, &report.closed_loop, &report.synthesis);

  const double ts_lambda = config.control_period * report.closed_loop.fastest_pole;
  report.robustness = check_robustness(report.design, config, gimbal_runs, lens_runs);
  if (!(report.robustness.nominal_discrete_radius < 1.0) || ts_lambda > 2.0)
    throw std::runtime_error(
        "controller.sample_time: Ts = " + format_number(config.control_period) +
        " s is too slow for the fastest closed-loop pole |lambda| = " +
        format_number(report.closed_loop.fastest_pole) +
        " rad/s (Ts |lambda| = " + format_number(ts_lambda) + ", discrete loop radius " +
        format_number(report.robustness.nominal_discrete_radius, 6) + ")");
  return report;
}

std::vector<lti::FrequencyResponse> read_measured_runs(
    const std::vector<std::filesystem::path>& paths, const weights::FrfCsvOptions& csv) {
  std::vector<lti::FrequencyResponse> runs;
  for (const auto& path : paths)
    for (auto& run : weights::read_frf_file(path, csv)) runs.push_back(std::move(run));
  return weights::combine_measurements(runs).measurements;
}

}  // namespace kestrel::dualstage
