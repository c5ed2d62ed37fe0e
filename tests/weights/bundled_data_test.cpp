// The bundled synthetic FRFs (data/frf/) agree with the truth models and noise model their
// README documents (docs/dualstage-model.md section 4), recomputed here independently of the
// generator.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "kestrel/lti/state_space.hpp"
#include "kestrel/weights/frf_readers.hpp"
#include "kestrel/weights/uncertainty.hpp"
#include "test_support.hpp"

namespace kestrel::weights {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kAverages = 20;

std::filesystem::path bundled(const std::string& name) {
  return std::filesystem::path(KESTREL_SOURCE_DIR) / "data" / "frf" / name;
}

Complex pair(Complex s, double fz, double fp, double zeta) {
  const double wz = 2 * kPi * fz, wp = 2 * kPi * fp;
  return (s * s / (wz * wz) + 2 * zeta * s / wz + 1.0) /
         (s * s / (wp * wp) + 2 * zeta * s / wp + 1.0);
}
Complex gimbal_nominal(Complex s) { return 2.0 / (s * (s + 1.2)); }
Complex gimbal_truth(Complex s) { return gimbal_nominal(s) * pair(s, 130, 180, 0.10); }
Complex msl_nominal(Complex s) {
  const double wf = 2 * kPi * 150;
  return 20.0 * 44.41 / (s * s + 2 * 0.7 * wf * s + wf * wf);
}
Complex msl_truth(Complex s) {
  return msl_nominal(s) * pair(s, 700, 900, 0.05) / (s / (2 * kPi * 2000) + 1.0) *
         std::exp(-0.3e-3 * s);
}

struct Plant {
  std::string name;
  Complex (*nominal)(Complex);
  Complex (*truth)(Complex);
  lti::StateSpace model;
};

std::vector<Plant> plants() {
  const double wf = 2 * kPi * 150;
  return {{"gimbal", &gimbal_nominal, &gimbal_truth,
           lti::StateSpace((Matrix(2, 2) << 0, 1, 0, -1.2).finished(),
                           (Matrix(2, 1) << 0, 2).finished(), (Matrix(1, 2) << 1, 0).finished(),
                           Matrix::Zero(1, 1))},
          {"msl", &msl_nominal, &msl_truth,
           lti::StateSpace((Matrix(2, 2) << 0, 1, -wf * wf, -2 * 0.7 * wf).finished(),
                           (Matrix(2, 1) << 0, 44.41).finished(),
                           (Matrix(1, 2) << 20, 0).finished(), Matrix::Zero(1, 1))}};
}

TEST(BundledFrf, RunsMatchTheTruthModelWithinTheirRandomError) {
  for (const Plant& plant : plants()) {
    std::vector<lti::FrequencyResponse> runs;
    double sum_normalized = 0;
    int count = 0;
    for (int run = 1; run <= 4; ++run) {
      const auto path = bundled(plant.name + "_run" + std::to_string(run) + ".csv");
      ASSERT_TRUE(std::filesystem::exists(path)) << path;
      const auto data = read_frf_csv(path);
      ASSERT_EQ(data.num_frequencies(), 300);
      ASSERT_TRUE(data.has_coherence());
      // 0.1 Hz .. 5 kHz, printed with 12 significant digits.
      EXPECT_NEAR(data.frequencies()(0), 2 * kPi * 0.1, 1e-12);
      EXPECT_NEAR(data.frequencies()(299), 2 * kPi * 5000, 1e-12 * 2 * kPi * 5000);
      for (Index k = 0; k < 300; ++k) {
        const Complex truth = plant.truth(Complex(0, data.frequencies()(k)));
        const double eps = frf_random_error(data.coherence()[k](0, 0), kAverages);
        const double normalized = std::abs(data.at(k)(0, 0) / truth - 1.0) / eps;
        // |n1 + j n2| with standard normal parts exceeds 6 with probability e^-18.
        EXPECT_LE(normalized, 6.0) << plant.name << " run " << run << " point " << k;
        sum_normalized += normalized * normalized;
        ++count;
      }
      runs.push_back(data);
    }
    // E|n1 + j n2|^2 = 2 with standard deviation 2: the mean of 1200 lies in 2 +- 5 * 0.058.
    EXPECT_NEAR(sum_normalized / count, 2.0, 0.3) << plant.name;
    // Additive radius about the nominal model: within the noise of |G_true - G_nom|.
    const auto r = uncertainty_radius(runs, plant.model);
    ASSERT_EQ(r.status, UncertaintyStatus::kOk);
    for (Index k = 0; k < 300; ++k) {
      const Complex s(0, r.frequencies(k));
      const double true_deviation = std::abs(plant.truth(s) - plant.nominal(s));
      double noise = 0;
      for (const auto& m : runs)
        noise = std::max(noise, 6 * frf_random_error(m.coherence()[k](0, 0), kAverages) *
                                    std::abs(plant.truth(s)));
      EXPECT_LE(std::abs(r.radius(k) - true_deviation), noise + 1e-12 * true_deviation)
          << plant.name << " " << k;
    }
  }
}

// data/frf/voice-coil/: five runs of the README's modal-sum table, recomputed here.
struct VoiceCoilMode {
  double f_hz, zeta, gain;
};
constexpr VoiceCoilMode kVoiceCoil[5][4] = {
    {{25.0, 0.080, 1}, {820, 0.015, 0.0040}, {2350, 0.0050, 0.0015}, {5600, 0.030, 0.00080}},
    {{25.3, 0.085, 1}, {836, 0.013, 0.0043}, {2310, 0.0060, 0.0014}, {5690, 0.026, 0.00090}},
    {{24.6, 0.074, 1}, {808, 0.018, 0.0037}, {2392, 0.0045, 0.0016}, {5510, 0.030, 0.00070}},
    {{25.5, 0.090, 1}, {829, 0.012, 0.0041}, {2371, 0.0055, 0.0013}, {5650, 0.028, 0.00085}},
    {{24.8, 0.078, 1}, {811, 0.016, 0.0039}, {2330, 0.0050, 0.0017}, {5540, 0.025, 0.00075}},
};

Complex voice_coil_mode(const VoiceCoilMode& m, Complex s) {
  const double w = 2 * kPi * m.f_hz;
  return m.gain * w * w / (s * s + 2 * m.zeta * w * s + w * w);
}

TEST(BundledFrf, VoiceCoilRunsMatchTheirModalTruthWithinTheirRandomError) {
  const auto nominal = read_frf_csv(bundled("voice-coil/run1.csv"));  // for the grid only
  ASSERT_EQ(nominal.num_frequencies(), 600);
  EXPECT_NEAR(nominal.frequencies()(0), 2 * kPi * 1.0, 1e-12);
  EXPECT_NEAR(nominal.frequencies()(599), 2 * kPi * 1e4, 1e-12 * 2 * kPi * 1e4);
  double sum_normalized = 0;
  int count = 0;
  std::vector<lti::FrequencyResponse> runs;
  for (int run = 1; run <= 5; ++run) {
    const auto data = read_frf_csv(bundled("voice-coil/run" + std::to_string(run) + ".csv"));
    ASSERT_EQ(data.num_frequencies(), 600);
    ASSERT_TRUE(data.has_coherence());
    for (Index k = 0; k < 600; ++k) {
      const Complex s(0, data.frequencies()(k));
      Complex truth = 0;
      for (const VoiceCoilMode& m : kVoiceCoil[run - 1]) truth += voice_coil_mode(m, s);
      truth *= std::exp(-40e-6 * s);
      const double eps = frf_random_error(data.coherence()[k](0, 0), kAverages);
      const double normalized = std::abs(data.at(k)(0, 0) / truth - 1.0) / eps;
      EXPECT_LE(normalized, 6.0) << "run " << run << " point " << k;
      sum_normalized += normalized * normalized;
      ++count;
    }
    runs.push_back(data);
  }
  // 3000 points: the mean of |n1 + j n2|^2 lies in 2 +- 5 * 2/sqrt(3000).
  EXPECT_NEAR(sum_normalized / count, 2.0, 0.19);
  // The nominal model is run 1's suspension mode: its response matches the table's mode 0.
  const auto model = io::read_model(bundled("voice-coil/nominal.json")).model;
  const auto r = uncertainty_radius(runs, model);
  ASSERT_EQ(r.status, UncertaintyStatus::kOk);
  const auto g = lti::frequency_response(model, r.frequencies);
  for (Index k = 0; k < 600; k += 37) {
    const Complex s(0, r.frequencies(k));
    EXPECT_NEAR(std::abs(g.at(k)(0, 0) / voice_coil_mode(kVoiceCoil[0][0], s) - 1.0), 0.0, 1e-12)
        << k;
  }
}

}  // namespace
}  // namespace kestrel::weights
