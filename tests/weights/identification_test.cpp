// Identification of a nominal model from FRFs (vector fitting): recovery of known systems
// (poles, response, delay, order), noisy data with honest errors, several runs, bad input.
#include "kestrel/weights/identification.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/frequency_response.hpp"
#include "three_mode_plant.hpp"
#include "kestrel/lti/gramians.hpp"

namespace kestrel::weights {
namespace {

using testing::three_modes;  // tests/support/three_mode_plant.hpp

// Poles with Im >= 0, sorted by modulus.
std::vector<Complex> upper_poles(const ComplexVector& p) {
  std::vector<Complex> upper;
  for (Index i = 0; i < p.size(); ++i)
    if (p(i).imag() >= 0.0) upper.push_back(p(i));
  std::sort(upper.begin(), upper.end(),
            [](const Complex& a, const Complex& b) { return std::abs(a) < std::abs(b); });
  return upper;
}

// The system's response on w, times e^{-jw tau}, each point times (1 + noise (n1 + j n2) / sqrt 2)
// with n1, n2 standard normal from `seed` (noise = 0: exact data).
lti::FrequencyResponse measure(const lti::StateSpace& sys, const Vector& w, double tau = 0.0,
                               double noise = 0.0, unsigned seed = 1) {
  const lti::FrequencyResponse exact = lti::frequency_response(sys, w);
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  std::vector<ComplexMatrix> h;
  for (Index k = 0; k < w.size(); ++k) {
    const Complex e(normal(rng), normal(rng));
    const Complex factor = noise > 0.0 ? 1.0 + noise * e / std::sqrt(2.0) : Complex(1.0);
    h.push_back(exact.at(k) * std::polar(1.0, -w(k) * tau) * factor);
  }
  return lti::FrequencyResponse(w, h);
}

// max_k |G(jw_k) - G_ref(jw_k)| / |G_ref(jw_k)|.
double max_relative_difference(const lti::StateSpace& g, const lti::StateSpace& reference,
                               const Vector& w) {
  const lti::FrequencyResponse a = lti::frequency_response(g, w);
  const lti::FrequencyResponse b = lti::frequency_response(reference, w);
  double worst = 0.0;
  for (Index k = 0; k < w.size(); ++k)
    worst = std::max(worst, std::abs(a.at(k)(0, 0) - b.at(k)(0, 0)) / std::abs(b.at(k)(0, 0)));
  return worst;
}

const Vector kGrid = lti::log_frequency_grid(1.0, 1e4, 400);

TEST(Identification, NoiseFreeSixthOrderIsRecovered) {
  const lti::StateSpace truth = three_modes();
  IdentificationOptions options;
  options.order = 6;
  const IdentificationResult r = identify_model({measure(truth, kGrid)}, options);
  EXPECT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.model.num_states(), 6);
  EXPECT_TRUE(lti::is_stable(r.model));
  const std::vector<Complex> expected = upper_poles(lti::poles(truth));
  const std::vector<Complex> found = upper_poles(lti::poles(r.model));
  ASSERT_EQ(found.size(), 3u);
  ASSERT_EQ(r.poles.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(found[i] - expected[i]) / std::abs(expected[i]), 1e-6) << i;
    // The report's poles are the model's.
    EXPECT_LT(std::abs(r.poles[i].pole - expected[i]) / std::abs(expected[i]), 1e-6) << i;
    EXPECT_NEAR(r.poles[i].frequency_hz, std::abs(expected[i]) / (2 * std::numbers::pi),
                1e-6 * r.poles[i].frequency_hz);
  }
  EXPECT_NEAR(r.poles[1].damping, 0.01, 1e-8);
  // The response on the grid and between its points (a grid the fit never saw).
  EXPECT_LT(max_relative_difference(r.model, truth, kGrid), 1e-8);
  EXPECT_LT(max_relative_difference(r.model, truth, lti::log_frequency_grid(1.3, 9e3, 977)), 1e-8);
  EXPECT_LT(r.fit.rms_relative_error, 1e-9);
  // Balanced: both Gramians equal the diagonal of the Hankel singular values.
  EXPECT_TRUE(r.balanced);
  const lti::GramianResult wc = lti::gramian(r.model, lti::GramianType::controllability);
  const lti::GramianResult wo = lti::gramian(r.model, lti::GramianType::observability);
  const Vector hsv = lti::hankel_singular_values(truth).values;
  EXPECT_LT((wc.W - Matrix(hsv.asDiagonal())).norm(), 1e-8 * hsv(0));
  EXPECT_LT((wo.W - Matrix(hsv.asDiagonal())).norm(), 1e-8 * hsv(0));
}

TEST(Identification, StrictlyProperChoiceGivesZeroDirectTerm) {
  IdentificationOptions options;
  options.order = 6;
  options.direct_term = DirectTerm::kZero;
  const IdentificationResult r = identify_model({measure(three_modes(), kGrid)}, options);
  EXPECT_EQ(r.model.D()(0, 0), 0.0);
  EXPECT_LT(max_relative_difference(r.model, three_modes(), kGrid), 1e-8);
}

TEST(Identification, AutomaticOrderPicksTheTrueOrder) {
  IdentificationOptions options;
  options.max_order = 12;
  const lti::FrequencyResponse data = measure(three_modes(), kGrid);
  const IdentificationResult r = identify_model({data}, options);
  EXPECT_EQ(r.order, 6) << r.message;
  // The sweep stops at the first order at the floor (1e-9 without a noise estimate).
  ASSERT_EQ(r.order_table.size(), 6u);
  for (int n = 1; n <= 6; ++n) EXPECT_EQ(r.order_table[n - 1].order, n);
  // Orders below 6 cannot fit three modes; order 6 fits to rounding.
  EXPECT_GT(r.order_table[4].rms_relative_error, 1e-3);
  EXPECT_LT(r.order_table[5].rms_relative_error, 1e-9);
  // Every order above fits as well: the spare poles must not spoil the fit (each fit keeps its
  // best iterate; the last iterates of orders 10 and 12 were 1e-4 and 0.16 off).
  // The spare poles cancel: balanced truncation (Hankel singular values <= 1e-12 sigma_1) leaves
  // the six states of the plant and its response.
  for (int n = 7; n <= 12; ++n) {
    options.order = n;
    const IdentificationResult over = identify_model({data}, options);
    EXPECT_LT(over.fit.rms_relative_error, 1e-9) << n;
    EXPECT_TRUE(over.balanced) << over.message;
    EXPECT_EQ(over.model.num_states(), 6) << n;
    EXPECT_LT(max_relative_difference(over.model, three_modes(), kGrid), 1e-8) << n;
  }
}

TEST(Identification, AnAnalyserDcLineIsFitted) {
  Vector w(401);
  w << 0.0, kGrid;
  IdentificationOptions options;
  options.order = 6;
  const IdentificationResult r = identify_model({measure(three_modes(), w)}, options);
  EXPECT_EQ(r.real_equations, 801);  // the DC point's imaginary part is no equation
  EXPECT_LT(max_relative_difference(r.model, three_modes(), w), 1e-8);
}

TEST(Identification, UnstableDataGiveAStableModelAndSayHowFarOff) {
  // 1/(s - 5) has the magnitude of 1/(s + 5) and another phase: the flipped pole fits the
  // magnitude and the error reports the phase that no stable model can match.
  const lti::StateSpace unstable(Matrix::Constant(1, 1, 5.0), Matrix::Ones(1, 1),
                                 Matrix::Ones(1, 1), Matrix::Zero(1, 1));
  IdentificationOptions options;
  options.order = 1;
  const IdentificationResult r = identify_model({measure(unstable, kGrid)}, options);
  EXPECT_TRUE(lti::is_stable(r.model));
  ASSERT_EQ(r.poles.size(), 1u);
  EXPECT_LT(r.poles[0].pole.real(), 0.0);
  EXPECT_GT(r.fit.rms_relative_error, 0.1);
}

TEST(Identification, KnownDelayIsRecovered) {
  // 1.5 samples at 10 kHz: phase lag 1.5 rad at the top of the band.
  const double tau = 1.5e-4;
  IdentificationOptions options;
  options.order = 6;
  options.delay_mode = DelayMode::kAuto;
  const IdentificationResult r = identify_model({measure(three_modes(), kGrid, tau)}, options);
  EXPECT_NEAR(r.delay, tau, 0.01 * tau) << r.message;
  EXPECT_GT(r.delay_bound, tau);
  EXPECT_GT(r.delay_evaluations, 32);
  EXPECT_LT(r.fit.rms_relative_error, 1e-4);
  EXPECT_LT(max_relative_difference(r.model, three_modes(), kGrid), 1e-3);

  // The same delay given: the delay-free part is recovered as without delay.
  options.delay_mode = DelayMode::kFixed;
  options.delay = tau;
  const IdentificationResult fixed = identify_model({measure(three_modes(), kGrid, tau)}, options);
  EXPECT_EQ(fixed.delay, tau);
  EXPECT_LT(max_relative_difference(fixed.model, three_modes(), kGrid), 1e-8);
}

TEST(Identification, NoisyDataGiveAStableModelAndAnHonestError) {
  const double noise = 0.01;
  const lti::StateSpace truth = three_modes();
  IdentificationOptions options;
  options.order = 6;
  const IdentificationResult r = identify_model({measure(truth, kGrid, 0.0, noise, 7)}, options);
  EXPECT_TRUE(lti::is_stable(r.model));
  // Residual of a 14-parameter fit to 800 real equations: noise * sqrt(1 - 14/800).
  EXPECT_GT(r.fit.rms_relative_error, 0.8 * noise);
  EXPECT_LT(r.fit.rms_relative_error, 1.1 * noise);
  ASSERT_EQ(r.runs.size(), 1u);
  EXPECT_EQ(r.runs[0].rms_relative_error, r.fit.rms_relative_error);
  // The model is closer to the truth than the data are.
  const lti::FrequencyResponse g = lti::frequency_response(r.model, kGrid);
  const lti::FrequencyResponse t = lti::frequency_response(truth, kGrid);
  double squares = 0.0;
  for (Index k = 0; k < kGrid.size(); ++k)
    squares += std::norm(g.at(k)(0, 0) / t.at(k)(0, 0) - 1.0);
  EXPECT_LT(std::sqrt(squares / kGrid.size()), 0.5 * noise);
  for (const auto& p : r.poles) EXPECT_LT(p.pole.real(), 0.0);
  // Each decade reports its own error, all near the noise level.
  ASSERT_EQ(r.fit.bands.size(), 5u);  // 0.159 Hz .. 1.59 kHz: decades 0.1, 1, 10, 100, 1000 Hz
  for (const auto& band : r.fit.bands) {
    EXPECT_GT(band.rms_relative_error, 0.5 * noise);
    EXPECT_LT(band.rms_relative_error, 1.5 * noise);
  }
  // Automatic order on the noisy data still finds the three modes.
  options.order = -1;
  options.max_order = 12;
  EXPECT_EQ(identify_model({measure(truth, kGrid, 0.0, noise, 7)}, options).order, 6);
}

TEST(Identification, SeveralRunsFitTheirMeanAndReportEachRun) {
  const lti::StateSpace truth = three_modes();
  const double noise[] = {0.01, 0.02, 0.01, 0.03, 0.01};
  std::vector<lti::FrequencyResponse> runs;
  for (unsigned i = 0; i < 5; ++i) runs.push_back(measure(truth, kGrid, 0.0, noise[i], 11 + i));
  IdentificationOptions options;
  options.order = 6;
  const IdentificationResult mean = identify_model(runs, options);
  EXPECT_EQ(mean.centre, "mean of 5 runs");
  ASSERT_EQ(mean.runs.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_GT(mean.runs[i].rms_relative_error, 0.7 * noise[i]) << i;
    EXPECT_LT(mean.runs[i].rms_relative_error, 1.3 * noise[i]) << i;
  }
  // Noise floor: the rms spread sqrt(mean of the noise variances) over sqrt(5) for the mean.
  const double spread = std::sqrt((3 * 1e-4 + 4e-4 + 9e-4) / 5.0);
  EXPECT_NEAR(mean.noise_floor, spread / std::sqrt(5.0), 0.15 * spread / std::sqrt(5.0));
  EXPECT_LT(mean.fit.rms_relative_error, 1.2 * mean.noise_floor);

  // A chosen centre run: the fit follows that run (its error near its own noise).
  options.centre_run = 3;
  const IdentificationResult centre = identify_model(runs, options);
  EXPECT_EQ(centre.centre, "run 3");
  EXPECT_NEAR(centre.fit.rms_relative_error, centre.runs[3].rms_relative_error, 1e-15);
  EXPECT_GT(centre.runs[3].rms_relative_error, 0.8 * noise[3]);
  EXPECT_LT(centre.runs[3].rms_relative_error, 1.1 * noise[3]);
}

TEST(Identification, CoherenceWeightsThePointsByTheirRandomError) {
  // Half the points (every other one) carry 10x the noise and a coherence that says so; with
  // coherence weighting the fit leans on the good points and lands nearer the truth.
  const lti::StateSpace truth = three_modes();
  const lti::FrequencyResponse exact = lti::frequency_response(truth, kGrid);
  std::mt19937 rng(5);
  std::normal_distribution<double> normal;
  std::vector<ComplexMatrix> h;
  std::vector<Matrix> coherence;
  for (Index k = 0; k < kGrid.size(); ++k) {
    const double sigma = k % 2 ? 0.1 : 0.01;  // eps = sqrt(1 - g2) / sqrt(g2)
    coherence.push_back(Matrix::Constant(1, 1, 1.0 / (1.0 + sigma * sigma)));
    const Complex e(normal(rng), normal(rng));
    h.push_back(exact.at(k) * (1.0 + sigma * e / std::sqrt(2.0)));
  }
  const lti::FrequencyResponse run(kGrid, h, coherence);
  const auto truth_error = [&](const IdentificationResult& r) {
    return max_relative_difference(r.model, truth, kGrid);
  };
  IdentificationOptions options;
  options.order = 6;
  const double weighted = truth_error(identify_model({run}, options));
  options.coherence_weighting = false;
  const double plain = truth_error(identify_model({run}, options));
  EXPECT_LT(weighted, 0.6 * plain) << weighted << " vs " << plain;
}

TEST(Identification, BadInputIsRejectedNamingTheNumbers) {
  const lti::FrequencyResponse data = measure(three_modes(), lti::log_frequency_grid(1, 1e4, 10));
  IdentificationOptions options;
  options.order = 12;
  try {
    identify_model({data}, options);
    FAIL() << "order above the data accepted";
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(),
                 "order: 12 needs 26 unknowns, the data give 20 real equations (10 frequencies)");
  }
  options.order = 9;  // 20 unknowns: the most 10 points support
  EXPECT_EQ(identify_model({data}, options).order, 9);

  // A single frequency point supports no order.
  const lti::FrequencyResponse single(Vector::Constant(1, 5.0),
                                      {ComplexMatrix::Constant(1, 1, Complex(1, 1))});
  options.order = -1;
  EXPECT_THROW(identify_model({single}, options), InvalidInput);
  options.order = 1;
  EXPECT_THROW(identify_model({single}, options), InvalidInput);

  options = {};
  options.order = -2;
  EXPECT_THROW(identify_model({data}, options), InvalidInput);
  options.order = 0;
  EXPECT_THROW(identify_model({data}, options), InvalidInput);
  options = {};
  options.delay_mode = DelayMode::kFixed;
  options.delay = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(identify_model({data}, options), InvalidInput);
  options.delay = -1e-3;
  EXPECT_THROW(identify_model({data}, options), InvalidInput);
  options = {};
  options.centre_run = 1;
  EXPECT_THROW(identify_model({data}, options), InvalidInput);
  EXPECT_THROW(identify_model({}, {}), InvalidInput);
  // NaN in the data never reaches the fit: the FRF rejects it.
  EXPECT_THROW(lti::FrequencyResponse(Vector::Constant(1, 1.0),
                                      {ComplexMatrix::Constant(1, 1, Complex(std::nan(""), 0))}),
               InvalidInput);
  // A zero response cannot be weighted relatively.
  std::vector<ComplexMatrix> h(10, ComplexMatrix::Constant(1, 1, 1.0));
  h[4](0, 0) = 0.0;
  EXPECT_THROW(identify_model({lti::FrequencyResponse(data.frequencies(), h)}, {}), InvalidInput);
  // MIMO data are refused.
  std::vector<ComplexMatrix> mimo(10, ComplexMatrix::Constant(2, 1, 1.0));
  EXPECT_THROW(identify_model({lti::FrequencyResponse(data.frequencies(), mimo)}, {}),
               InvalidInput);
}

}  // namespace
}  // namespace kestrel::weights
