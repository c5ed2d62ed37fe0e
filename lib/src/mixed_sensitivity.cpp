#include "kestrel/lti/mixed_sensitivity.hpp"

#include <sstream>
#include <string>
#include <vector>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/connect.hpp"

namespace kestrel::lti {

namespace {

void require_weight(const StateSpace& G, const StateSpace& W, const std::string& name,
                    Index inputs, const std::string& what_inputs) {
  if (W.num_inputs() != inputs) {
    std::ostringstream os;
    os << "expected " << inputs << " inputs (" << what_inputs << "), got " << W.num_inputs();
    throw_invalid(name, os.str());
  }
  require_same_sample_time(W, G, name + " and G");
  if (is_stable(W)) return;
  std::ostringstream os;
  os << "unstable weight: pole(s)";
  const ComplexVector p = poles(W);
  for (Index k = 0; k < p.size(); ++k) {
    const bool unstable = W.is_discrete() ? std::abs(p(k)) >= 1.0 : p(k).real() >= 0.0;
    if (unstable) os << " " << format_double(p(k).real()) << (p(k).imag() < 0 ? "" : "+")
                     << format_double(p(k).imag()) << "i";
  }
  os << (W.is_discrete() ? " with |z| >= 1" : " with Re >= 0")
     << " (hinfsyn needs stable weights; move an integrator just inside, e.g. 1/(s + 1e-4))";
  throw_invalid(name, os.str());
}

void append_names(std::vector<std::string>& names, const std::string& name, Index width) {
  if (width == 0) return;
  for (auto& channel : signal_channel_names(name, width)) names.push_back(channel);
}

}  // namespace

AugmentedPlant augw(const StateSpace& G, const StateSpace& W1, const std::optional<StateSpace>& W2,
                    const std::optional<StateSpace>& W3) {
  const Index p = G.num_outputs(), m = G.num_inputs();
  if (p == 0 || m == 0) throw_invalid("G", "expected at least one input and one output");
  require_weight(G, W1, "W1", p, "the outputs of G: W1 weighs e");
  if (W2) require_weight(G, *W2, "W2", m, "the inputs of G: W2 weighs u");
  if (W3) require_weight(G, *W3, "W3", p, "the outputs of G: W3 weighs G u");
  const StateSpace none = StateSpace::gain(Matrix(0, 0), G.sample_time());
  const StateSpace& w2 = W2 ? *W2 : none;
  const StateSpace& w3 = W3 ? *W3 : none;

  const Index nG = G.num_states(), n1 = W1.num_states(), n2 = w2.num_states(),
              n3 = w3.num_states();
  const Index p1 = W1.num_outputs(), p2 = w2.num_outputs(), p3 = w3.num_outputs();
  const Index n = nG + n1 + n2 + n3, nz = p1 + p2 + p3;
  const Index o1 = nG, o2 = nG + n1, o3 = nG + n1 + n2;  // state offsets
  const Matrix& CG = G.C();
  const Matrix& DG = G.D();

  // e = w - CG xG - DG u feeds W1; yG = CG xG + DG u feeds W3.
  Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, p + m), C = Matrix::Zero(nz + p, n),
         D = Matrix::Zero(nz + p, p + m);
  A.topLeftCorner(nG, nG) = G.A();
  B.block(0, p, nG, m) = G.B();

  A.block(o1, 0, n1, nG) = -W1.B() * CG;
  A.block(o1, o1, n1, n1) = W1.A();
  B.block(o1, 0, n1, p) = W1.B();
  B.block(o1, p, n1, m) = -W1.B() * DG;
  C.block(0, 0, p1, nG) = -W1.D() * CG;
  C.block(0, o1, p1, n1) = W1.C();
  D.block(0, 0, p1, p) = W1.D();
  D.block(0, p, p1, m) = -W1.D() * DG;

  if (W2) {
    A.block(o2, o2, n2, n2) = w2.A();
    B.block(o2, p, n2, m) = w2.B();
    C.block(p1, o2, p2, n2) = w2.C();
    D.block(p1, p, p2, m) = w2.D();
  }
  if (W3) {
    A.block(o3, 0, n3, nG) = w3.B() * CG;
    A.block(o3, o3, n3, n3) = w3.A();
    B.block(o3, p, n3, m) = w3.B() * DG;
    C.block(p1 + p2, 0, p3, nG) = w3.D() * CG;
    C.block(p1 + p2, o3, p3, n3) = w3.C();
    D.block(p1 + p2, p, p3, m) = w3.D() * DG;
  }

  C.block(nz, 0, p, nG) = -CG;
  D.block(nz, 0, p, p).setIdentity();
  D.block(nz, p, p, m) = -DG;

  std::vector<std::string> inputs, outputs;
  append_names(inputs, "w", p);
  append_names(inputs, "u", m);
  append_names(outputs, "z1", p1);
  append_names(outputs, "z2", p2);
  append_names(outputs, "z3", p3);
  append_names(outputs, "e", p);
  AugmentedPlant result;
  result.plant = StateSpace(std::move(A), std::move(B), std::move(C), std::move(D),
                            G.sample_time(), std::move(inputs), std::move(outputs));
  result.ncon = m;
  result.nmeas = p;
  return result;
}

}  // namespace kestrel::lti
