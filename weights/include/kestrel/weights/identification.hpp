// Nominal model from measured FRFs: a stable, continuous, balanced state-space model of a SISO
// plant fitted to one or several measured runs (their complex mean or a chosen centre run), with
// an optional input-output delay.
//
//   H(jw_k) ~ G(jw_k) e^{-jw_k tau},   G(s) = sum_i r_i / (s - p_i) + d,   Re p_i < 0.
//
// Algorithm (vector fitting, Gustavsen & Semlyen 1999, relaxed non-triviality constraint of
// Gustavsen 2006), in the normalized variable s / w_ref (w_ref the geometric mean of the band, so
// the basis functions and the least-squares columns are O(1)):
//  1. pole relocation: with the current poles a_i, the weighted least-squares problem
//       sigma(s) f(s) ~ p(s),  sigma = sum_i c~_i phi_i + d~,  p = sum_i c_i phi_i + d,
//     plus the relaxation row Re sum_k sigma(s_k) = K (instead of d~ = 1), in real arithmetic
//     (a complex pair a, a* gives phi = 1/(s-a) + 1/(s-a*) and j/(s-a) - j/(s-a*)), solved by
//     column-pivoting Householder QR of the column-scaled real matrix. The zeros of sigma,
//     eig(A - b c~' / d~) of its real modal realization, become the new poles; unstable ones are
//     flipped into the left half-plane (Re p -> -Re p), and poles beyond 1000 times the band's
//     top are pulled back to that modulus (a constant over the band, better conditioned).
//     Repeated until the largest relative pole change is below `pole_tolerance` (converged) or
//     `max_iterations` (not converged: the model is still stable, the report says so);
//  2. residues: f ~ sum_i r_i phi_i + d with the final poles (same weighted real least squares);
//  3. realization: real modal form (2 x 2 blocks [a b; -b a] for pairs), then balanced
//     (lti::balanced_realization; states of Hankel singular value <= 1e-12 sigma_1, the
//     cancelled spare poles of an order above the data's, are truncated, so the model can have
//     fewer states than `order`) and scaled back from s / w_ref to s.
// Initial poles: a complex pair at each resonance peak of |f| (a local maximum at least 6 dB
// above the minimum within half a decade on either side; damping 0.01), the remaining pairs
// log-spaced over the band with Re = -Im / 100, and one real pole at -w_ref for an odd order.
// Weights: relative (1 / |f_k|), times 1 / eps_k with eps_k = sqrt(1 - gamma^2) / gamma the FRF's
// random error from its coherence (Bendat & Piersol) when every run has coherence and
// coherence_weighting is on (eps_k floored at 1e-3).
//
// Errors are relative RMS errors of the model (delay included) against data:
//   e = sqrt(mean_k |G(jw_k) e^{-jw_k tau} - H_k|^2 / |H_k|^2).
//
// Automatic order: orders 1, 2, .. max_order are fitted (at each its own delay when the delay is
// automatic) until one reaches the floor max(1e-9, noise floor); the chosen order is the smallest
// n whose error e(n) is at that floor, or that no order tried improves on by more than
// `improvement_threshold` (10 %): min_m e(m) >= (1 - threshold) e(n). (A local rule, "less than
// 10 % better than the next two orders", stops too early on well separated modes: on three modes
// at 10, 100, 1000 rad/s the errors of orders 1..4 are 0.925, 0.873, 0.843, 0.629 and order 6
// fits to 2e-15.) The noise floor, with two or more runs, is the RMS over frequencies of the
// runs' relative standard deviation about their mean, divided by sqrt(R) when the mean is fitted
// (the mean's own scatter) and not when a single centre run is fitted.
// Each fit keeps the iterate of smallest weighted error: with more poles than the data need the
// spare poles wander, and the last iterate, converged or not, can fit worse than an earlier one.
//
// Automatic delay: tau in [0, tau_max] minimizing the fit's weighted least-squares objective
// ||q (G(jw) - H e^{jw tau})|| at the order (so that tau and G minimize one criterion): a grid of
// 32 delays, then golden-section refinement of the best point's bracket to 1e-7 tau_max, each
// search fit limited to 20 relocations, then a full fit at the delay found. tau_max comes from
// the phase slope: with phi the unwrapped phase, phi(w) = phi_G(w) - w tau, and the phase of a
// proper G with at most n zeros rises by at most n pi/2 over the band, so
// tau <= -(phi_K - phi_1) / (w_K - w_1) + n pi / (2 (w_K - w_1)).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "kestrel/lti/frequency_response_data.hpp"
#include "kestrel/lti/state_space.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::weights {

enum class DelayMode { kNone, kFixed, kAuto };
enum class DirectTerm {
  kFree,  // proper: D fitted
  kZero,  // strictly proper: D = 0
};

struct IdentificationOptions {
  int order = -1;      // number of poles (states), >= 1; -1 = automatic
  int max_order = 20;  // automatic: highest order tried, >= 1 (lowered to what the data support)
  DelayMode delay_mode = DelayMode::kNone;
  double delay = 0.0;  // seconds, >= 0, for kFixed
  DirectTerm direct_term = DirectTerm::kFree;
  int centre_run = -1;  // -1: the complex mean of the runs; else the index of the run fitted
  bool coherence_weighting = true;
  int max_iterations = 100;            // pole relocations per fit, >= 1
  double pole_tolerance = 1e-10;       // converged when max_i |p_i' - p_i| / |p_i| <= this, > 0
  double improvement_threshold = 0.1;  // automatic order, in (0, 1)
};

// Relative RMS error over the points of one frequency decade [low_hz, high_hz).
struct BandError {
  double low_hz = 0.0, high_hz = 0.0;
  Index points = 0;
  double rms_relative_error = 0.0;
  double max_relative_error = 0.0;
};

// The model against one measured run (or against the fitted centre data).
struct RunError {
  double rms_relative_error = 0.0;
  double max_relative_error = 0.0;
  double max_error_hz = 0.0;  // where the max is
  std::vector<BandError> bands;
};

struct OrderRow {
  int order = 0;
  double rms_relative_error = 0.0;  // against the fitted (centre) data
  double delay = 0.0;               // s, the delay used (estimated at this order when automatic)
  int iterations = 0;
  bool converged = false;
};

struct IdentifiedPole {
  Complex pole;               // rad/s (one per conjugate pair, Im >= 0)
  double frequency_hz = 0.0;  // |p| / 2 pi
  double damping = 0.0;       // -Re p / |p|
};

enum class IdentificationStatus {
  kConverged,     // the poles converged at the chosen order
  kNotConverged,  // max_iterations reached: the model is still stable and its errors honest,
                  // but the poles were still moving
};
std::string_view to_string(IdentificationStatus status);

struct IdentificationResult {
  // Stable, continuous, 1 x 1, balanced (or modal when balancing fails: see message), order or
  // fewer states (see step 3); the delay
  // is NOT part of it: the plant is model(s) e^{-s delay}.
  lti::StateSpace model = lti::StateSpace::gain(Matrix::Zero(1, 1));
  double delay = 0.0;  // s
  DelayMode delay_mode = DelayMode::kNone;
  double delay_bound = 0.0;   // s, tau_max of the automatic search (0 otherwise)
  int delay_evaluations = 0;  // fits the automatic search made at the chosen order
  IdentificationStatus status = IdentificationStatus::kConverged;
  std::string message;
  int order = 0;
  int iterations = 0;
  double pole_change = 0.0;          // the last iteration's max relative pole change
  double reference_frequency = 0.0;  // w_ref, rad/s
  bool balanced = false;
  std::vector<IdentifiedPole> poles;  // sorted by frequency
  RunError fit;                       // against the fitted data (mean or centre run)
  std::vector<RunError> runs;         // against each measured run, in input order
  double noise_floor = 0.0;           // 0 with one run
  std::vector<OrderRow> order_table;  // every order fitted (one row for a fixed order)
  Index real_equations = 0;           // 2 K (2 K - 1 with a DC point)
  std::string centre;                 // "mean of R runs" or "run i"
  std::string grid;                   // what combine_measurements did
  bool ok() const { return status == IdentificationStatus::kConverged; }
};

// Number of real unknowns of an order-n fit: n residues, n weights of sigma, d~, and d when fitted.
Index identification_unknowns(int order, DirectTerm direct_term);

// Fits the model. runs: >= 1 SISO measurements (their grids are combined by
// combine_measurements); every |H_k| > 0 (relative weighting). Throws InvalidInput naming the
// field on bad input or options, and when an order needs more unknowns than the data give real
// equations ("order 30 needs 62 unknowns, the data give 40 real equations (20 frequencies)").
IdentificationResult identify_model(const std::vector<lti::FrequencyResponse>& runs,
                                    const IdentificationOptions& options = {});

nlohmann::json to_json(const IdentificationResult& result);

}  // namespace kestrel::weights
