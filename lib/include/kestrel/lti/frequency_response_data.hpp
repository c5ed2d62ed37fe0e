// Frequency-response data: a complex ny x nu response on a frequency grid, measured
// (FRF from a test rig, with coherence) or evaluated from a model by frequency_response().
//
//   H(w_k) in C^{ny x nu},  k = 0..nw-1,  w in rad/s, finite, >= 0, strictly increasing.
#pragma once

#include <string>
#include <vector>

#include "kestrel/lti/state_space.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::lti {

// Signal labels of a frequency response; empty lists get defaults (u1.., y1.., units "").
struct FrequencyResponseChannels {
  std::vector<std::string> input_names;
  std::vector<std::string> output_names;
  std::vector<std::string> input_units;
  std::vector<std::string> output_units;
};

class FrequencyResponse {
 public:
  // frequencies: nw (rad/s, finite, >= 0, strictly increasing, nw >= 1);
  // response: nw matrices, all ny x nu, finite;
  // coherence: empty, or nw real ny x nu matrices with entries in [0, 1].
  // Throws InvalidInput naming the offending argument and index.
  FrequencyResponse(Vector frequencies, std::vector<ComplexMatrix> response,
                    std::vector<Matrix> coherence = {}, FrequencyResponseChannels channels = {});

  Index num_frequencies() const { return frequencies_.size(); }
  Index num_inputs() const { return num_inputs_; }
  Index num_outputs() const { return num_outputs_; }

  const Vector& frequencies() const { return frequencies_; }
  // H(w_k), ny x nu.
  const ComplexMatrix& at(Index k) const { return response_[static_cast<std::size_t>(k)]; }
  const std::vector<ComplexMatrix>& response() const { return response_; }
  bool has_coherence() const { return !coherence_.empty(); }
  // Empty when the data has no coherence.
  const std::vector<Matrix>& coherence() const { return coherence_; }
  const FrequencyResponseChannels& channels() const { return channels_; }

  // Model diagnostics (set by frequency_response()): near_pole()[k] is true when
  // rcond(s_k I - H) < options.near_pole_rcond (H: balanced Hessenberg form of A); rcond() holds
  // that estimate per frequency.
  // Measured data: near_pole() all false and rcond() empty (size 0).
  const std::vector<bool>& near_pole() const { return near_pole_; }
  const Vector& rcond() const { return rcond_; }
  // Attaches model diagnostics; sizes must be nw, rcond in [0, 1].
  void set_model_diagnostics(Vector rcond, std::vector<bool> near_pole);

  // |H_ij(w_k)| per frequency, nw matrices ny x nu.
  std::vector<Matrix> magnitude() const;
  // max_ij |H_ij(w_k)|, one entry per frequency (0 when ny or nu is 0).
  Vector max_abs_over_channels() const;

 private:
  Vector frequencies_;
  std::vector<ComplexMatrix> response_;
  std::vector<Matrix> coherence_;
  FrequencyResponseChannels channels_;
  Index num_outputs_ = 0, num_inputs_ = 0;
  std::vector<bool> near_pole_;
  Vector rcond_;
};

// Throws InvalidInput unless w is finite, >= 0 and strictly increasing; the message names
// the first bad index, e.g. "frequencies: not strictly increasing at index 4 (12.5 after 12.5)".
void require_frequency_grid(const Vector& w, std::string_view name);

// data -/+ sys evaluated at data's frequencies (sys: ny x nu like data). The result keeps
// data's coherence and channels; its near_pole flags are those of the evaluation of sys.
FrequencyResponse operator-(const FrequencyResponse& data, const StateSpace& sys);
FrequencyResponse operator+(const FrequencyResponse& data, const StateSpace& sys);
// a - b on the same grid (frequencies equal entry by entry) and shape; keeps a's channels,
// drops coherence (the difference of two measurements has no single coherence) and ORs the
// near-pole flags.
FrequencyResponse operator-(const FrequencyResponse& a, const FrequencyResponse& b);
FrequencyResponse operator+(const FrequencyResponse& a, const FrequencyResponse& b);

}  // namespace kestrel::lti
