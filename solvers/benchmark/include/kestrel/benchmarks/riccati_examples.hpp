// Benchmark Riccati equations: the CAREX collection (Benner-Laub-Mehrmann 1995, version 2.0
// of Abels-Benner 1999, SLICOT BB01AD numbering, 21 examples in groups 1-4) and the DAREX
// collection (same authors, BB02AD numbering, 19 examples), plus random stabilizable systems.
//
// Each generator returns the equation as a solvers::RiccatiProblem in the (A, B, Q, R, S)
// form (G = B R^-1 B'), with the exact stabilizing solution where the collection gives one.
// Groups: 1 fixed, 2 parameter eps, 3 scalable, 4 scalable with parameters. Examples CAREX
// 1.3-1.6, 2.9, 4.4 and DAREX 1.5-1.8, 1.10, 1.11, 1.13 read the collection's data files
// (BB01xxx.dat / BB02xxx.dat, Fortran D-exponent numbers, row by row).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "kestrel/solvers/riccati.hpp"

namespace kestrel::benchmarks {

struct RiccatiExample {
  std::string name;                // "carex 2.3", "darex 1.13", "random care n=100 seed=1"
  std::string title;               // source, e.g. "Kenney/Laub/Wette 1989, Ex.2"
  bool discrete = false;           // DARE (true) or CARE
  int group = 0;                   // 1..4 (0 for random problems)
  int number = 0;                  // number inside the group
  std::vector<double> parameters;  // the real parameters used (eps, q, r, ...), in collection order
  Index scale = 0;                 // the size parameter used (l or n) for groups 3, 4; 0 otherwise
  solvers::RiccatiProblem problem;
  Matrix X;  // exact stabilizing solution, or empty when the collection gives none
             // (DAREX 1.4: corrected, see riccati_examples.cpp)
};

// Example selection and its parameters; empty vectors / scale 0 mean the collection's defaults.
struct ExampleOptions {
  std::vector<double> parameters;  // CAREX 2.x: {eps}; 4.1: {q, r}; 4.2: {a, b, c, b1, b2, c1, c2};
                                   // 4.3: {mu, delta, kappa}; DAREX 2.1, 4.1: {r};
                                   // 2.2-2.4: {eps}; 2.5: {tau, D, K, r}
  Index scale = 0;                 // CAREX 3.1: l (n = 2l-1); 3.2, 4.1, 4.2: n; 4.3: l (n = 2l);
                                   // DAREX 4.1: n
  std::filesystem::path data_dir;  // empty: default_riccati_data_dir()
};

// The folder holding BB01xxx.dat / BB02xxx.dat: $KESTREL_RICCATI_DATA if set, else the bundled
// data/slicot (collection_dir("slicot") of data_dir.hpp).
std::filesystem::path default_riccati_data_dir();

// (group, number) of every example, in collection order. CAREX 2.9 (IFAC B-767 flutter
// benchmark) is its state-feedback CARE; the Kalman-filter variant is not generated.
std::vector<std::pair<int, int>> carex_examples();
std::vector<std::pair<int, int>> darex_examples();

// True when the example reads a data file.
bool carex_needs_data(int group, int number);
bool darex_needs_data(int group, int number);

// Builds CAREX / DAREX example group.number. Throws InvalidInput for an unknown example or
// out-of-range parameters, std::runtime_error when its data file is missing or malformed.
RiccatiExample carex(int group, int number, const ExampleOptions& options = {});
RiccatiExample darex(int group, int number, const ExampleOptions& options = {});

// Random stabilizable and detectable problems with a fixed seed: A = random n x n Gaussian
// shifted so that about a third of its eigenvalues are unstable (CARE: Re > 0; DARE: |.| > 1),
// B n x m Gaussian (generically controllable), Q = C'C with C p x n Gaussian (p = m),
// R = I. Exact X is unknown.
RiccatiExample random_care(Index n, Index m, std::uint64_t seed);
RiccatiExample random_dare(Index n, Index m, std::uint64_t seed);

// Scales a CARE example's data so that the Hamiltonian is badly scaled: A -> A,
// B -> B / sqrt(s) (G -> G / s), Q -> s Q, hence X -> s X; used for the scaled CAREX 3.2, 4.2,
// 4.3 runs.
RiccatiExample scaled(const RiccatiExample& example, double s);

// Reads all numbers of a collection data file (Fortran "1.0D+00" or plain form, any layout).
std::vector<double> read_data_numbers(const std::filesystem::path& file);

}  // namespace kestrel::benchmarks

namespace kestrel::benchmarks {

// Relative residual of a candidate X, computed independently of the solvers:
// CARE ||Res||_F / (||Q||_F + 2 ||A||_F ||E||_F ||X||_F + ||X||_F^2 ||G||_F), G = B R^-1 B'
// (the quadratic term's norm when R is singular); DARE ||Res||_F / (||Q|| + ||A'XA|| +
// ||E'XE|| + ||(A'XB + S) (R + B'XB)^-1 (B'XA + S')||). B/R or G form; S, E optional.
double riccati_relative_residual(const solvers::RiccatiProblem& problem, const Matrix& X,
                                 bool discrete);

}  // namespace kestrel::benchmarks
