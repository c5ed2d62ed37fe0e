#include "kestrel/lti/connect.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cctype>
#include <functional>
#include <map>
#include <optional>
#include <sstream>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/interconnect.hpp"

namespace kestrel::lti {

namespace {

bool is_signal_name(std::string_view name) {
  if (name.empty() || !(std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_'))
    return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.';
  });
}

void require_signal_name(const std::string& name, const std::string& where) {
  if (!is_signal_name(name))
    throw_invalid(where, "expected a signal name (a letter or '_', then letters, digits, '_' or "
                         "'.'), got '" + name + "'");
}

std::string join(const std::vector<std::string>& names) {
  std::string text;
  for (const auto& name : names) text += (text.empty() ? "" : ", ") + name;
  return text;
}

std::string block_label(const ConnectBlock& block, std::size_t index) {
  return "block '" + (block.name.empty() ? "#" + std::to_string(index + 1) : block.name) + "'";
}

// Widths of the signals named by a block for `channels` model channels: one name per channel
// (each scalar) or one name for all.
std::vector<Index> name_widths(const std::vector<std::string>& names, Index channels,
                               const std::string& where, const char* what) {
  const auto count = static_cast<Index>(names.size());
  if (count == channels) return std::vector<Index>(names.size(), 1);
  if (count == 1 && channels > 1) return {channels};
  std::ostringstream os;
  os << count << " signal name(s) for " << channels << " model " << what
     << " (give one per " << (std::string(what) == "inputs" ? "input" : "output")
     << ", or one name for all)";
  throw_invalid(where + " " + what, os.str());
}

enum class DriverKind { block, sum, external };

struct Signal {
  std::string name;
  Index width = -1;  // -1: not fixed yet
  std::string width_source;
  DriverKind driver = DriverKind::external;
  std::string driver_label;  // "block 'G'", "sum 'e = r - y'", "the external inputs"
  std::size_t driver_index = 0;
  Index driver_offset = 0;  // block: offset in that block's outputs; external: in r
  Index offset = 0;         // in the stacked signal vector s
  bool read = false;
};

class SignalTable {
 public:
  Signal& drive(const std::string& name, DriverKind kind, const std::string& label,
                std::size_t index, const std::string& where) {
    require_signal_name(name, where);
    if (const auto it = index_.find(name); it != index_.end()) {
      throw_invalid("signal '" + name + "'", "driven twice: by " +
                                                 signals_[it->second].driver_label + " and by " +
                                                 label);
    }
    index_.emplace(name, signals_.size());
    Signal s;
    s.name = name;
    s.driver = kind;
    s.driver_label = label;
    s.driver_index = index;
    signals_.push_back(s);
    return signals_.back();
  }

  Signal* find(const std::string& name) {
    const auto it = index_.find(name);
    return it == index_.end() ? nullptr : &signals_[it->second];
  }

  // A signal read by `reader` must be driven by something.
  Signal& read(const std::string& name, const std::string& reader) {
    require_signal_name(name, reader);
    Signal* s = find(name);
    if (s == nullptr)
      throw_invalid(reader, "signal '" + name +
                                "' is never driven (no block output, sum or external input "
                                "of that name)");
    s->read = true;
    return *s;
  }

  // Fixes a width, or checks it against the one already fixed; true when it changed.
  static bool fix_width(Signal& s, Index width, const std::string& source) {
    if (s.width < 0) {
      s.width = width;
      s.width_source = source;
      return true;
    }
    if (s.width != width) {
      std::ostringstream os;
      os << "mismatched widths: " << s.width << " (from " << s.width_source << ") but "
         << width << " at " << source;
      throw_invalid("signal '" + s.name + "'", os.str());
    }
    return false;
  }

  std::vector<Signal>& all() { return signals_; }

 private:
  std::vector<Signal> signals_;
  std::map<std::string, std::size_t> index_;
};

// Strongly connected components of the directed graph with an edge j -> i where M(i, j) != 0
// (Tarjan 1972), each with the flag whether it holds a cycle.
struct Component {
  std::vector<Index> nodes;
  bool cyclic = false;
};

std::vector<Component> loop_components(const Matrix& M) {
  const Index n = M.rows();
  std::vector<Index> order(n, -1), low(n, 0), stack;
  std::vector<bool> on_stack(n, false);
  std::vector<Component> components;
  Index counter = 0;
  std::function<void(Index)> visit = [&](Index v) {
    order[v] = low[v] = counter++;
    stack.push_back(v);
    on_stack[v] = true;
    for (Index w = 0; w < n; ++w) {
      if (M(w, v) == 0.0) continue;  // s_w depends on s_v
      if (order[w] < 0) {
        visit(w);
        low[v] = std::min(low[v], low[w]);
      } else if (on_stack[w]) {
        low[v] = std::min(low[v], order[w]);
      }
    }
    if (low[v] != order[v]) return;
    Component c;
    Index w = -1;
    do {
      w = stack.back();
      stack.pop_back();
      on_stack[w] = false;
      c.nodes.push_back(w);
    } while (w != v);
    std::sort(c.nodes.begin(), c.nodes.end());
    c.cyclic = c.nodes.size() > 1 || M(v, v) != 0.0;
    components.push_back(std::move(c));
  };
  for (Index v = 0; v < n; ++v)
    if (order[v] < 0) visit(v);
  return components;
}

Matrix block_diagonal(const std::vector<const Matrix*>& blocks) {
  Index rows = 0, cols = 0;
  for (const Matrix* b : blocks) rows += b->rows(), cols += b->cols();
  Matrix M = Matrix::Zero(rows, cols);
  rows = cols = 0;
  for (const Matrix* b : blocks) {
    M.block(rows, cols, b->rows(), b->cols()) = *b;
    rows += b->rows();
    cols += b->cols();
  }
  return M;
}

}  // namespace

std::vector<std::string> signal_channel_names(const std::string& name, Index width) {
  if (width == 1) return {name};
  std::vector<std::string> names;
  for (Index k = 1; k <= width; ++k) names.push_back(name + "(" + std::to_string(k) + ")");
  return names;
}

SumJunction parse_sum(std::string_view expression) {
  const std::string text(expression);
  const std::string where = "sum '" + text + "'";
  const auto equals = text.find('=');
  if (equals == std::string::npos || text.find('=', equals + 1) != std::string::npos)
    throw_invalid(where, "expected 'output = [+|-] signal {+|- signal}' such as 'e = r - y'");
  // Tokens: "+", "-" and names (anything else between blanks and signs).
  auto tokenize = [](const std::string& part) {
    std::vector<std::string> tokens;
    std::string name;
    auto flush = [&] {
      if (!name.empty()) tokens.push_back(name);
      name.clear();
    };
    for (const char c : part) {
      if (c == ' ' || c == '\t') {
        flush();
      } else if (c == '+' || c == '-') {
        flush();
        tokens.emplace_back(1, c);
      } else {
        name += c;
      }
    }
    flush();
    return tokens;
  };
  const std::vector<std::string> lhs = tokenize(text.substr(0, equals));
  if (lhs.size() != 1) throw_invalid(where, "expected one output signal before '='");
  SumJunction sum;
  sum.output = lhs.front();
  require_signal_name(sum.output, where + ": output");
  const std::vector<std::string> rhs = tokenize(text.substr(equals + 1));
  int sign = 1;
  bool signed_term = false;  // a sign was read since the last name
  for (const std::string& token : rhs) {
    if (token == "+" || token == "-") {
      if (signed_term) throw_invalid(where, "two signs in a row");
      sign = token == "-" ? -1 : 1;
      signed_term = true;
      continue;
    }
    if (!signed_term && !sum.terms.empty())
      throw_invalid(where, "expected '+' or '-' between '" + sum.terms.back().signal + "' and '" +
                               token + "'");
    require_signal_name(token, where + ": term");
    sum.terms.push_back({token, sign});
    sign = 1;
    signed_term = false;
  }
  if (signed_term) throw_invalid(where, "a sign without a signal after it");
  if (sum.terms.empty()) throw_invalid(where, "expected at least one signal after '='");
  return sum;
}

std::string to_string(const SumJunction& sum) {
  std::string text = sum.output + " =";
  for (std::size_t k = 0; k < sum.terms.size(); ++k) {
    const bool minus = sum.terms[k].sign < 0;
    if (k == 0)
      text += minus ? " -" + sum.terms[k].signal : " " + sum.terms[k].signal;
    else
      text += (minus ? " - " : " + ") + sum.terms[k].signal;
  }
  return text;
}

ConnectResult connect(const ConnectSpec& spec, const ConnectOptions& options) {
  if (spec.blocks.empty() && spec.sums.empty()) throw_invalid("connect", "no blocks and no sums");
  if (spec.inputs.empty()) throw_invalid("inputs", "no external inputs named");
  if (spec.outputs.empty()) throw_invalid("outputs", "no external outputs named");

  // Sample time: the dynamic blocks agree; static ones follow them.
  std::optional<std::pair<double, std::string>> sample_time;
  for (std::size_t b = 0; b < spec.blocks.size(); ++b) {
    const StateSpace& model = spec.blocks[b].model;
    if (model.is_static()) continue;
    const std::string label = block_label(spec.blocks[b], b);
    if (!sample_time) {
      sample_time.emplace(model.sample_time(), label);
    } else if (model.sample_time() != sample_time->first) {
      auto describe = [](double ts) {
        return ts == 0.0 ? std::string("0 (continuous)") : format_double(ts) + " s";
      };
      throw_invalid(label, "sample time " + describe(model.sample_time()) + ", but " +
                               sample_time->second + " has " + describe(sample_time->first) +
                               ": a sample-time mixture (every dynamic block needs the same)");
    }
  }
  const double ts = sample_time ? sample_time->first : 0.0;

  // Drivers: block outputs, sums, external inputs.
  SignalTable table;
  std::vector<std::vector<Index>> output_widths(spec.blocks.size()), input_widths;
  for (std::size_t b = 0; b < spec.blocks.size(); ++b) {
    const ConnectBlock& block = spec.blocks[b];
    const std::string label = block_label(block, b);
    output_widths[b] = name_widths(block.outputs, block.model.num_outputs(), label, "outputs");
    Index offset = 0;
    for (std::size_t k = 0; k < block.outputs.size(); ++k) {
      Signal& s = table.drive(block.outputs[k], DriverKind::block, label, b, label + " outputs");
      s.driver_offset = offset;
      SignalTable::fix_width(s, output_widths[b][k], label + " outputs");
      offset += output_widths[b][k];
    }
  }
  std::vector<std::string> sum_labels;
  for (std::size_t k = 0; k < spec.sums.size(); ++k) {
    sum_labels.push_back("sum '" + to_string(spec.sums[k]) + "'");
    if (spec.sums[k].terms.empty()) throw_invalid(sum_labels[k], "no terms");
    table.drive(spec.sums[k].output, DriverKind::sum, sum_labels[k], k, sum_labels[k]);
  }
  for (std::size_t k = 0; k < spec.inputs.size(); ++k)
    table.drive(spec.inputs[k], DriverKind::external, "the external inputs", k, "inputs");

  // Readers: block inputs fix widths; sums make their terms as wide as their output.
  input_widths.resize(spec.blocks.size());
  for (std::size_t b = 0; b < spec.blocks.size(); ++b) {
    const ConnectBlock& block = spec.blocks[b];
    const std::string label = block_label(block, b);
    input_widths[b] = name_widths(block.inputs, block.model.num_inputs(), label, "inputs");
    for (std::size_t k = 0; k < block.inputs.size(); ++k) {
      Signal& s = table.read(block.inputs[k], label + " inputs");
      SignalTable::fix_width(s, input_widths[b][k], label + " inputs");
    }
  }
  for (std::size_t k = 0; k < spec.sums.size(); ++k)
    for (const SumTerm& term : spec.sums[k].terms) {
      if (term.sign != 1 && term.sign != -1)
        throw_invalid(sum_labels[k], "term '" + term.signal + "': sign must be +1 or -1");
      table.read(term.signal, sum_labels[k]);
    }
  for (const std::string& name : spec.outputs) {
    require_signal_name(name, "outputs");
    Signal* s = table.find(name);
    if (s == nullptr) {
      std::vector<std::string> known;
      for (const Signal& t : table.all()) known.push_back(t.name);
      throw_invalid("outputs", "unknown signal '" + name + "' (signals: " + join(known) + ")");
    }
    s->read = true;
  }
  for (const std::string& name : spec.inputs)
    if (!table.find(name)->read)
      throw_invalid("inputs", "'" + name + "' is read by no block, sum or external output");

  // Widths through the sums until nothing changes; what stays open is scalar.
  auto propagate = [&] {
    for (bool changed = true; changed;) {
      changed = false;
      for (std::size_t k = 0; k < spec.sums.size(); ++k) {
        Signal& out = *table.find(spec.sums[k].output);
        for (const SumTerm& term : spec.sums[k].terms) {
          Signal& in = *table.find(term.signal);
          if (in.width >= 0)
            changed |= SignalTable::fix_width(out, in.width, sum_labels[k] + " term '" +
                                                                 term.signal + "'");
          if (out.width >= 0)
            changed |= SignalTable::fix_width(in, out.width, sum_labels[k]);
        }
      }
    }
  };
  propagate();
  for (Signal& s : table.all())
    if (s.width < 0) SignalTable::fix_width(s, 1, "the default (no block fixes it)");
  propagate();

  std::vector<Signal>& signals = table.all();
  Index total = 0;
  for (Signal& s : signals) {
    s.offset = total;
    total += s.width;
  }

  // Stacked blocks.
  std::vector<const Matrix*> As, Bs, Cs, Ds;
  std::vector<Index> state_offset, input_offset, output_offset;
  Index n = 0, nv = 0, nw = 0;
  for (const ConnectBlock& block : spec.blocks) {
    As.push_back(&block.model.A());
    Bs.push_back(&block.model.B());
    Cs.push_back(&block.model.C());
    Ds.push_back(&block.model.D());
    state_offset.push_back(n);
    input_offset.push_back(nv);
    output_offset.push_back(nw);
    n += block.model.num_states();
    nv += block.model.num_inputs();
    nw += block.model.num_outputs();
  }
  const Matrix A = block_diagonal(As), B = block_diagonal(Bs), C = block_diagonal(Cs),
               D = block_diagonal(Ds);

  // Signal equations s = Fw w + Fs s + Fr r, v = Ein s, y = Eout s.
  Index nr = 0, ny = 0;
  ConnectResult result;
  std::vector<std::string> input_names, output_names;
  for (const std::string& name : spec.inputs) {
    const Signal& s = *table.find(name);
    result.input_widths.push_back(s.width);
    for (auto& c : signal_channel_names(name, s.width)) input_names.push_back(c);
    nr += s.width;
  }
  for (const std::string& name : spec.outputs) {
    const Signal& s = *table.find(name);
    result.output_widths.push_back(s.width);
    for (auto& c : signal_channel_names(name, s.width)) output_names.push_back(c);
    ny += s.width;
  }
  Matrix Fw = Matrix::Zero(total, nw), Fs = Matrix::Zero(total, total),
         Fr = Matrix::Zero(total, nr), Ein = Matrix::Zero(nv, total),
         Eout = Matrix::Zero(ny, total);
  Index r_offset = 0;
  for (const std::string& name : spec.inputs) {
    const Signal& s = *table.find(name);
    Fr.block(s.offset, r_offset, s.width, s.width).setIdentity();
    r_offset += s.width;
  }
  for (const Signal& s : signals)
    if (s.driver == DriverKind::block)
      Fw.block(s.offset, output_offset[s.driver_index] + s.driver_offset, s.width, s.width)
          .setIdentity();
  for (const SumJunction& sum : spec.sums) {
    const Signal& out = *table.find(sum.output);
    for (const SumTerm& term : sum.terms) {
      const Signal& in = *table.find(term.signal);
      Fs.block(out.offset, in.offset, out.width, out.width).diagonal().array() +=
          static_cast<double>(term.sign);
    }
  }
  for (std::size_t b = 0; b < spec.blocks.size(); ++b) {
    Index v = input_offset[b];
    for (const std::string& name : spec.blocks[b].inputs) {
      const Signal& s = *table.find(name);
      Ein.block(v, s.offset, s.width, s.width).setIdentity();
      v += s.width;
    }
  }
  Index y_offset = 0;
  for (const std::string& name : spec.outputs) {
    const Signal& s = *table.find(name);
    Eout.block(y_offset, s.offset, s.width, s.width).setIdentity();
    y_offset += s.width;
  }

  // Algebraic loops: I - M is block triangular over the strongly connected components of M's
  // graph, so it is singular exactly when one component's I - M_cc is; that one is named.
  const Matrix M = Fs + Fw * D * Ein;
  std::vector<std::string> channel_signal(static_cast<std::size_t>(total));
  for (const Signal& s : signals)
    for (Index k = 0; k < s.width; ++k) channel_signal[s.offset + k] = s.name;
  auto loop_signals = [&](const std::vector<Index>& nodes) {
    std::vector<std::string> names;
    for (Index i : nodes)
      if (std::find(names.begin(), names.end(), channel_signal[i]) == names.end())
        names.push_back(channel_signal[i]);
    return join(names);
  };
  std::vector<Index> all_loop_nodes;
  for (const Component& c : loop_components(M)) {
    if (!c.cyclic) continue;
    const auto k = static_cast<Index>(c.nodes.size());
    Matrix Mc(k, k);
    for (Index i = 0; i < k; ++i)
      for (Index j = 0; j < k; ++j) Mc(i, j) = M(c.nodes[i], c.nodes[j]);
    const double rcond = loop_rcond(Mc);
    if (!(rcond >= kWellPosedRcond)) {
      std::ostringstream os;
      os << "ill-posed: I - D_loop is singular or badly conditioned (loop rcond " << rcond
         << " < " << kWellPosedRcond << ")";
      throw_invalid("algebraic loop through signals " + loop_signals(c.nodes), os.str());
    }
    result.loop_rcond = std::min(result.loop_rcond, rcond);
    all_loop_nodes.insert(all_loop_nodes.end(), c.nodes.begin(), c.nodes.end());
  }
  const double whole = loop_rcond(M);
  if (!(whole >= kWellPosedRcond)) {  // each loop passed, their coupling did not
    std::ostringstream os;
    os << "ill-posed: I - D_loop of the coupled loops is badly conditioned (loop rcond " << whole
       << " < " << kWellPosedRcond << ")";
    throw_invalid("algebraic loops through signals " + loop_signals(all_loop_nodes), os.str());
  }

  // s = L (Fw C x + Fr r), L = (I - M)^-1.
  const Eigen::PartialPivLU<Matrix> lu(Matrix::Identity(total, total) - M);
  const Matrix Sx = n > 0 ? Matrix(lu.solve(Fw * C)) : Matrix(total, 0);
  const Matrix Sr = lu.solve(Fr);
  const Matrix BE = B * Ein;
  StateSpace stacked(A + BE * Sx, BE * Sr, Eout * Sx, Eout * Sr, ts, input_names, output_names);
  result.states_before = n;
  result.system = options.minimal ? minimal_realization(stacked, options.tolerance)
                                  : std::move(stacked);
  result.states_after = result.system.num_states();
  return result;
}

}  // namespace kestrel::lti
