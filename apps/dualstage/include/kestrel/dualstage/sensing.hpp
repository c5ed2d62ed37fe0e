// The measurement channel between the truth plant and the controller: what the controller of
// docs/dualstage-model.md would read on hardware, and the DAC and computation delay on its way
// back (docs/dualstage-simulation.md, "Measurement channel").
//
// Per control period k (t = k Ts), from the truth state:
//   encoder      q_k   = Q(theta - theta_b, 2 pi / 2^encoder_bits)   relative angle, one turn
//   angle        theta_m = theta_b + q_k        (the carrier's attitude theta_b taken as exact)
//   gyro         g_k   = a_g g_{k-1} + (1 - a_g)(omega_k + n_k),  n_k ~ N(0, N^2 / (2 Ts)),
//                a_g = (1 - 2 Ts B) / (1 + 2 Ts B): the discrete first-order response whose
//                noise-equivalent bandwidth is exactly B, so the rate noise RMS is N sqrt(B)
//   base rate    wb^_k = a_r wb^_{k-1} + (1 - a_r)(g_k - (q_k - q_{k-1}) / Ts)
//   relative rate  qr'_m = g_k - wb^_k
//                (a complementary filter: the base rate is the gyro minus the differenced
//                encoder, low-passed; qr'_m = HPF(gyro) + LPF(differenced encoder))
//   lens         eta_m = Q(eta + m_k, resolution),  m_k ~ N(0, noise_rms^2)
//   lens rate    r_k = a_l r_{k-1} + (1 - a_l)(eta_m,k - eta_m,k-1) / Ts
// with a_r, a_l = exp(-2 pi f_c Ts) (f_c the -3 dB corner) and Q(x, s) = s round(x / s) (s = 0:
// exact). The voltages the controller computes at k are quantized by the DAC (step 2 limit /
// 2^dac_bits, after the clip) and applied from (k + computation_delay) Ts.
//
// Every random stream is seeded: the gyro and the lens sensor draw from their own SplitMix64
// streams started at mix(seed, stream), Gaussian by Box-Muller (no standard-library
// distribution), so a configuration gives the same samples on every run. ideal_sensors() is the
// exact state with no delay: the simulation then reproduces the channel-free loop bit for bit.
#pragma once

#include <cstdint>

#include "kestrel/base/random.hpp"
#include "kestrel/dualstage/controller.hpp"

namespace kestrel::dualstage {

struct SensorSettings {
  bool ideal = false;      // true: exact state, no DAC, no delay (the other fields unused)
  std::uint64_t seed = 1;  // of every noise stream
  int encoder_bits = 20;   // per turn of the relative angle; 0 = exact
  double gyro_noise_density = 5e-6;        // N [rad/s/sqrt(Hz)], one-sided (0.017 deg/sqrt(h))
  double gyro_bandwidth_hz = 1500.0;       // B, noise-equivalent (-3 dB corner ~ 2 B / pi)
  double relative_rate_cutoff_hz = 100.0;  // -3 dB corner of the base-rate estimate
  double lens_noise_rms = 1e-8;            // [m]
  double lens_resolution = 1.5e-8;         // [m] (16 bits over the 1 mm stroke); 0 = exact
  double lens_rate_cutoff_hz = 1000.0;     // -3 dB corner of the differenced lens position
  int computation_delay = 1;               // control periods between sampling and output
  int dac_bits = 16;                       // over [-limit, limit] of each amplifier; 0 = exact

  // Throws InvalidInput "sensors.<field>: expected ..., got ..."; with control_period > 0 the
  // bandwidths must also lie below the Nyquist frequency 1 / (2 Ts) (0: not checked, as in the
  // configuration, whose sample time the design checks first).
  void validate(double control_period) const;
};

// The exact state, no quantization, no delay.
SensorSettings ideal_sensors();

// One run's sensors and their filter states. Built per simulation; measure() once per period,
// in order.
class MeasurementChannel {
 public:
  // Validates the settings (InvalidInput).
  MeasurementChannel(const SensorSettings& settings, double control_period);

  // The controller's measurements of the truth state at one sampling instant.
  Measurements measure(double theta, double omega, double base_angle, double base_rate, double eta,
                       double eta_rate);

  // The voltage the DAC puts out for command u within [-limit, limit].
  double dac(double u, double limit) const;

  const SensorSettings& settings() const { return settings_; }
  double encoder_step() const { return encoder_step_; }  // [rad], 0 = exact

 private:
  class NormalStream {
   public:
    explicit NormalStream(std::uint64_t seed) : engine_(seed) {}
    double next();  // N(0, 1)

   private:
    SplitMix64 engine_;
    bool has_spare_ = false;
    double spare_ = 0.0;
  };

  SensorSettings settings_;
  double Ts_;
  double encoder_step_ = 0.0;
  double gyro_pole_ = 0.0, gyro_noise_sigma_ = 0.0;
  double relative_pole_ = 0.0, lens_pole_ = 0.0;
  NormalStream gyro_noise_, lens_noise_;
  bool started_ = false;
  double gyro_ = 0.0, base_rate_estimate_ = 0.0, encoder_previous_ = 0.0;
  double eta_previous_ = 0.0, eta_rate_estimate_ = 0.0;
};

}  // namespace kestrel::dualstage
