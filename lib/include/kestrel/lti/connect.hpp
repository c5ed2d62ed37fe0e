// Interconnection of blocks joined by named signals, as MATLAB's connect: every block maps its
// named input signals to its named output signals, summing junctions add signals with signs
// (e = r - y), and the result maps the named external inputs to the named external outputs.
//
// The whole interconnection is built as one system: the blocks are stacked,
//   x' = A x + B v,  w = C x + D v   (v: every block input, w: every block output),
// the signal vector s (every named signal, stacked) satisfies the signal equations
//   s = Fw w + Fs s + Fr r,   v = Ein s,   y = Eout s
// (Fw: which block output drives a signal, Fs: the sums' signs, Fr: the external inputs r), so
//   (I - M) s = Fw C x + Fr r,   M = Fs + Fw D Ein   (M: the algebraic loop gain),
// and the closed system is A + B Ein L C~, ... with L = (I - M)^-1. Finally the minimal
// realization removes the uncontrollable and unobservable parts (minimal_realization).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "kestrel/lti/state_space.hpp"

namespace kestrel::lti {

// A block: a model and the signals it reads and drives. A list with one name per channel
// makes each signal scalar; a single name for a model with several channels makes one vector
// signal of that width. Signal names are identifiers: a letter or '_', then letters, digits,
// '_' or '.'.
struct ConnectBlock {
  std::string name;                  // names the block in messages
  StateSpace model;
  std::vector<std::string> inputs;   // signals read, in the order of the model's inputs
  std::vector<std::string> outputs;  // signals driven, in the order of the model's outputs
};

struct SumTerm {
  std::string signal;
  int sign = 1;  // +1 or -1
};

// output = sum_k sign_k terms_k; every term has the width of the output.
struct SumJunction {
  std::string output;
  std::vector<SumTerm> terms;
};

// "e = r - y", "u = -v + d": an output name, '=', then signed terms (a leading sign may be
// omitted). Throws InvalidInput naming the expression and what is wrong.
SumJunction parse_sum(std::string_view expression);
std::string to_string(const SumJunction& sum);

struct ConnectSpec {
  std::vector<ConnectBlock> blocks;
  std::vector<SumJunction> sums;
  std::vector<std::string> inputs;   // external inputs: driven from outside, in this order
  std::vector<std::string> outputs;  // external outputs: any signals, in this order
};

struct ConnectOptions {
  bool minimal = true;     // false: keep the stacked states
  double tolerance = 0.0;  // rank tolerance of minimal_realization (0: its default)
};

struct ConnectResult {
  // External inputs -> external outputs. Channel names: the signal name for a scalar signal,
  // name(1), name(2), ... for a vector one (signal_channel_names).
  StateSpace system = StateSpace::gain(Matrix(0, 0));
  Index states_before = 0;  // stacked states: the sum of the blocks' orders
  Index states_after = 0;   // after the minimal realization
  std::vector<Index> input_widths, output_widths;  // per external signal
  // Well-posedness of the algebraic loops: min over the loops of
  // 1 / (||(I - M_loop)^-1||_1 (1 + ||M_loop||_1)) (interconnect.hpp); 1 without loops.
  double loop_rcond = 1.0;
};

// Builds the interconnection. Signal widths come from the block outputs that drive them and
// the block inputs that read them, through the sums; a signal no block fixes is scalar.
// Static blocks (no states) take the sample time of the dynamic ones.
// Throws InvalidInput with one line naming the block or signal for: a malformed or empty
// name, a block whose name count fits neither one per channel nor one for all, a signal
// driven twice (two blocks, a block and a sum, an external input and a block, ...), a signal
// read but never driven, an external output that names no signal, an external input that
// nothing reads, widths that disagree, dynamic blocks with different sample times, and an
// algebraic loop whose I - M_loop has loop rcond < kWellPosedRcond (the message names the
// loop's signals).
ConnectResult connect(const ConnectSpec& spec, const ConnectOptions& options = {});

// Channel names of a signal: {name} when width is 1, else name(1) .. name(width).
std::vector<std::string> signal_channel_names(const std::string& name, Index width);

}  // namespace kestrel::lti
