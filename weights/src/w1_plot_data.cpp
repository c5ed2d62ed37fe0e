#include "kestrel/weights/w1_plot_data.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "kestrel/lti/frequency_response.hpp"
#include "power_spectrum.hpp"

namespace kestrel::weights {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

double db(double magnitude) { return 20.0 * std::log10(magnitude); }

}  // namespace

W1PlotData w1_plot_data(const lti::StateSpace& W, const Vector& w, const Vector& radius,
                        double tightest_frequency, int points_per_interval) {
  detail::validate_grid(w, radius);
  if (W.num_inputs() != 1 || W.num_outputs() != 1 || W.is_discrete())
    throw InvalidInput("W: expected a continuous SISO weight");
  if (points_per_interval < 1)
    throw InvalidInput("points_per_interval: expected >= 1, got " +
                       std::to_string(points_per_interval));
  const Index count = w.size();
  if (!(tightest_frequency >= w(0) && tightest_frequency <= w(count - 1)))
    throw InvalidInput("tightest_frequency: expected a value in [w_1, w_K] = [" +
                       std::to_string(w(0)) + ", " + std::to_string(w(count - 1)) + "], got " +
                       std::to_string(tightest_frequency));
  W1PlotData data;
  for (Index k = 0; k < count; ++k) {
    data.radius.freq_hz.push_back(w(k) / kTwoPi);
    data.radius.magnitude_db.push_back(db(radius(k)));
  }
  // Dense grid: points_per_interval steps per interval, log-spaced, the grid points included.
  Vector dense((count - 1) * points_per_interval + 1);
  Index at = 0;
  for (Index k = 0; k + 1 < count; ++k) {
    const double c = db(std::max(radius(k), radius(k + 1)));
    data.envelope.freq_hz.insert(data.envelope.freq_hz.end(), {w(k) / kTwoPi, w(k + 1) / kTwoPi});
    data.envelope.magnitude_db.insert(data.envelope.magnitude_db.end(), {c, c});
    const double ratio = w(k + 1) / w(k);
    for (int j = 0; j < points_per_interval; ++j)
      dense(at++) = w(k) * std::pow(ratio, static_cast<double>(j) / points_per_interval);
  }
  dense(at++) = w(count - 1);
  const lti::FrequencyResponse response = lti::frequency_response(W, dense);
  for (Index k = 0; k < dense.size(); ++k) {
    data.weight.freq_hz.push_back(dense(k) / kTwoPi);
    data.weight.magnitude_db.push_back(db(std::abs(response.at(k)(0, 0))));
  }
  data.tightest_hz = tightest_frequency / kTwoPi;
  data.tightest_db =
      db(std::abs(lti::frequency_response(W, Vector::Constant(1, tightest_frequency)).at(0)(0, 0)));
  return data;
}

}  // namespace kestrel::weights
