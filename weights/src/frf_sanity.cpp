#include "kestrel/weights/frf_sanity.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/frequency_response.hpp"

namespace kestrel::weights {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Relative difference ||H_k - G(j s w_k)||_F / min(||H_k||_F, ||G||_F) at every usable point
// (w_k s > 0, G finite and nonzero, not at a pole of the nominal), for the frequency axis scaled
// by s. Relative to the smaller of the two, so that a measurement far below the model counts as
// far off (relative to ||G|| alone the difference could never exceed 1 there).
std::vector<double> relative_errors(const lti::FrequencyResponse& measured,
                                    const lti::StateSpace& nominal, double scale) {
  std::vector<Index> kept;
  for (Index k = 0; k < measured.num_frequencies(); ++k)
    if (measured.frequencies()(k) > 0.0) kept.push_back(k);
  std::vector<double> errors;
  if (kept.size() < 3) return errors;
  Vector w(static_cast<Index>(kept.size()));
  for (std::size_t i = 0; i < kept.size(); ++i)
    w(static_cast<Index>(i)) = scale * measured.frequencies()(kept[i]);
  const lti::FrequencyResponse model = lti::frequency_response(nominal, w);
  for (std::size_t i = 0; i < kept.size(); ++i) {
    const ComplexMatrix& g = model.at(static_cast<Index>(i));
    const double norm = g.norm();
    if (model.near_pole()[i] || !std::isfinite(norm) || norm == 0.0) continue;
    const double smaller = std::min(norm, measured.at(kept[i]).norm());
    const double difference = (measured.at(kept[i]) - g).norm();
    errors.push_back(smaller > 0.0 ? difference / smaller
                                   : std::numeric_limits<double>::infinity());
  }
  return errors;
}

double fraction_above_one(const std::vector<double>& errors) {
  const auto count = std::count_if(errors.begin(), errors.end(), [](double e) { return e > 1.0; });
  return errors.empty() ? 0.0 : static_cast<double>(count) / static_cast<double>(errors.size());
}

double median(std::vector<double> values) {
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2),
                   values.end());
  return values[values.size() / 2];
}

std::string percent(double fraction) {
  return std::to_string(static_cast<int>(std::lround(100.0 * fraction))) + " %";
}

}  // namespace

std::vector<std::string> frf_sanity_hints(const lti::FrequencyResponse& measured,
                                          const lti::StateSpace& nominal,
                                          std::string_view source) {
  std::vector<std::string> hints;
  const std::string prefix = std::string(source) + ": ";
  if (!nominal.is_discrete() && nominal.num_states() > 0) {
    const ComplexVector p = lti::poles(nominal);
    Index unstable = 0;
    double largest = 0.0;
    for (Index i = 0; i < p.size(); ++i) {
      if (p(i).real() > 1e-9 * std::max(1.0, std::abs(p(i)))) {
        ++unstable;
        largest = std::max(largest, p(i).real());
      }
    }
    if (unstable > 0) {
      hints.push_back(prefix + "the nominal model has " + std::to_string(unstable) +
                      " pole(s) in the open right half-plane (largest real part " +
                      format_double(largest) +
                      "): check its sign and units before fitting a weight around it");
    }
  }
  if (nominal.is_discrete() || nominal.num_outputs() != measured.num_outputs() ||
      nominal.num_inputs() != measured.num_inputs())
    return hints;
  const std::vector<double> as_read = relative_errors(measured, nominal, 1.0);
  if (as_read.size() < 3 || fraction_above_one(as_read) <= 0.5) return hints;
  const double median_as_read = median(as_read);
  struct Alternative {
    double scale;
    const char* change;
    const char* cause;
  };
  for (const Alternative& alternative :
       {Alternative{1.0 / kTwoPi, "divided by 2 pi", "the frequencies may be in rad/s, not Hz"},
        Alternative{kTwoPi, "multiplied by 2 pi", "the frequencies may be in Hz, not rad/s"}}) {
    const std::vector<double> scaled = relative_errors(measured, nominal, alternative.scale);
    if (scaled.size() < 3) continue;
    const double fraction = fraction_above_one(scaled);
    if (fraction <= 0.5 * fraction_above_one(as_read) && 4.0 * median(scaled) <= median_as_read) {
      hints.push_back(prefix + "the measurement differs from the nominal model by more than "
                               "100 % at " +
                      percent(fraction_above_one(as_read)) + " of its frequencies (median " +
                      percent(median_as_read) + "), but at " + percent(fraction) + " (median " +
                      percent(median(scaled)) + ") with its frequencies " + alternative.change +
                      ": " + alternative.cause + " (set the frequency unit explicitly)");
      break;
    }
  }
  return hints;
}

}  // namespace kestrel::weights
