// Stability margins of a negative-feedback loop: classical gain and phase margins at every
// crossing (as MATLAB allmargin) and balanced disk margins (as MATLAB diskmargin, skew 0).
//
// The loop is L = G K with u = K e, e = r - y (L square, p x p), so
//
//   S = (I + L)^-1,  T = L S = I - S,  M = (S - T) / 2 = S - I / 2.
//
// Classical margins, per loop (SISO l(s)):
//   gain crossover   |l(jw)| = 1             phase margin  PM = 180 + arg l(jw) in (-180, 180] deg
//   phase crossover  l(jw) real and < 0      gain margin   GM = -20 log10 |l(jw)| dB
//                                            (negative: a lower gain margin, the loop tolerates
//                                            a gain decrease by that much)
// The reported margins are the crossings with the smallest |GM| and |PM|; +inf without one.
// Discrete loops (Ts > 0) use l(e^{jw Ts}) for w in [0, pi/Ts].
//
// Disk margin (balanced, skew 0; Blight, Dailey & Gangsaas 1994, Seiler, Packard & Gahinet 2020):
//   alpha = 1 / ||M||_inf; the loop stays stable for every gain f in the disk
//   D(alpha) = {(1 + delta alpha/2) / (1 - delta alpha/2), |delta| < 1}, which contains the gains
//   [(1 - alpha/2) / (1 + alpha/2), (1 + alpha/2) / (1 - alpha/2)] and phases +-2 atan(alpha/2):
//   disk gain margin 20 log10((1 + alpha/2) / (1 - alpha/2)) dB (+inf for alpha >= 2) and disk
//   phase margin 2 atan(alpha/2) deg. A strictly proper loop has M(inf) = I/2, so alpha <= 2.
//
// MIMO (p > 1): loop at a time, loop i broken and the others closed, is the SISO loop
//   l_i = L_ii - L_ir (I + L_rr)^-1 L_ri   (r: every channel but i),
// whose S_i - T_i is 2 M_ii (the Schur complement of I + L); multi-loop, independent
// simultaneous disk perturbations diag(f_1, .., f_p) in every channel, is bounded below by
// 1 / mu_upper(M) for the diagonal structure, mu_upper = ||D M D^-1||_inf with one constant
// positive diagonal D (a certified H-inf norm, so the bound holds at every frequency).
// Then 1 / ||M||_inf <= multi-loop bound <= the true multi-loop alpha <= min_i alpha_i.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "kestrel/lti/frequency_response_data.hpp"
#include "kestrel/lti/state_space.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::lti {

// |l(jw)| = 1 at `frequency` (rad/s).
struct GainCrossover {
  double frequency = 0.0;
  double phase_margin_deg = 0.0;  // 180 + arg l(jw), in (-180, 180]
};

// l(jw) real and negative at `frequency` (rad/s).
struct PhaseCrossover {
  double frequency = 0.0;
  double gain_margin_db = 0.0;  // -20 log10 |l(jw)|
};

// Classical margins of one SISO loop.
struct ClassicalMargins {
  std::vector<GainCrossover> gain_crossovers;    // ascending frequency
  std::vector<PhaseCrossover> phase_crossovers;  // ascending frequency
  // The phase crossover with the smallest |gain_margin_db| (+inf, NaN frequency: none).
  double gain_margin_db = std::numeric_limits<double>::infinity();
  double gain_margin_frequency = std::numeric_limits<double>::quiet_NaN();  // rad/s
  // The gain crossover with the smallest |phase_margin_deg| (+inf, NaN frequency: none).
  double phase_margin_deg = std::numeric_limits<double>::infinity();
  double phase_margin_frequency = std::numeric_limits<double>::quiet_NaN();  // rad/s
};

// Balanced disk margin from alpha (see the header comment).
struct DiskMargin {
  double alpha = 0.0;      // 0 for an unstable closed loop
  double gain_db = 0.0;    // 20 log10((1 + alpha/2) / (1 - alpha/2)); +inf for alpha >= 2
  double phase_deg = 0.0;  // 2 atan(alpha/2) in degrees
  // Where |M| (sigma_max, or the scaled bound) peaks, rad/s (+inf: approached as w -> inf;
  // NaN: closed loop unstable).
  double frequency = std::numeric_limits<double>::quiet_NaN();
};

// The closed forms above; alpha >= 0.
DiskMargin disk_margin_from_alpha(double alpha, double frequency);

// How the crossings of one loop were found on a model: the eigenvalue problems (gain: the
// level-1 pencil of hinf_norm.hpp, whose boundary eigenvalues are the w with |l(jw)| = 1;
// phase: the invariant zeros on the axis of l(s) - l(-s) = 2j Im l(jw), for a discrete loop on its
// Tustin image), each candidate refined by Brent's method to 1e-12 relative, and, independently,
// a log sweep refined until the phase moves by < 5 deg and |l| by < 12% between points, with
// sign-change brackets refined the same way. A crossing from either is reported; `agree` says
// both found the same set.
struct CrossingSearch {
  Index sweep_points = 0;
  double sweep_min_frequency = 0.0, sweep_max_frequency = 0.0;  // rad/s
  Index eigenvalue_crossings = 0;  // gain + phase crossings confirmed from the eigenvalue problems
  Index sweep_crossings = 0;       // gain + phase crossings bracketed by the sweep
  bool agree = true;
  std::string message;
};

struct ChannelMargins {
  ClassicalMargins classical;
  DiskMargin disk;  // loop at a time: alpha_i = 1 / ||M_ii||_inf
  CrossingSearch search;
};

struct MultiLoopDiskMargin {
  // 1 / ||D M D^-1||_inf: a certified lower bound on the multi-loop alpha (not the exact value;
  // mu of a 1 x 1 or a diagonal M needs no D and the bound is then exact).
  DiskMargin bound;
  double alpha_unstructured = 0.0;  // 1 / ||M||_inf (full complex perturbation), <= bound.alpha
  Vector scaling;                   // the diagonal of D (p entries, D_00 = 1)
};

struct MarginOptions {
  // Relative tolerance of the H-inf norms behind the disk margins (hinf_norm).
  double norm_tolerance = 1e-10;
};

struct LoopMargins {
  bool closed_loop_stable = false;
  // Continuous: max Re of the closed-loop poles; discrete: max |pole| (stability_margin).
  double closed_loop_stability_margin = 0.0;
  std::vector<ChannelMargins> channels;  // loop at a time, one per channel (one for SISO)
  // Over all channels: every crossing (channel by channel; channels[i].classical has each
  // channel's own), the margins of smallest |GM| and |PM| and the channels they come from, and the
  // loop-at-a-time disk margin with the smallest alpha.
  ClassicalMargins worst;
  Index worst_gain_channel = 0, worst_phase_channel = 0;
  DiskMargin disk;
  Index worst_disk_channel = 0;
  MultiLoopDiskMargin multiloop;  // for p = 1 equal to the single loop
  double sample_time = 0.0;
  std::string message;  // one line: stability, margins, and any disagreement of the searches
};

// Margins of the loop L (p x p, continuous or discrete, any realization; closed-loop stability is
// decided from the poles of the realization of feedback(L, I), so hidden modes of L count).
// Throws InvalidInput for a non-square or empty L, or bad options.
LoopMargins loop_margins(const StateSpace& L, const MarginOptions& options = {});

// The same for L = G K (G: p x m, K: m x p, same sample time).
LoopMargins loop_margins(const StateSpace& G, const StateSpace& K,
                         const MarginOptions& options = {});

// The SISO loop-at-a-time loop l_i (see the header comment); L square, 0 <= i < p.
StateSpace loop_at_a_time(const StateSpace& L, Index channel);

// The sampled loop with a computation delay: the continuous plant G seen by a discrete
// controller K (sample time Ts > 0) through a zero-order hold, as the discrete loop at the
// sampling instants, L_d = c2d_zoh(G, Ts) z^-N K (exact for the sampled loop; N >= 0 samples of
// delay on the controller output). G may already be discrete with the same Ts.
StateSpace sampled_loop(const StateSpace& G, const StateSpace& K, Index delay_samples);

// N-sample delay z^-N on `channels` signals at sample time Ts (N >= 0, Ts > 0).
StateSpace sample_delay(Index channels, Index delay_samples, double sample_time);

// ---------------------------------------------------------------------------------------------
// Margins on frequency-response samples (measured data): L_k = L(jw_k), p x p, on a grid w_k
// (rad/s, finite, >= 0, strictly increasing, at least 2 points).

// The implemented discrete controller as seen by a continuous plant, per frequency:
//   K(e^{jw Ts}) (1 - e^{-jw Ts}) / (jw Ts) e^{-jw N Ts}
// (the ZOH's frequency response and N samples of computation delay). This is the standard
// approximation of the sampled loop by its fundamental: it ignores aliasing (the plant's
// response at w + 2 pi k / Ts), so it holds for plants that roll off well before pi/Ts.
// K discrete, delay_samples >= 0; w as above.
std::vector<ComplexMatrix> implemented_controller_response(const StateSpace& K, const Vector& w,
                                                           Index delay_samples);

struct GridMarginOptions {
  // The model's loop on the same grid, to decide closed-loop stability of the data by the
  // winding of det(I + L_k) / det(I + L_ref,k) (zero windings: the data's closed loop has as
  // many unstable poles as the reference's, assuming the same unstable open-loop poles).
  const std::vector<ComplexMatrix>* reference = nullptr;
  bool reference_closed_loop_stable = false;
};

struct ChannelGridMargins {
  ClassicalMargins classical;  // crossings interpolated between samples
  DiskMargin disk;             // max over the grid of |M_ii(w_k)| (a grid value)
};

struct GridMargins {
  std::vector<ChannelGridMargins> channels;
  ClassicalMargins worst;
  Index worst_gain_channel = 0, worst_phase_channel = 0;
  DiskMargin disk;  // smallest loop-at-a-time grid alpha
  Index worst_disk_channel = 0;
  // Grid values: 1 / max_k mu_upper(M(w_k)) with a D optimized per frequency, and
  // 1 / max_k sigma_max(M(w_k)).
  MultiLoopDiskMargin multiloop;
  double min_frequency = 0.0, max_frequency = 0.0;  // rad/s
  double resolution_decades = 0.0;                  // largest log10(w_k+1 / w_k)
  double max_phase_step_deg = 0.0;                  // largest change of arg l_i between neighbours
  // |l_i| >= 1 at the top of the grid or <= 1 at its bottom (w > 0) for some channel: a gain
  // crossover may lie outside the grid.
  bool gain_crossover_may_lie_outside = false;
  // arg l_i at the top of the grid, deg in (-180, 180], per channel: phase crossovers above the
  // grid cannot be excluded from data (a delay keeps turning the phase), this says how far off.
  std::vector<double> top_phase_deg;
  // With options.reference: the winding number of det(I + L) / det(I + L_ref) over the grid
  // (mirrored for w < 0), and the stability verdict it implies; nullopt without a reference.
  std::optional<int> winding;
  std::optional<bool> closed_loop_stable;
  std::string message;
};

// Margins on the samples L[k] (p x p, finite) at w[k]. Throws InvalidInput naming the bad
// argument (sizes, grid, NaN).
GridMargins grid_margins(const Vector& w, const std::vector<ComplexMatrix>& L,
                         const GridMarginOptions& options = {});

// Margins of the loop on a measured plant response (at least 2 frequencies):
// L_k = G_meas(jw_k) K_k with K_k = K(jw_k) for a continuous K, or the implemented discrete
// controller above (ZOH and delay_samples of delay) for a discrete K; the continuous model
// G_model on the same grid, with the same K_k, is the winding reference, and
// model_closed_loop_stable the stability of its closed loop (loop_margins). plant: p x m like
// G_model; K: m x p. Throws InvalidInput for other shapes, a discrete G_model, or a delay with a
// continuous K.
GridMargins measured_loop_margins(const FrequencyResponse& plant, const StateSpace& G_model,
                                  const StateSpace& K, Index delay_samples,
                                  bool model_closed_loop_stable);

}  // namespace kestrel::lti
