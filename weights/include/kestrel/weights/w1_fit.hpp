// W1 uncertainty weight: a stable, minimum-phase SISO weight whose magnitude over-bounds a
// measured uncertainty radius r(w) on the whole band, certified between grid points.
//
//   find W1(s) = K prod_i q_i(s) / prod_j p_j(s)  (sections of degree 1 or 2, all roots in the
//   open LHP) such that |W1(jw)| >= r(w) on [w_1, w_K], with as little excess as possible.
//
// Pipeline (docs/algorithms.md section 6):
//  1. convex start: log-Chebyshev fit of the power spectrum |W(jw)|^2 = N(x)/D(x), x = w^2,
//       min t  s.t.  e_k^2 D(x_k) <= N(x_k) <= t r_k^2 D(x_k),  mean_k D(x_k)/(1 + x_k)^n = 1,
//     solved as one NLP by Ipopt (quasi-convex: every local minimum is global), then spectral
//     factorization (roots of N and D in x mapped to s = -sqrt(-x), the LHP root of N(-s^2));
//  2. polish with NLopt SLSQP on (log K, log wn, log zeta, log p): stable and minimum phase by
//     construction; min t s.t. ln|W(jw_k)| >= ln e_k, ln|W(jw_k)| - ln r_k <= t (epigraph form of
//     the minimax log excess; SLSQP because the problem is smooth, has few variables and many
//     inequality constraints with cheap analytic gradients, where COBYLA is derivative-free and
//     slow beyond ~10 variables and MMA converges slowly on the active minimax corners);
//  3. certificate against the step envelope c_k = max(r_k, r_{k+1}) on every [w_k, w_{k+1}]:
//     exactly, with |W|^2 = K^2 N(x)/D(x): P(x) = K^2 N(x) - c_k^2 D(x) >= 0 on [x_k, x_{k+1}]
//     proven by its Bernstein coefficients (all >= 0 implies P >= 0), with de Casteljau subdivision
//     (real-root isolation) where the test is inconclusive; if it fails, the gain is raised by the
//     missing margin and the weight re-certified. The factors are evaluated on each interval in a
//     local variable without cancellation; coefficients count as >= 0 down to -(8 deg + 32) eps
//     times the Bernstein coefficients of the absolute terms (a rounding bound, not interval
//     arithmetic), and the fit keeps 1e-5 dB over the envelope so that this never decides.
// The grid constraints use e_k = max(r_{k-1}, r_k, r_{k+1}) >= c_{k-1}, c_k, so a fit can only fail
// the certificate inside an interval. The step envelope costs up to one grid step of r in excess
// (an exact fit of a radius rising 40 dB/decade on 33 points/decade shows 1.2 dB).
// Starts of the polish, per order: the convex start, a neutral start, a start from the data's
// resonances (bump sections at the envelope's prominent peaks, notch sections at the radius's
// prominent notches), and with automatic order the warm start from order n - 1 (a cancelling
// pole-zero pair added) and a notch start from order n - 2 (one pole pair and one zero pair at
// order n - 2's largest excess). Every polished start is certified and the smallest certified
// max excess kept; order n - 1's certified weight itself is one more candidate, so the certified
// max excess never grows with the order. Automatic order stops at the first order that meets
// the target (or comes within 0.05 dB of the excess lower bound); if none does, it takes the
// lowest order within 0.5 dB of both the smallest max excess and the smallest mean excess (else
// of the max alone), so that a last-digit change of the data cannot flip it. The search runs on
// the radius rounded up to a grid of 1e-4 in ln r (< 0.0009 dB), so that such a change leaves
// every optimizer's input the same; the result is certified against the measured radius.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "kestrel/lti/state_space.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::weights {

// kIpopt: convex start only. kNlopt: NLopt polish from a neutral start (poles and zeros spread
// over the band), no Ipopt. kBoth: Ipopt start, then NLopt polish of it and of the neutral start;
// the smallest max excess of the three is kept. (Automatic order adds the previous order's
// weight as one more polish start for kNlopt and kBoth.)
enum class W1Optimizer { kIpopt, kNlopt, kBoth };
std::string_view to_string(W1Optimizer optimizer);

struct W1OrderRow;

struct W1FitOptions {
  // Number of poles n; -1 = automatic: the lowest order in [relative_degree, max_order] whose
  // certified max excess is <= target_excess_db (else the lowest order within 0.5 dB of the
  // smallest max and mean excess, see above).
  int order = -1;
  int max_order = 6;  // in [0, 20]
  // n - (number of zeros) in [0, n]; 0 = biproper (D != 0).
  int relative_degree = 0;
  double target_excess_db = 6.0;  // > 0
  W1Optimizer optimizer = W1Optimizer::kBoth;
  int max_polish_evaluations = 300;  // NLopt evaluations, >= 1
  int max_start_iterations = 300;    // Ipopt iterations, >= 1
  // Grid points the Ipopt start uses (0 = all, else >= 2): the K-point interior-point solve costs
  // ~100 iterations of O(K) each, so a long grid is thinned (per log-frequency bin, the point of
  // largest envelope); the polish and the certificate always use all points.
  int max_start_points = 120;
  // Ipopt with user scaling of the power-spectrum coefficients (each on the envelope's scale
  // where its basis function peaks). On a radius spanning ~150 dB (the bundled gimbal data) the
  // unscaled start stops at max_start_iterations at every order and ipopt alone is ~150 dB off;
  // scaled it converges (order 4: 14.3 dB). Off by default: the dual-stage designs were tuned on
  // the unscaled fits (data/dualstage/default.json's rho), and with fit_target "radius" the
  // scaled ones gave a closed-loop pole too fast for the 10 kHz sample time.
  bool scaled_start = false;
  double min_damping = 1e-3;  // lower bound on zeta of every section, in (0, 1)
  // true: grid constraints against e_k = max(r_{k-1}, r_k, r_{k+1}), so only a dip inside an
  // interval can fail the certificate. false: against r_k itself (MATLAB fitmagfrd style); the
  // fit then usually fails the step-envelope certificate where r rises and the gain is raised.
  bool envelope_constraints = true;
  // Called after each order with its row (progress: the CLI prints it once a fit runs over 1 s).
  std::function<void(const W1OrderRow& row)> on_order;
};

// Certificate of |W(jw)| >= c_k on [w_k, w_{k+1}], k = 1..K-1, and excess statistics.
struct WeightCertificate {
  bool certified = false;
  // min over the band of 20 log10(|W(jw)| / c_k) (between grid points included) and where.
  double min_margin_db = 0.0;
  double tightest_frequency = 0.0;  // rad/s
  // Excess over the raw radius at the grid points: max and mean of 20 log10(|W(jw_k)| / r_k).
  double max_excess_db = 0.0;
  double max_excess_frequency = 0.0;  // rad/s, where the max excess is attained
  double mean_excess_db = 0.0;
  // Trapezoidal integral of the excess (dB) over log10(w) (decades).
  double area_db_decade = 0.0;
  // max_k 20 log10(max(r_{k-1}, r_k, r_{k+1}) / r_k): since |W| >= c_{k-1}, c_k at w_k, no weight
  // that passes this certificate has a max excess below it, whatever its order. A jagged (noisy)
  // radius makes it large: the max-excess target is then out of reach of every order.
  double excess_lower_bound_db = 0.0;
  // max_k 20 log10(|W(jw_k)| / max(r_{k-1}, r_k, r_{k+1})): the excess over the least level a
  // certified weight may have at w_k (0 dB is the ideal); a diagnostic, not the fit's objective.
  double max_envelope_excess_db = 0.0;
  Index failed_intervals = 0;     // intervals with a counterexample or an inconclusive test
  double failed_frequency = 0.0;  // rad/s, first failure (0 when certified)
  std::string message;
};

// One row of the per-order table: the order's weight certified against the measured radius (the
// search itself ranks on the radius rounded up to a grid of 1e-4 in ln r, see above).
struct W1OrderRow {
  int order = 0;
  double min_margin_db = 0.0;
  double max_excess_db = 0.0;
  double max_envelope_excess_db = 0.0;
  double area_db_decade = 0.0;
  double seconds = 0.0;
  bool certified = false;
  std::string start_status;   // Ipopt ApplicationReturnStatus or "not run"
  std::string polish_status;  // NLopt result or "not run"
};

enum class W1FitStatus {
  kSuccess,            // certified; automatic order met the target (or a fixed order was asked)
  kTargetNotReached,   // certified, but no order up to max_order met target_excess_db
  kCertificateFailed,  // no certified weight (should not happen: the gain raise guarantees it)
};
std::string_view to_string(W1FitStatus status);

struct W1FitResult {
  // Continuous SISO cascade of first/second-order sections; n = 0 is a static gain.
  lti::StateSpace weight = lti::StateSpace::gain(Matrix::Ones(1, 1));
  W1FitStatus status = W1FitStatus::kCertificateFailed;
  std::string message;
  int order = 0;
  double min_margin_db = 0.0;
  double max_excess_db = 0.0;
  double max_excess_frequency = 0.0;  // rad/s
  double mean_excess_db = 0.0;
  double area_db_decade = 0.0;
  double excess_lower_bound_db = 0.0;   // see WeightCertificate
  double max_envelope_excess_db = 0.0;  // see WeightCertificate
  bool certified = false;
  double tightest_frequency = 0.0;  // rad/s
  W1Optimizer optimizer = W1Optimizer::kBoth;
  double seconds = 0.0;
  double gain_raise_db = 0.0;  // gain added after the first certificate failed (0 if it passed)
  // Poles and zeros of the chosen weight (rad/s), all with negative real part.
  ComplexVector poles, zeros;
  std::vector<W1OrderRow> orders;
};

// Fits W1 to radius(w). w: K >= 2 frequencies in rad/s, finite, > 0, strictly increasing;
// radius: K finite values > 0. Throws InvalidInput on bad input or options; numerical trouble is
// reported in status/message and in the per-order start/polish statuses.
W1FitResult fit_uncertainty_weight(const Vector& w, const Vector& radius,
                                   const W1FitOptions& options = {});

// Certifies any continuous SISO weight W (poles and zeros from eig(A), eig(A - B C / D) or the
// Rosenbrock pencil; magnitude matched to the direct frequency response) against the step
// envelope of radius on the grid w (same requirements as above). Throws InvalidInput for a
// discrete or non-SISO W. A W whose factored magnitude disagrees with its frequency response by
// more than 1e-6 relative is reported as not certified.
WeightCertificate certify_weight(const lti::StateSpace& W, const Vector& w, const Vector& radius);

// Report keys of formats.md "Weight fit".
nlohmann::json to_json(const W1FitResult& result);

}  // namespace kestrel::weights
