#include "kestrel/dualstage/sensing.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::dualstage {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
// The sensors' substreams of the configured seed (kestrel/base/random.hpp).
constexpr std::uint64_t kGyroStream = 0, kLensStream = 1;

double quantize(double x, double step) { return step > 0.0 ? step * std::round(x / step) : x; }

void require_nonnegative(double value, const std::string& name) {
  if (!(value >= 0.0) || !std::isfinite(value))
    throw_invalid(name, "expected a finite value >= 0, got " + format_double(value));
}

void require_bits(int bits, const std::string& name) {
  if (bits < 0 || bits > 52)
    throw_invalid(name, "expected 0 (exact) .. 52 bits, got " + std::to_string(bits));
}

void require_below_nyquist(double f, double control_period, const std::string& name) {
  if (control_period == 0.0) {
    if (!(f > 0.0) || !std::isfinite(f))
      throw_invalid(name, "expected a finite value > 0, got " + format_double(f));
    return;
  }
  const double nyquist = 0.5 / control_period;
  if (!(f > 0.0) || !(f <= nyquist))
    throw_invalid(name, "expected in (0, " + format_double(nyquist) +
                            "] Hz (the Nyquist frequency at the control period), got " +
                            format_double(f));
}

}  // namespace

void SensorSettings::validate(double control_period) const {
  if (ideal) return;
  if (!(control_period >= 0.0) || !std::isfinite(control_period))
    throw_invalid("control_period",
                  "expected a finite value > 0, got " + format_double(control_period));
  require_bits(encoder_bits, "sensors.encoder_bits");
  require_nonnegative(gyro_noise_density, "sensors.gyro_noise_density");
  require_below_nyquist(gyro_bandwidth_hz, control_period, "sensors.gyro_bandwidth_hz");
  require_below_nyquist(relative_rate_cutoff_hz, control_period, "sensors.relative_rate_cutoff_hz");
  require_nonnegative(lens_noise_rms, "sensors.lens_noise_rms");
  require_nonnegative(lens_resolution, "sensors.lens_resolution");
  require_below_nyquist(lens_rate_cutoff_hz, control_period, "sensors.lens_rate_cutoff_hz");
  if (computation_delay < 0 || computation_delay > 100)
    throw_invalid("sensors.computation_delay",
                  "expected 0 .. 100 control periods, got " + std::to_string(computation_delay));
  require_bits(dac_bits, "sensors.dac_bits");
}

SensorSettings ideal_sensors() {
  SensorSettings s;
  s.ideal = true;
  s.encoder_bits = 0;
  s.gyro_noise_density = 0.0;
  s.lens_noise_rms = 0.0;
  s.lens_resolution = 0.0;
  s.computation_delay = 0;
  s.dac_bits = 0;
  return s;
}

double MeasurementChannel::NormalStream::next() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  const auto [first, second] = standard_normal_pair(engine_);
  spare_ = second;
  has_spare_ = true;
  return first;
}

MeasurementChannel::MeasurementChannel(const SensorSettings& settings, double control_period)
    : settings_(settings),
      Ts_(control_period),
      gyro_noise_(substream_seed(settings.seed, kGyroStream)),
      lens_noise_(substream_seed(settings.seed, kLensStream)) {
  settings_.validate(control_period);
  if (settings_.ideal) return;
  if (settings_.encoder_bits > 0) encoder_step_ = kTwoPi / std::ldexp(1.0, settings_.encoder_bits);
  const double two_ts_b = 2.0 * Ts_ * settings_.gyro_bandwidth_hz;
  gyro_pole_ = (1.0 - two_ts_b) / (1.0 + two_ts_b);
  gyro_noise_sigma_ = settings_.gyro_noise_density / std::sqrt(2.0 * Ts_);
  relative_pole_ = std::exp(-kTwoPi * settings_.relative_rate_cutoff_hz * Ts_);
  lens_pole_ = std::exp(-kTwoPi * settings_.lens_rate_cutoff_hz * Ts_);
}

Measurements MeasurementChannel::measure(double theta, double omega, double base_angle,
                                         double base_rate, double eta, double eta_rate) {
  if (settings_.ideal) return {theta, omega, omega - base_rate, eta, eta_rate};
  const double encoder = quantize(theta - base_angle, encoder_step_);
  const double gyro_input = omega + gyro_noise_sigma_ * gyro_noise_.next();
  const double eta_measured =
      quantize(eta + settings_.lens_noise_rms * lens_noise_.next(), settings_.lens_resolution);
  if (!started_) {  // the sensors have been running at rest: filters at their inputs
    started_ = true;
    gyro_ = omega;
    encoder_previous_ = encoder;
    eta_previous_ = eta_measured;
  }
  gyro_ = gyro_pole_ * gyro_ + (1.0 - gyro_pole_) * gyro_input;
  const double encoder_rate = (encoder - encoder_previous_) / Ts_;
  base_rate_estimate_ =
      relative_pole_ * base_rate_estimate_ + (1.0 - relative_pole_) * (gyro_ - encoder_rate);
  eta_rate_estimate_ =
      lens_pole_ * eta_rate_estimate_ + (1.0 - lens_pole_) * (eta_measured - eta_previous_) / Ts_;
  encoder_previous_ = encoder;
  eta_previous_ = eta_measured;
  return {base_angle + encoder, gyro_, gyro_ - base_rate_estimate_, eta_measured,
          eta_rate_estimate_};
}

double MeasurementChannel::dac(double u, double limit) const {
  if (settings_.ideal || settings_.dac_bits == 0) return u;
  return quantize(u, 2.0 * limit / std::ldexp(1.0, settings_.dac_bits));
}

}  // namespace kestrel::dualstage
