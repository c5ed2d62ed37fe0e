// Generates the bundled synthetic "measured" FRFs in data/frf/ (see data/frf/README.md).
//
// Truth models (docs/dualstage-model.md, sections 3 and 4):
//   gimbal  G_G(s) = 2/(s(s + 1.2)) P(s; 130 Hz, 180 Hz, 0.10)                       [rad/V]
//   MSL LOS G_M(s) = Ag Af/(s^2 + 2 df wf s + wf^2) P(s; 700 Hz, 900 Hz, 0.05)
//                    / (s/(2 pi 2000) + 1) e^{-0.3 ms s}                              [rad/V]
//   P(s; fz, fp, z) = (s^2/wz^2 + 2 z s/wz + 1)/(s^2/wp^2 + 2 z s/wp + 1),
// the nominal parts as the state-space models of data/models/{gimbal,msl}_nominal.json evaluated
// with lti::frequency_response, the unmodeled factors and the delay exactly in the frequency
// domain. Measurement model of an H1 estimate from n_avg = 20 averages: magnitude-squared
// coherence gamma^2 = SNR/(1 + SNR) with SNR(f) = SNR0 |F(jw)|^2 L(f) (F the unmodeled factor:
// dips at antiresonances; L a drift roll-off below f_lo and a sensor-noise roll-off above f_hi),
// and H_meas = H_true (1 + eps (n1 + j n2)), eps = sqrt(1 - gamma^2)/(|gamma| sqrt(2 n_avg))
// (Bendat-Piersol random error), n1, n2 standard normal from mt19937_64 with a fixed seed per run
// (Box-Muller written out here, so every standard library gives the same files).
//
// Second plant, voice-coil/ (data/frf/README.md "voice-coil"): a voice-coil tip-tilt actuator,
// angle per volt, as a modal sum with three lightly damped flexible modes and a delay,
//   G_r(s) = e^{-tau s} sum_{i=0..3} k_i w_i^2 / (s^2 + 2 zeta_i w_i s + w_i^2),
// mode 0 the suspension mode (the nominal model, nominal.json, with run 1's mode 0), modes 1-3
// the flexible ones; five runs r with the parameters of kVoiceCoilRuns (a fixed table: the spread
// of a batch of actuators), the same measurement model with |F| = |G_r| / sum_i |mode_i| (<= 1,
// dips at the antiresonances) and seeds 201-205.
//
// Third plant, flex-gimbal/ (data/frf/README.md "flex-gimbal"): a flexible single-axis gimbal,
// rigid body with bearing friction plus two flexible modes and a 0.4 ms delay, five runs with a
// parameter spread (kFlexGimbalRuns), seeds 301-305; no nominal model: the loop recipe
// identifies it from the runs.
//
// Usage: kestrel_generate_frf <output directory>   (writes gimbal_run{1..4}.csv, msl_run{1..4}.csv
//        voice-coil/run{1..5}.csv, voice-coil/nominal.json and flex-gimbal/run{1..5}.csv)
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <random>
#include <string>

#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/state_space.hpp"

namespace {

using kestrel::Complex;
using kestrel::Matrix;
using kestrel::Vector;
constexpr double kPi = std::numbers::pi;

constexpr int kPoints = 300;
constexpr double kFirstHz = 0.1, kLastHz = 5000.0;
constexpr int kRuns = 4;
constexpr int kAverages = 20;

Complex resonance_pair(Complex s, double fz, double fp, double zeta) {
  const double wz = 2 * kPi * fz, wp = 2 * kPi * fp;
  return (s * s / (wz * wz) + 2 * zeta * s / wz + 1.0) /
         (s * s / (wp * wp) + 2 * zeta * s / wp + 1.0);
}

struct Plant {
  std::string name, description;
  kestrel::lti::StateSpace nominal;
  Complex (*unmodeled)(Complex s);
  double snr0, f_lo, f_hi;
  unsigned seed0;
};

Complex gimbal_unmodeled(Complex s) { return resonance_pair(s, 130.0, 180.0, 0.10); }
Complex msl_unmodeled(Complex s) {
  return resonance_pair(s, 700.0, 900.0, 0.05) / (s / (2 * kPi * 2000.0) + 1.0) *
         std::exp(-0.3e-3 * s);
}

double standard_normal(std::mt19937_64& rng, double& spare, bool& has_spare) {
  if (has_spare) {
    has_spare = false;
    return spare;
  }
  // Box-Muller on 53-bit uniforms in (0, 1].
  const double u1 = (static_cast<double>(rng() >> 11) + 1.0) * 0x1.0p-53;
  const double u2 = static_cast<double>(rng() >> 11) * 0x1.0p-53;
  const double r = std::sqrt(-2.0 * std::log(u1));
  spare = r * std::sin(2 * kPi * u2);
  has_spare = true;
  return r * std::cos(2 * kPi * u2);
}

void write_runs(const Plant& plant, const std::filesystem::path& directory) {
  Vector f(kPoints);
  for (int k = 0; k < kPoints; ++k)
    f(k) = kFirstHz * std::pow(kLastHz / kFirstHz, static_cast<double>(k) / (kPoints - 1));
  const Vector w = 2 * kPi * f;
  const auto nominal = kestrel::lti::frequency_response(plant.nominal, w);
  for (int run = 1; run <= kRuns; ++run) {
    std::mt19937_64 rng(plant.seed0 + static_cast<unsigned>(run));
    double spare = 0;
    bool has_spare = false;
    const auto path = directory / (plant.name + "_run" + std::to_string(run) + ".csv");
    std::ofstream out(path);
    out << "# SYNTHETIC data, not a measurement: " << plant.description << ", run " << run << " of "
        << kRuns << "\n"
        << "# truth = nominal x unmodeled factors (docs/dualstage-model.md section 4); H1 "
           "estimate, "
        << kAverages << " averages, seed " << plant.seed0 + run << "\n"
        << "# generated by kestrel_generate_frf (data/synthetic/generate_frf.cpp); coherence "
           "is magnitude-squared\n"
        << "freq_hz,re,im,coherence\n";
    for (int k = 0; k < kPoints; ++k) {
      const Complex s(0.0, w(k));
      const Complex factor = plant.unmodeled(s);
      const Complex truth = nominal.at(k)(0, 0) * factor;
      const double x_lo = f(k) / plant.f_lo, x_hi = f(k) / plant.f_hi;
      const double snr =
          plant.snr0 * std::norm(factor) * (x_lo * x_lo / (1 + x_lo * x_lo)) / (1 + x_hi * x_hi);
      const double gamma2 = snr / (1.0 + snr);
      const double eps = std::sqrt((1.0 - gamma2) / (gamma2 * 2.0 * kAverages));
      const double n1 = standard_normal(rng, spare, has_spare);
      const double n2 = standard_normal(rng, spare, has_spare);
      const Complex measured = truth * Complex(1.0 + eps * n1, eps * n2);
      char line[160];
      std::snprintf(line, sizeof line, "%.12g,%.12g,%.12g,%.6f\n", f(k), measured.real(),
                    measured.imag(), gamma2);
      out << line;
    }
    if (!out) throw std::runtime_error("cannot write " + path.string());
    std::cout << path.string() << "\n";
  }
}

// ---------------------------------------------------------------------------------------------
// The voice-coil tip-tilt actuator (see the file comment).
constexpr int kVoiceCoilPoints = 600;
constexpr double kVoiceCoilFirstHz = 1.0, kVoiceCoilLastHz = 10000.0;
constexpr double kVoiceCoilDelay = 40e-6;  // s: amplifier, sensor and DAQ latency
constexpr double kVoiceCoilSnr0 = 1000.0, kVoiceCoilFlo = 2.0, kVoiceCoilFhi = 6000.0;
constexpr unsigned kVoiceCoilSeed0 = 200;

struct Mode {
  double f_hz, zeta, gain;  // k w^2 / (s^2 + 2 zeta w s + w^2): DC gain k [mrad/V]
};
struct VoiceCoilRun {
  Mode modes[4];  // suspension, flexible 1, 2, 3
};
constexpr VoiceCoilRun kVoiceCoilRuns[5] = {
    {{{25.0, 0.080, 1.0}, {820.0, 0.015, 0.0040}, {2350.0, 0.0050, 0.0015}, {5600.0, 0.030, 0.00080}}},
    {{{25.3, 0.085, 1.0}, {836.0, 0.013, 0.0043}, {2310.0, 0.0060, 0.0014}, {5690.0, 0.026, 0.00090}}},
    {{{24.6, 0.074, 1.0}, {808.0, 0.018, 0.0037}, {2392.0, 0.0045, 0.0016}, {5510.0, 0.030, 0.00070}}},
    {{{25.5, 0.090, 1.0}, {829.0, 0.012, 0.0041}, {2371.0, 0.0055, 0.0013}, {5650.0, 0.028, 0.00085}}},
    {{{24.8, 0.078, 1.0}, {811.0, 0.016, 0.0039}, {2330.0, 0.0050, 0.0017}, {5540.0, 0.025, 0.00075}}},
};

Complex mode_response(const Mode& m, Complex s) {
  const double w = 2 * kPi * m.f_hz;
  return m.gain * w * w / (s * s + 2 * m.zeta * w * s + w * w);
}

Complex voice_coil_truth(const VoiceCoilRun& run, Complex s) {
  Complex sum = 0.0;
  for (const Mode& m : run.modes) sum += mode_response(m, s);
  return sum * std::exp(-kVoiceCoilDelay * s);
}

// Run 1's suspension mode, x = [angle, angle rate].
kestrel::lti::StateSpace voice_coil_nominal() {
  const Mode& m = kVoiceCoilRuns[0].modes[0];
  const double w = 2 * kPi * m.f_hz;
  Matrix A(2, 2), B(2, 1), C(1, 2);
  A << 0.0, 1.0, -w * w, -2 * m.zeta * w;
  B << 0.0, m.gain * w * w;
  C << 1.0, 0.0;
  return kestrel::lti::StateSpace(A, B, C, Matrix::Zero(1, 1), 0.0, {"u"}, {"angle"});
}

void write_voice_coil(const std::filesystem::path& directory) {
  std::filesystem::create_directories(directory);
  const kestrel::lti::StateSpace nominal_model = voice_coil_nominal();
  kestrel::io::write_model(directory / "nominal.json", nominal_model);
  std::cout << (directory / "nominal.json").string() << "\n";
  Vector f(kVoiceCoilPoints);
  for (int k = 0; k < kVoiceCoilPoints; ++k)
    f(k) = kVoiceCoilFirstHz * std::pow(kVoiceCoilLastHz / kVoiceCoilFirstHz,
                                        static_cast<double>(k) / (kVoiceCoilPoints - 1));
  const Vector w = 2 * kPi * f;
  for (int run = 1; run <= 5; ++run) {
    const VoiceCoilRun& truth_run = kVoiceCoilRuns[run - 1];
    std::mt19937_64 rng(kVoiceCoilSeed0 + static_cast<unsigned>(run));
    double spare = 0;
    bool has_spare = false;
    const auto path = directory / ("run" + std::to_string(run) + ".csv");
    std::ofstream out(path);
    out << "# SYNTHETIC data, not a measurement: voice-coil tip-tilt actuator angle/u [mrad/V], run "
        << run << " of 5\n"
        << "# truth = modal sum of data/frf/README.md (voice-coil, run " << run
        << " parameters), delay 40 us; H1 estimate, " << kAverages << " averages, seed "
        << kVoiceCoilSeed0 + run << "\n"
        << "# generated by kestrel_generate_frf (data/synthetic/generate_frf.cpp); coherence "
           "is magnitude-squared\n"
        << "freq_hz,re,im,coherence\n";
    for (int k = 0; k < kVoiceCoilPoints; ++k) {
      const Complex s(0.0, w(k));
      const Complex truth = voice_coil_truth(truth_run, s);
      // |G_r| over the sum of its modes' magnitudes: <= 1, dips where the modes cancel.
      double modes = 0.0;
      for (const Mode& m : truth_run.modes) modes += std::abs(mode_response(m, s));
      const double cancellation = std::abs(truth) / modes;
      const double x_lo = f(k) / kVoiceCoilFlo, x_hi = f(k) / kVoiceCoilFhi;
      const double snr = kVoiceCoilSnr0 * cancellation * cancellation *
                         (x_lo * x_lo / (1 + x_lo * x_lo)) / (1 + x_hi * x_hi);
      const double gamma2 = snr / (1.0 + snr);
      const double eps = std::sqrt((1.0 - gamma2) / (gamma2 * 2.0 * kAverages));
      const double n1 = standard_normal(rng, spare, has_spare);
      const double n2 = standard_normal(rng, spare, has_spare);
      const Complex measured = truth * Complex(1.0 + eps * n1, eps * n2);
      char line[160];
      std::snprintf(line, sizeof line, "%.12g,%.12g,%.12g,%.6f\n", f(k), measured.real(),
                    measured.imag(), gamma2);
      out << line;
    }
    if (!out) throw std::runtime_error("cannot write " + path.string());
    std::cout << path.string() << "\n";
  }
}

// ---------------------------------------------------------------------------------------------
// The flexible single-axis gimbal (data/frf/README.md "flex-gimbal"): a rigid body with
// bearing friction and two flexible modes, angle per volt [rad/V],
//   G_r(s) = e^{-tau s} (k0 / (s (s + a))
//                        + sum_{i=1,2} k_i w_i^2 / (s^2 + 2 zeta_i w_i s + w_i^2)),
// five runs with the parameter spread of kFlexGimbalRuns, the measurement model above with
// |F| = |G_r| / (|rigid| + sum_i |mode_i|) and seeds 301-305.
constexpr int kFlexGimbalPoints = 400;
constexpr double kFlexGimbalFirstHz = 0.2, kFlexGimbalLastHz = 1000.0;
constexpr double kFlexGimbalDelay = 0.4e-3;  // s: encoder, bus and amplifier latency
constexpr double kFlexGimbalSnr0 = 1000.0, kFlexGimbalFlo = 0.5, kFlexGimbalFhi = 600.0;
constexpr unsigned kFlexGimbalSeed0 = 300;

struct FlexGimbalRun {
  double rigid_gain, friction_hz;  // k0 [rad/(V s^2)], a = 2 pi friction_hz
  Mode modes[2];
};
constexpr FlexGimbalRun kFlexGimbalRuns[5] = {
    {50.0, 0.80, {{85.0, 0.020, 2.00e-5}, {230.0, 0.010, 4.0e-6}}},
    {51.5, 0.88, {{87.5, 0.017, 2.10e-5}, {236.0, 0.012, 3.8e-6}}},
    {48.8, 0.72, {{82.9, 0.024, 1.90e-5}, {224.0, 0.008, 4.3e-6}}},
    {50.7, 0.84, {{86.2, 0.019, 2.05e-5}, {233.0, 0.011, 4.1e-6}}},
    {49.3, 0.76, {{83.6, 0.022, 1.95e-5}, {227.0, 0.009, 3.9e-6}}},
};

Complex flex_gimbal_rigid(const FlexGimbalRun& run, Complex s) {
  return run.rigid_gain / (s * (s + 2 * kPi * run.friction_hz));
}

void write_flex_gimbal(const std::filesystem::path& directory) {
  std::filesystem::create_directories(directory);
  for (int run = 1; run <= 5; ++run) {
    const FlexGimbalRun& truth_run = kFlexGimbalRuns[run - 1];
    std::mt19937_64 rng(kFlexGimbalSeed0 + static_cast<unsigned>(run));
    double spare = 0;
    bool has_spare = false;
    const auto path = directory / ("run" + std::to_string(run) + ".csv");
    std::ofstream out(path);
    out << "# SYNTHETIC data, not a measurement: flexible single-axis gimbal angle/u [rad/V], run "
        << run << " of 5\n"
        << "# truth = rigid body + 2 flexible modes of data/frf/README.md (flex-gimbal, run " << run
        << " parameters), delay 0.4 ms; H1 estimate, " << kAverages << " averages, seed "
        << kFlexGimbalSeed0 + run << "\n"
        << "# generated by kestrel_generate_frf (data/synthetic/generate_frf.cpp); coherence "
           "is magnitude-squared\n"
        << "freq_hz,re,im,coherence\n";
    for (int k = 0; k < kFlexGimbalPoints; ++k) {
      const double f =
          kFlexGimbalFirstHz * std::pow(kFlexGimbalLastHz / kFlexGimbalFirstHz,
                                        static_cast<double>(k) / (kFlexGimbalPoints - 1));
      const Complex s(0.0, 2 * kPi * f);
      Complex sum = flex_gimbal_rigid(truth_run, s);
      double parts = std::abs(sum);
      for (const Mode& m : truth_run.modes) {
        sum += mode_response(m, s);
        parts += std::abs(mode_response(m, s));
      }
      const Complex truth = sum * std::exp(-kFlexGimbalDelay * s);
      const double cancellation = std::abs(sum) / parts;
      const double x_lo = f / kFlexGimbalFlo, x_hi = f / kFlexGimbalFhi;
      const double snr = kFlexGimbalSnr0 * cancellation * cancellation *
                         (x_lo * x_lo / (1 + x_lo * x_lo)) / (1 + x_hi * x_hi);
      const double gamma2 = snr / (1.0 + snr);
      const double eps = std::sqrt((1.0 - gamma2) / (gamma2 * 2.0 * kAverages));
      const double n1 = standard_normal(rng, spare, has_spare);
      const double n2 = standard_normal(rng, spare, has_spare);
      const Complex measured = truth * Complex(1.0 + eps * n1, eps * n2);
      char line[160];
      std::snprintf(line, sizeof line, "%.12g,%.12g,%.12g,%.6f\n", f, measured.real(),
                    measured.imag(), gamma2);
      out << line;
    }
    if (!out) throw std::runtime_error("cannot write " + path.string());
    std::cout << path.string() << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: kestrel_generate_frf <output directory>\n";
    return 2;
  }
  try {
    const std::filesystem::path directory = argv[1];
    std::filesystem::create_directories(directory);
    // data/models/gimbal_nominal.json: x = [theta, omega], G = 2/(s(s + 1.2)).
    Matrix Ag(2, 2), Bg(2, 1), Cg(1, 2);
    Ag << 0.0, 1.0, 0.0, -1.2;
    Bg << 0.0, 2.0;
    Cg << 1.0, 0.0;
    // data/models/msl_nominal.json: x = [eta, eta_dot], LOS = Ag Af/(s^2 + 2 df wf s + wf^2).
    const double wf = 2 * kPi * 150.0, df = 0.7;
    Matrix Am(2, 2), Bm(2, 1), Cm(1, 2);
    Am << 0.0, 1.0, -wf * wf, -2 * df * wf;
    Bm << 0.0, 44.41;
    Cm << 20.0, 0.0;
    const Matrix D = Matrix::Zero(1, 1);
    const Plant gimbal{"gimbal",
                       "gimbal theta/umy [rad/V]",
                       kestrel::lti::StateSpace(Ag, Bg, Cg, D),
                       &gimbal_unmodeled,
                       300.0,
                       0.3,
                       1500.0,
                       0};
    const Plant msl{"msl",
                    "micro-scan lens LOS theta_f/uf [rad/V]",
                    kestrel::lti::StateSpace(Am, Bm, Cm, D),
                    &msl_unmodeled,
                    300.0,
                    0.3,
                    1500.0,
                    100};
    write_runs(gimbal, directory);
    write_runs(msl, directory);
    write_voice_coil(directory / "voice-coil");
    write_flex_gimbal(directory / "flex-gimbal");
  } catch (const std::exception& e) {
    std::cerr << "kestrel_generate_frf: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
