// lti::connect against interconnections built by hand with series/feedback/vertcat (frequency
// responses to 1e-10 relative), the minimal realization of a stacked interconnection, and every
// refusal (one message naming the block or signal).
#include "kestrel/lti/connect.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "kestrel/lti/transfer_function.hpp"
#include "test_support.hpp"
#include "transfer_eval.hpp"

namespace kestrel::lti {
namespace {

using testing::evaluate_transfer;
using testing::random_matrix;
using testing::random_stable_matrix;
using testing::relative_difference;

using testing::random_stable;

// Frequency responses agree to `tolerance` relative on 30 points of 1e-2 .. 1e2 rad/s.
void expect_same_response(const StateSpace& a, const StateSpace& b, double tolerance = 1e-10) {
  ASSERT_EQ(a.num_inputs(), b.num_inputs());
  ASSERT_EQ(a.num_outputs(), b.num_outputs());
  for (int k = 0; k < 30; ++k) {
    const Complex s(0.0, std::pow(10.0, -2.0 + 4.0 * k / 29.0));
    EXPECT_LT(relative_difference(evaluate_transfer(a, s), evaluate_transfer(b, s)), tolerance)
        << "w = " << s.imag();
  }
}

ConnectBlock block(std::string name, StateSpace model, std::vector<std::string> inputs,
                   std::vector<std::string> outputs) {
  return {std::move(name), std::move(model), std::move(inputs), std::move(outputs)};
}

// The loop r -> e = r - y -> K -> u -> G -> y, both with feedthrough (an algebraic loop).
ConnectSpec unity_feedback(const StateSpace& G, const StateSpace& K) {
  ConnectSpec spec;
  spec.blocks = {block("G", G, {"u"}, {"y"}), block("K", K, {"e"}, {"u"})};
  spec.sums = {parse_sum("e = r - y")};
  spec.inputs = {"r"};
  spec.outputs = {"y", "u", "e"};
  return spec;
}

TEST(Connect, UnityFeedbackLoopMatchesFeedback) {
  const StateSpace G = random_stable(3, 1, 1, 10), K = random_stable(2, 1, 1, 20);
  const ConnectResult r = connect(unity_feedback(G, K));
  EXPECT_EQ(r.states_before, 5);
  EXPECT_EQ(r.states_after, 5);
  EXPECT_EQ(r.system.input_names(), std::vector<std::string>{"r"});
  EXPECT_EQ(r.system.output_names(), (std::vector<std::string>{"y", "u", "e"}));
  const StateSpace I = StateSpace::gain(Matrix::Identity(1, 1));
  const StateSpace T = feedback(G * K, I);  // y = G K (I + G K)^-1 r
  const StateSpace S = feedback(I, G * K);  // e = (I + G K)^-1 r
  expect_same_response(select(r.system, {0}, {0}), T);
  expect_same_response(select(r.system, {1}, {0}), K * S);
  expect_same_response(select(r.system, {2}, {0}), S);
  EXPECT_GT(r.loop_rcond, kWellPosedRcond);
  EXPECT_LT(r.loop_rcond, 1.0);  // D_G D_K != 0: a loop was closed
}

TEST(Connect, VectorSignalsTakeTheirWidthFromTheBlocks) {
  // 2 x 2 plant and controller, one name per vector signal; the sum's width comes from them.
  const StateSpace G = random_stable(3, 2, 2, 30), K = random_stable(2, 2, 2, 40);
  ConnectSpec spec = unity_feedback(G, K);
  spec.outputs = {"y"};
  const ConnectResult r = connect(spec);
  EXPECT_EQ(r.input_widths, std::vector<Index>{2});
  EXPECT_EQ(r.system.input_names(), (std::vector<std::string>{"r(1)", "r(2)"}));
  EXPECT_EQ(r.system.output_names(), (std::vector<std::string>{"y(1)", "y(2)"}));
  expect_same_response(r.system, feedback(G * K, StateSpace::gain(Matrix::Identity(2, 2))));
}

TEST(Connect, TwoLoopCascadeMatchesNestedFeedback) {
  // Outer: e1 = r - y1, u1 = K1 e1; inner: e2 = u1 - y2, u2 = K2 e2, y2 = G2 u2; y1 = G1 y2.
  const StateSpace G1 = random_stable(2, 1, 1, 50), G2 = random_stable(2, 1, 1, 60);
  const StateSpace K1 = random_stable(1, 1, 1, 70), K2 = random_stable(1, 1, 1, 80);
  ConnectSpec spec;
  spec.blocks = {block("K1", K1, {"e1"}, {"u1"}), block("K2", K2, {"e2"}, {"u2"}),
                 block("G2", G2, {"u2"}, {"y2"}), block("G1", G1, {"y2"}, {"y1"})};
  spec.sums = {parse_sum("e1 = r - y1"), parse_sum("e2 = u1 - y2")};
  spec.inputs = {"r"};
  spec.outputs = {"y1", "y2"};
  const ConnectResult r = connect(spec);
  const StateSpace I = StateSpace::gain(Matrix::Identity(1, 1));
  const StateSpace inner = feedback(G2 * K2, I);  // u1 -> y2
  const StateSpace outer = feedback(G1 * inner * K1, I);  // r -> y1
  expect_same_response(select(r.system, {0}, {0}), outer);
  // y2 = inner K1 (r - y1) = inner K1 (I + G1 inner K1)^-1 r.
  expect_same_response(select(r.system, {1}, {0}), inner * K1 * feedback(I, G1 * inner * K1));
  EXPECT_EQ(r.states_before, 6);
}

TEST(Connect, TwoCopiesOfThePlantAreReducedToOne) {
  // z = W1 G u and y = G u with two G blocks: 3 + 2 + 3 stacked states, 5 minimal.
  const StateSpace G = random_stable(3, 1, 1, 90), W1 = random_stable(2, 1, 1, 95);
  ConnectSpec spec;
  spec.blocks = {block("G", G, {"u"}, {"y"}), block("W1", W1, {"y"}, {"z"}),
                 block("G copy", G, {"u"}, {"y2"})};
  spec.inputs = {"u"};
  spec.outputs = {"z", "y2"};
  const ConnectResult r = connect(spec);
  EXPECT_EQ(r.states_before, 8);
  EXPECT_EQ(r.states_after, 5);
  expect_same_response(r.system, vertcat(W1 * G, G));
  ConnectOptions keep;
  keep.minimal = false;
  EXPECT_EQ(connect(spec, keep).states_after, 8);
}

TEST(Connect, StaticAlgebraicLoopIsSolved) {
  // y = 2 u, u = r - y: y = 2/3 r, no states. The loop over (y, u) has M = [0 2; -1 0],
  // (I - M)^-1 = [1 2; -1 1] / 3 (1-norm 1) and 1 + ||M||_1 = 3: loop rcond 1/3.
  ConnectSpec spec;
  spec.blocks = {block("P", StateSpace::gain(Matrix::Constant(1, 1, 2.0)), {"u"}, {"y"})};
  spec.sums = {parse_sum("u = r - y")};
  spec.inputs = {"r"};
  spec.outputs = {"y", "u"};
  const ConnectResult r = connect(spec);
  EXPECT_EQ(r.system.num_states(), 0);
  EXPECT_NEAR(r.system.D()(0, 0), 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(r.system.D()(1, 0), 1.0 / 3.0, 1e-15);
  EXPECT_NEAR(r.loop_rcond, 1.0 / 3.0, 1e-15);
}

TEST(Connect, StaticBlocksFollowTheDynamicBlocksSampleTime) {
  const double ts = 0.01;
  const StateSpace G = transfer_function(Vector::Ones(1), (Vector(2) << 1.0, -0.5).finished(), ts);
  ConnectSpec spec;
  spec.blocks = {block("G", G, {"u"}, {"y"}),
                 block("K", StateSpace::gain(Matrix::Constant(1, 1, 0.3)), {"e"}, {"u"})};
  spec.sums = {parse_sum("e = r - y")};
  spec.inputs = {"r"};
  spec.outputs = {"y"};
  const ConnectResult r = connect(spec);
  EXPECT_EQ(r.system.sample_time(), ts);
  // y[k+1] = 0.5 y + 0.3 (r - y): the closed-loop pole is 0.2.
  ASSERT_EQ(r.system.num_states(), 1);
  EXPECT_NEAR(r.system.A()(0, 0), 0.2, 1e-15);
}

TEST(ParseSum, ReadsSignsAndRejectsMalformedExpressions) {
  const SumJunction s = parse_sum("  e=-r +y- d ");
  EXPECT_EQ(s.output, "e");
  ASSERT_EQ(s.terms.size(), 3u);
  EXPECT_EQ(s.terms[0].signal, "r");
  EXPECT_EQ(s.terms[0].sign, -1);
  EXPECT_EQ(s.terms[1].sign, 1);
  EXPECT_EQ(s.terms[2].signal, "d");
  EXPECT_EQ(s.terms[2].sign, -1);
  EXPECT_EQ(to_string(s), "e = -r + y - d");
  for (const char* bad : {"e r - y", "e = ", "e = r y", "e = r - - y", "e = r -", "1e = r",
                          "e = r - y = z", "e f = r", "e = r * y"}) {
    EXPECT_THROW(parse_sum(bad), InvalidInput) << bad;
  }
}

std::string error_of(const ConnectSpec& spec) {
  try {
    connect(spec);
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

void expect_error(const ConnectSpec& spec, const std::string& fragment) {
  const std::string message = error_of(spec);
  EXPECT_NE(message.find(fragment), std::string::npos) << "message: '" << message << "'";
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

TEST(Connect, RefusesBadInterconnectionsNamingTheBlockOrSignal) {
  const StateSpace G = random_stable(2, 1, 1, 100), K = random_stable(1, 1, 1, 110);
  {
    ConnectSpec spec = unity_feedback(G, K);
    spec.outputs = {"y", "z"};
    expect_error(spec, "outputs: unknown signal 'z' (signals: y, u, e, r)");
  }
  {
    ConnectSpec spec = unity_feedback(G, K);
    spec.sums = {parse_sum("e = r - yy")};
    expect_error(spec, "sum 'e = r - yy': signal 'yy' is never driven");
  }
  {
    ConnectSpec spec = unity_feedback(G, K);
    spec.blocks[1].inputs = {"err"};
    expect_error(spec, "block 'K' inputs: signal 'err' is never driven");
  }
  {
    ConnectSpec spec = unity_feedback(G, K);
    spec.blocks.push_back(block("H", K, {"e"}, {"y"}));
    expect_error(spec, "signal 'y': driven twice: by block 'G' and by block 'H'");
  }
  {
    ConnectSpec spec = unity_feedback(G, K);
    spec.inputs = {"r", "u"};
    expect_error(spec, "signal 'u': driven twice: by block 'K' and by the external inputs");
  }
  {
    ConnectSpec spec = unity_feedback(G, K);
    spec.inputs = {"r", "d"};
    expect_error(spec, "inputs: 'd' is read by no block");
  }
  {
    // A 2 x 2 controller reading the scalar e.
    ConnectSpec spec = unity_feedback(G, K);
    spec.blocks.push_back(block("K2", random_stable(1, 2, 2, 120), {"e"}, {"v"}));
    expect_error(spec, "signal 'e': mismatched widths: 1 (from block 'K' inputs) but 2 at block "
                       "'K2' inputs");
  }
  {
    ConnectSpec spec = unity_feedback(G, K);
    spec.blocks[0].outputs = {"y", "y2"};
    expect_error(spec, "block 'G' outputs: 2 signal name(s) for 1 model outputs");
  }
  {
    const StateSpace discrete(Matrix::Constant(1, 1, 0.5), K.B(), K.C(), K.D(), 0.01);
    ConnectSpec spec = unity_feedback(G, discrete);
    expect_error(spec, "block 'K': sample time 0.01 s, but block 'G' has 0 (continuous)");
  }
  {
    // y = u, u = r + y: I - D_loop = 1 - 1 = 0.
    ConnectSpec spec;
    spec.blocks = {block("P", StateSpace::gain(Matrix::Ones(1, 1)), {"u"}, {"y"}),
                   block("G", G, {"u"}, {"z"})};
    spec.sums = {parse_sum("u = r + y")};
    spec.inputs = {"r"};
    spec.outputs = {"z"};
    expect_error(spec, "algebraic loop through signals y, u: ill-posed");
  }
  {
    ConnectSpec spec = unity_feedback(G, K);
    spec.blocks[0].outputs = {"y-1"};
    expect_error(spec, "expected a signal name");
  }
}

}  // namespace
}  // namespace kestrel::lti
