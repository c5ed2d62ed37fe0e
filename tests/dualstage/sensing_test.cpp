// The measurement channel (sensing.hpp): each sensor does what its settings say (encoder step,
// gyro and lens noise RMS, the complementary relative-rate estimate), every stream is seeded,
// and the ideal channel leaves the simulation bit for bit as it was before the channel existed.
#include "kestrel/dualstage/sensing.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "dualstage_fixture.hpp"
#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/simulation.hpp"
#include "kestrel/dualstage/simulation_io.hpp"

namespace kestrel::dualstage {
namespace {

using testing::dualstage_design;
using testing::expect_invalid;

constexpr double kTs = 1e-4;

// Every effect off except the ones a test switches on.
SensorSettings quiet_sensors() {
  SensorSettings s;
  s.encoder_bits = 0;
  s.gyro_noise_density = 0.0;
  s.gyro_bandwidth_hz = 0.5 / kTs;
  s.lens_noise_rms = 0.0;
  s.lens_resolution = 0.0;
  s.computation_delay = 0;
  s.dac_bits = 0;
  return s;
}

double rms(const std::vector<double>& x) {
  double sum = 0.0;
  for (double v : x) sum += v * v;
  return std::sqrt(sum / static_cast<double>(x.size()));
}

TEST(MeasurementChannel, EncoderStepIsTheConfiguredResolution) {
  SensorSettings s = quiet_sensors();
  s.encoder_bits = 12;
  MeasurementChannel channel(s, kTs);
  const double step = 2.0 * std::numbers::pi / 4096.0;
  EXPECT_EQ(channel.encoder_step(), step);
  // A slow ramp of the relative angle over 50 counts, the base moving too: the reading minus the
  // base angle is always a whole number of counts, within half a count of the truth, and every
  // count is visited.
  int previous_count = 0, steps_seen = 0;
  for (int k = 0; k < 5000; ++k) {
    const double base = 0.01 * std::sin(0.001 * k);
    const double relative = 50.0 * step * k / 5000.0;
    const Measurements y = channel.measure(base + relative, 0.0, base, 0.0, 0.0, 0.0);
    const double counts = (y.theta - base) / step;
    ASSERT_NEAR(counts, std::round(counts), 1e-6) << k;
    ASSERT_LE(std::abs(y.theta - base - relative), 0.5 * step * (1 + 1e-9)) << k;
    const int count = static_cast<int>(std::lround(counts));
    if (count != previous_count) {
      EXPECT_EQ(count - previous_count, 1) << k;
      ++steps_seen;
    }
    previous_count = count;
  }
  EXPECT_EQ(steps_seen, 50);
}

// The gyro's noise-equivalent bandwidth is B by construction, so its rate noise RMS is N sqrt(B);
// 2e5 samples of the AR(1) at B = 500 Hz (correlation time ~ 1/(2B)) pin it to about 0.5 %.
TEST(MeasurementChannel, GyroNoiseRmsIsDensityTimesSqrtBandwidth) {
  for (double bandwidth : {500.0, 0.5 / kTs}) {
    SensorSettings s = quiet_sensors();
    s.gyro_noise_density = 1e-4;
    s.gyro_bandwidth_hz = bandwidth;
    s.seed = 7;
    MeasurementChannel channel(s, kTs);
    std::vector<double> rate;
    double mean = 0.0;
    for (int k = 0; k < 200000; ++k) {
      rate.push_back(channel.measure(0.0, 0.0, 0.0, 0.0, 0.0, 0.0).omega);
      mean += rate.back() / 200000.0;
    }
    const double expected = 1e-4 * std::sqrt(bandwidth);
    EXPECT_NEAR(rms(rate), expected, 0.02 * expected) << bandwidth;
    EXPECT_NEAR(mean, 0.0, 0.02 * expected) << bandwidth;
  }
}

TEST(MeasurementChannel, GyroPassesAConstantRateAndLagsByItsBandwidth) {
  SensorSettings s = quiet_sensors();
  s.gyro_bandwidth_hz = 500.0;
  MeasurementChannel channel(s, kTs);
  // Started at rest at 0.3 rad/s, a constant rate reads exactly.
  for (int k = 0; k < 100; ++k)
    EXPECT_DOUBLE_EQ(channel.measure(0.0, 0.3, 0.0, 0.0, 0.0, 0.0).omega, 0.3);
  // A step to 0.4 rad/s: first sample (1 - a) of the way, a = (1 - 2 Ts B)/(1 + 2 Ts B) = 0.8182.
  const double a = (1.0 - 2.0 * kTs * 500.0) / (1.0 + 2.0 * kTs * 500.0);
  EXPECT_NEAR(channel.measure(0.0, 0.4, 0.0, 0.0, 0.0, 0.0).omega, 0.3 + 0.1 * (1.0 - a), 1e-15);
}

TEST(MeasurementChannel, LensSensorNoiseAndResolution) {
  SensorSettings s = quiet_sensors();
  s.lens_noise_rms = 2e-8;
  MeasurementChannel noisy(s, kTs);
  std::vector<double> eta;
  for (int k = 0; k < 100000; ++k) eta.push_back(noisy.measure(0, 0, 0, 0, 1e-5, 0).eta - 1e-5);
  EXPECT_NEAR(rms(eta), 2e-8, 0.02 * 2e-8);  // white: 1e5 samples, 0.2 % standard error

  s.lens_resolution = 1e-7;
  MeasurementChannel quantized(s, kTs);
  for (int k = 0; k < 1000; ++k) {
    const double y = quantized.measure(0, 0, 0, 0, 3.33e-6, 0).eta;
    ASSERT_NEAR(y / 1e-7, std::round(y / 1e-7), 1e-6);
    ASSERT_LE(std::abs(y - 3.33e-6), 0.5e-7 + 2e-8 * 6);  // half a step plus 6 sigma of noise
  }
}

// The complementary filter: base rate = gyro - differenced encoder, low-passed; relative rate =
// gyro - base rate. With a constant relative rate c and base rate wb both settle on the truth.
TEST(MeasurementChannel, RelativeAndLensRatesSettleOnTheTruth) {
  SensorSettings s = quiet_sensors();
  s.relative_rate_cutoff_hz = 100.0;
  s.lens_rate_cutoff_hz = 1000.0;
  MeasurementChannel channel(s, kTs);
  const double c = 0.05, wb = -0.4, eta_rate = 2e-4;
  Measurements y;
  for (int k = 0; k < 2000; ++k) {
    const double t = k * kTs;
    y = channel.measure(wb * t + c * t, wb + c, wb * t, wb, eta_rate * t, eta_rate);
  }
  EXPECT_NEAR(y.relative_rate, c, 1e-9);
  EXPECT_NEAR(y.eta_rate, eta_rate, 1e-12);
}

TEST(MeasurementChannel, DacStepIsTwiceTheLimitOverTwoToTheBits) {
  SensorSettings s = quiet_sensors();
  s.dac_bits = 8;
  const MeasurementChannel channel(s, kTs);
  const double step = 48.0 / 256.0;
  EXPECT_EQ(channel.dac(1.0, 24.0), step * std::round(1.0 / step));
  EXPECT_EQ(channel.dac(-24.0, 24.0), -24.0);
  EXPECT_EQ(MeasurementChannel(ideal_sensors(), kTs).dac(1.0 / 3.0, 24.0), 1.0 / 3.0);
}

TEST(MeasurementChannel, BadSettingsNameTheirField) {
  SensorSettings s;
  s.gyro_bandwidth_hz = 6000.0;
  expect_invalid([&] { MeasurementChannel(s, kTs); },
                 "sensors.gyro_bandwidth_hz: expected in (0, 5000]");
  s = SensorSettings{};
  s.encoder_bits = -1;
  expect_invalid([&] { s.validate(kTs); }, "sensors.encoder_bits");
  s = SensorSettings{};
  s.lens_noise_rms = -1e-9;
  expect_invalid([&] { s.validate(kTs); }, "sensors.lens_noise_rms: expected a finite value >= 0");
  s = SensorSettings{};
  s.computation_delay = -1;
  expect_invalid([&] { s.validate(kTs); }, "sensors.computation_delay");
}

Scenario short_case2(const SensorSettings& sensors) {
  Scenario scenario = make_scenario(CaseId::case2, dualstage_design().nominal, 0.7);
  scenario.sensors = sensors;
  return scenario;
}

TEST(MeasurementChannel, SameSeedSameBytesOtherSeedOtherNoise) {
  const ControllerModel model = make_controller(dualstage_design());
  const SensorSettings realistic;
  const SimulationResult a = simulate(model, short_case2(realistic));
  const SimulationResult b = simulate(model, short_case2(realistic));
  EXPECT_EQ(series_csv(a), series_csv(b));
  EXPECT_EQ(metrics_to_json(a.metrics).dump(), metrics_to_json(b.metrics).dump());
  SensorSettings other = realistic;
  other.seed = 2;
  const SimulationResult c = simulate(model, short_case2(other));
  EXPECT_NE(series_csv(a), series_csv(c));
  EXPECT_NE(a.metrics.max_error_deg, c.metrics.max_error_deg);
}

// The section 7 design, Case 2 for 1.5 s with ideal sensing: the numbers the simulation gave
// before the measurement channel existed (Kestrel ca9b47d, `kestrel dualstage simulate --case 2
// --duration 1.5` on reconstruction.json), to the last bit.
TEST(MeasurementChannel, IdealChannelReproducesTheChannelFreeLoopBitForBit) {
  const ControllerModel model = make_controller(dualstage_design());
  Scenario scenario = make_scenario(CaseId::case2, dualstage_design().nominal, 1.5);
  ASSERT_TRUE(scenario.sensors.ideal);  // the library default
  const SimulationMetrics m = simulate(model, scenario).metrics;
  EXPECT_EQ(m.max_error_deg, 0x1.da8105741e91bp-15);
  EXPECT_EQ(m.rms_error_deg, 0x1.bb91786407dc7p-17);
  EXPECT_EQ(m.max_umy, 0x1.6356f7817e5d8p+1);
}

// The realistic default against ideal sensing: the channel costs accuracy (Case 2 AH error
// grows by more than the encoder's half count, 1.7e-4 deg) but the loop stays stable with its
// one-period delay and nothing saturates.
TEST(MeasurementChannel, RealisticDefaultsDegradeButKeepTheLoop) {
  const ControllerModel model = make_controller(dualstage_design());
  const SimulationMetrics ideal = simulate(model, short_case2(ideal_sensors())).metrics;
  const SimulationMetrics sensed = simulate(model, short_case2(SensorSettings{})).metrics;
  EXPECT_FALSE(sensed.diverged);
  EXPECT_EQ(sensed.umy_saturated_fraction, 0.0);
  EXPECT_GT(sensed.max_error_deg, ideal.max_error_deg + 0.5 * 360.0 / std::ldexp(1.0, 20));
  EXPECT_LT(sensed.max_error_deg, 0.011);
}

TEST(SensorConfig, KeysAreReadAndUnknownOnesRejected) {
  const nlohmann::json document = {{"weights", {{"source", "biquad"}}},
                                   {"sensors",
                                    {{"encoder_bits", 18},
                                     {"gyro_noise_density", 1e-5},
                                     {"seed", 9},
                                     {"computation_delay", 2}}}};
  const DesignConfig config = config_from_json(document, KESTREL_SOURCE_DIR);
  EXPECT_EQ(config.sensors.encoder_bits, 18);
  EXPECT_EQ(config.sensors.gyro_noise_density, 1e-5);
  EXPECT_EQ(config.sensors.seed, 9u);
  EXPECT_EQ(config.sensors.computation_delay, 2);
  EXPECT_EQ(config.sensors.dac_bits, SensorSettings{}.dac_bits);  // default kept
  EXPECT_FALSE(config.sensors.ideal);
  const nlohmann::json round_trip = config_to_json(config);
  EXPECT_EQ(round_trip["sensors"]["encoder_bits"], 18);

  nlohmann::json bad = document;
  bad["sensors"]["gyro_arw"] = 1.0;
  expect_invalid([&] { config_from_json(bad, KESTREL_SOURCE_DIR); },
                 "sensors.gyro_arw: unknown field");
  bad = document;
  bad["sensors"]["lens_rate_cutoff_hz"] = -1.0;
  expect_invalid([&] { config_from_json(bad, KESTREL_SOURCE_DIR); },
                 "sensors.lens_rate_cutoff_hz: expected a finite value > 0");
  bad = document;
  bad["sensors"]["seed"] = -3;
  expect_invalid([&] { config_from_json(bad, KESTREL_SOURCE_DIR); },
                 "sensors.seed: expected an integer >= 0");
  bad = document;
  bad["sensors"]["ideal"] = "yes";
  expect_invalid([&] { config_from_json(bad, KESTREL_SOURCE_DIR); },
                 "sensors.ideal: expected true or false");
}

}  // namespace
}  // namespace kestrel::dualstage
