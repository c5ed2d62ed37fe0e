// The parametrized CAREX and DAREX examples over their parameter ranges, to the bad ends
// (eps -> 0 or -> oo, the vehicle strings and scalable examples at large sizes): each is
// solved by `auto` to a small relative residual, or returned with a status that says why
// double precision cannot certify it. A solution exists for every parameter swept, so
// no_stabilizing_solution is never a true answer here.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "kestrel/benchmarks/riccati_examples.hpp"
#include "kestrel/solvers/riccati.hpp"

namespace kestrel {
namespace {

using benchmarks::ExampleOptions;
using benchmarks::RiccatiExample;
using solvers::RiccatiResult;
using solvers::Status;

struct Outcome {
  std::string name;
  RiccatiResult result;
};

Outcome run(const RiccatiExample& e, const std::string& tag) {
  return {e.name + " " + tag,
          e.discrete ? solvers::solve_dare(e.problem) : solvers::solve_care(e.problem)};
}

// ok with the residual target, or a status that is not a (false) refusal and whose message
// names the reason. Returns whether it was solved.
bool expect_solved_or_explained(const Outcome& o, double residual) {
  const RiccatiResult& r = o.result;
  EXPECT_NE(r.status, Status::no_stabilizing_solution) << o.name << ": " << r.message;
  EXPECT_NE(r.status, Status::not_converged) << o.name << ": " << r.message;
  if (r.ok()) {
    EXPECT_LE(r.relative_residual, residual) << o.name << " via " << r.method;
    EXPECT_LE(r.componentwise_residual, 1e-8) << o.name << " via " << r.method;
    return true;
  }
  EXPECT_FALSE(r.message.empty()) << o.name;
  return false;
}

ExampleOptions with(double parameter) {
  ExampleOptions o;
  o.parameters = {parameter};
  return o;
}

struct Family {
  int group, number;
  int from, to;  // decades of the parameter swept
};

// The eps families: each from 1 to 12 decades towards its bad end.
TEST(RiccatiSweep, CarexEpsFamiliesAreSolvedOrExplained) {
  const Family families[] = {{2, 1, -12, 0}, {2, 3, 0, 12}, {2, 4, -12, 0}, {2, 5, -12, -1},
                             {2, 6, 0, 12},  {2, 7, -12, 0}, {2, 8, -12, 0}};
  int solved = 0, total = 0;
  for (const Family& f : families)
    for (int p = f.from; p <= f.to; p += 2) {
      const Outcome o = run(benchmarks::carex(f.group, f.number, with(std::pow(10.0, p))),
                            "eps=1e" + std::to_string(p));
      solved += expect_solved_or_explained(o, 1e-13);
      ++total;
    }
  // Measured: everything but 2.5 at eps = 1e-10 (Hamiltonian pair +-1e-10 +- i, within its
  // bound 6e-8 of the axis), 2.7 at 1e-12 (closed-loop eigenvalue -0.25 with a bound of 0.99)
  // and 2.8 at 1e-8 .. 1e-12 (closed-loop pair at -eps^2/2 +- i, within 1e-15 of the axis).
  EXPECT_GE(solved, total - 5);
}

// CAREX 2.2 (R singular as eps -> 0): the CARE's residual holds R^-1, so it is evaluated
// to eps / rcond(R) at best; the status still certifies, the residual limit follows R.
TEST(RiccatiSweep, Carex22WithNearlySingularR) {
  for (int p = -12; p <= 0; p += 2) {
    const Outcome o = run(benchmarks::carex(2, 2, with(std::pow(10.0, p))), "eps=1e" + std::to_string(p));
    const double limit = std::max(1e-13, 1e3 * 2.2e-16 / std::pow(10.0, p));
    EXPECT_TRUE(expect_solved_or_explained(o, limit)) << o.name;
  }
}

TEST(RiccatiSweep, DarexFamiliesAreSolved) {
  const Family families[] = {{2, 1, -12, 12}, {2, 2, 0, 12}, {2, 3, 0, 12}, {2, 4, 0, 12}};
  for (const Family& f : families)
    for (int p = f.from; p <= f.to; p += 2) {
      const Outcome o = run(benchmarks::darex(f.group, f.number, with(std::pow(10.0, p))),
                            "parameter=1e" + std::to_string(p));
      EXPECT_TRUE(expect_solved_or_explained(o, 1e-13)) << o.name;
    }
  for (double tau : {1.0, 1e4, 1e8, 1e12}) {
    ExampleOptions o;
    o.parameters = {tau, 1.0, 1.0, 0.25};
    EXPECT_TRUE(expect_solved_or_explained(run(benchmarks::darex(2, 5, o), "tau"), 1e-13));
  }
}

// The scalable examples at their default and larger sizes: the vehicle string (3.1), the
// heat-flow and string examples solve; the n-fold integrator (4.1) solves at its default
// n = 21 and, past it, is reported as too ill-conditioned rather than as unsolvable.
TEST(RiccatiSweep, ScalableExamplesAtLargeSizes) {
  for (int l : {2, 10, 20, 50, 100}) {
    ExampleOptions o;
    o.scale = l;
    EXPECT_TRUE(expect_solved_or_explained(run(benchmarks::carex(3, 1, o), "l"), 1e-13)) << l;
  }
  for (int n : {2, 64, 200}) {
    ExampleOptions o;
    o.scale = n;
    EXPECT_TRUE(expect_solved_or_explained(run(benchmarks::carex(3, 2, o), "n"), 1e-13)) << n;
    EXPECT_TRUE(expect_solved_or_explained(run(benchmarks::carex(4, 2, o), "n"), 1e-13)) << n;
    EXPECT_TRUE(expect_solved_or_explained(run(benchmarks::darex(4, 1, o), "n"), 1e-13)) << n;
  }
  for (int l : {2, 30, 100}) {
    ExampleOptions o;
    o.scale = l;
    EXPECT_TRUE(expect_solved_or_explained(run(benchmarks::carex(4, 3, o), "l"), 1e-13)) << l;
  }
  ExampleOptions o;
  o.scale = 64;
  const Outcome integrator = run(benchmarks::carex(4, 1, o), "n=64");
  EXPECT_FALSE(expect_solved_or_explained(integrator, 1e-13));
  EXPECT_EQ(integrator.result.status, Status::ill_conditioned);
  EXPECT_NE(integrator.result.message.find("yet a stabilizing solution exists"), std::string::npos)
      << integrator.result.message;
}

// A true refusal is confirmed with its reason: the unstable mode s = 1 is uncontrollable.
TEST(RiccatiSweep, UncontrollableUnstableModeIsRefusedAndNamed) {
  solvers::RiccatiProblem p;
  p.A = Matrix(2, 2);
  p.A << 1.0, 0.0, 0.0, -1.0;
  p.B = Matrix(2, 1);
  p.B << 0.0, 1.0;
  p.Q = Matrix::Identity(2, 2);
  p.R = Matrix::Identity(1, 1);
  const RiccatiResult r = solvers::solve_care(p);
  EXPECT_EQ(r.status, Status::no_stabilizing_solution) << r.message;
  EXPECT_NE(r.message.find("confirmed: (A, B) is not stabilizable"), std::string::npos) << r.message;
}

// An eigenvalue within its error bound of the axis is neither certified nor refuted: CAREX
// 2.7 at eps = 1e-12 comes back ill_conditioned with its X, not as "no stabilizing solution".
TEST(RiccatiSweep, UncertainClosedLoopIsIllConditionedNotARefusal) {
  const Outcome o = run(benchmarks::carex(2, 7, with(1e-12)), "eps=1e-12");
  EXPECT_EQ(o.result.status, Status::ill_conditioned) << o.result.message;
  EXPECT_EQ(o.result.X.rows(), 4);
  EXPECT_NE(o.result.message.find("cannot be certified stabilizing"), std::string::npos)
      << o.result.message;
}

}  // namespace
}  // namespace kestrel
