// H-inf output-feedback synthesis on the COMPleib DGKF-regular dev plants: Kestrel's
// hinf_output_feedback (relative tolerance 1e-6) side by side with SLICOT SB10AD (JOB = 1,
// bisection, GTOL = 1e-6 x the Kestrel optimum, started at 10x it), when SLICOT is found. Each
// gamma is checked independently: the closed loop (SB10AD's AC..DC, Kestrel's lft_lower) must
// be stable, and its ||T_zw||inf (hinf_norm) is printed next to the gamma claimed.
//
// With --regularize (first argument) both get the same eps-regularized plant where the D12 or
// D21 side is singular (Kestrel's --regularize auto; SB10AD needs full-rank D12,
// D21, so it gets the augmented plant built here by the same rule, with Kestrel's eps). PLANT "all" = every plant
// in the folder up to n = 300.
//
//   build/release/bin/kestrel_hinfsyn_benchmark [--regularize] [COMPleib json folder] [PLANT ...]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "kestrel/benchmarks/data_dir.hpp"
#include "kestrel/io/model_json.hpp"
#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/assumptions.hpp"
#include "kestrel/lti/hinf_norm.hpp"
#include "kestrel/lti/hinf_synthesis.hpp"
#include "kestrel/lti/interconnect.hpp"

#ifdef KESTREL_HAVE_SLICOT
#include "kestrel/reference/slicot.hpp"
#endif

namespace {

using kestrel::Index;
using kestrel::Matrix;
using kestrel::lti::StateSpace;

template <typename F>
double seconds_per_call(F&& call) {
  int calls = 0;
  const auto start = std::chrono::steady_clock::now();
  double elapsed = 0.0;
  do {
    call();
    ++calls;
    elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  } while (elapsed < 0.3 && calls < 50);
  return elapsed / calls;
}

double verified_norm(const StateSpace& loop) {
  if (!kestrel::lti::is_stable(loop)) return std::numeric_limits<double>::infinity();
  return kestrel::lti::hinf_norm(loop).norm;
}

#ifdef KESTREL_HAVE_SLICOT
struct Sb10adRun {
  int info = 0;
  double gamma = 0.0, closed_loop = 0.0;
};

Sb10adRun run_sb10ad(const StateSpace& P, int ncon, int nmeas, double gamma0, double gtol) {
  const int n = static_cast<int>(P.num_states()), m = static_cast<int>(P.num_inputs()),
            np = static_cast<int>(P.num_outputs());
  const int one = 1, job = 1, ld = std::max(1, std::max(n, std::max(m, np)));
  auto padded = [&](const Matrix& M, int rows_ld) {
    Matrix out = Matrix::Zero(rows_ld, std::max<Index>(1, M.cols()));
    out.topLeftCorner(M.rows(), M.cols()) = M;
    return out;
  };
  const Matrix A = padded(P.A(), ld), B = padded(P.B(), ld), C = padded(P.C(), ld),
               D = padded(P.D(), ld);
  Matrix AK(ld, ld), BK(ld, ld), CK(ld, ld), DK(ld, ld), AC(2 * ld, 2 * ld), BC(2 * ld, ld),
      CC(ld, 2 * ld), DC(ld, ld);
  const int ldk = ld, ldc2 = 2 * ld;
  double rcond[4];
  const double actol = 0.0;
  const int liwork = std::max(2 * std::max({n, m - ncon, np - nmeas, ncon, nmeas}), n * n) + 8;
  const int s = n + m + np;
  const int ldwork = 20 * s * s + 1000;
  std::vector<int> iwork(liwork), bwork(2 * n + 8);
  std::vector<double> dwork(ldwork);
  const int lbwork = static_cast<int>(bwork.size());
  Sb10adRun run;
  run.gamma = gamma0;
  sb10ad_(&job, &n, &m, &np, &ncon, &nmeas, &run.gamma, A.data(), &ld, B.data(), &ld, C.data(), &ld,
          D.data(), &ld, AK.data(), &ldk, BK.data(), &ldk, CK.data(), &ldk, DK.data(), &ldk,
          AC.data(), &ldc2, BC.data(), &ldc2, CC.data(), &ld, DC.data(), &ld, rcond, &gtol, &actol,
          iwork.data(), &liwork, dwork.data(), &ldwork, bwork.data(), &lbwork, &run.info);
  (void)one;
  if (run.info == 0) {
    const int nw = m - ncon, nz = np - nmeas;
    const StateSpace loop(AC.topLeftCorner(2 * n, 2 * n), BC.topLeftCorner(2 * n, nw),
                          CC.topLeftCorner(nz, 2 * n), DC.topLeftCorner(nz, nw));
    run.closed_loop = verified_norm(loop);
  }
  return run;
}
#endif

}  // namespace

// The eps-regularized plant of hinf_output_feedback (z += [eps x; eps u] on a singular D12
// side, w += [eps state noise, eps measurement noise] on a singular D21 side).
StateSpace regularized(const StateSpace& P, Index nmeas, Index ncon, double eps, bool* changed) {
  using namespace kestrel::lti;
  const Index n = P.num_states(), nw = P.num_inputs() - ncon, nz = P.num_outputs() - nmeas;
  const Matrix A = P.A(), B1 = P.B().leftCols(nw), B2 = P.B().rightCols(ncon);
  const Matrix C1 = P.C().topRows(nz), C2 = P.C().bottomRows(nmeas);
  const Matrix D11 = P.D().topLeftCorner(nz, nw), D12 = P.D().topRightCorner(nz, ncon);
  const Matrix D21 = P.D().bottomLeftCorner(nmeas, nw), D22 = P.D().bottomRightCorner(nmeas, ncon);
  const bool z_side = !check_full_column_rank("D12", D12, C1).holds ||
                      !check_no_axis_zeros("z", A, B2, C1, D12).holds;
  const bool w_side = !check_full_column_rank("D21", D21.transpose(), B1.transpose()).holds ||
                      !check_no_axis_zeros("w", A, B1, C2, D21).holds;
  *changed = z_side || w_side;
  const Index rz = z_side ? n + ncon : 0, rw = w_side ? n + nmeas : 0;
  Matrix B(n, nw + rw + ncon), C(nz + rz + nmeas, n), D = Matrix::Zero(C.rows(), B.cols());
  B.setZero();
  C.setZero();
  B.leftCols(nw) = B1;
  if (w_side) B.middleCols(nw, n) = eps * Matrix::Identity(n, n);
  B.rightCols(ncon) = B2;
  C.topRows(nz) = C1;
  if (z_side) C.middleRows(nz, n) = eps * Matrix::Identity(n, n);
  C.bottomRows(nmeas) = C2;
  D.topLeftCorner(nz, nw) = D11;
  D.topRightCorner(nz, ncon) = D12;
  if (z_side) D.block(nz + n, nw + rw, ncon, ncon) = eps * Matrix::Identity(ncon, ncon);
  D.bottomLeftCorner(nmeas, nw) = D21;
  if (w_side) D.block(nz + rz, nw + n, nmeas, nmeas) = eps * Matrix::Identity(nmeas, nmeas);
  D.bottomRightCorner(nmeas, ncon) = D22;
  return StateSpace(A, B, C, D);
}

int main(int argc, char** argv) {
  int first = 1;
  const bool regularize = argc > 1 && std::string(argv[1]) == "--regularize";
  if (regularize) ++first;
  const std::filesystem::path dir =
      argc > first ? std::filesystem::path(argv[first]) : kestrel::benchmarks::collection_dir("compleib");
  std::vector<std::string> plants;
  for (int i = first + 1; i < argc; ++i) plants.emplace_back(argv[i]);
  if (plants.empty()) plants = {"AC4", "AC8", "HE5", "NN13", "NN14", "CDP"};
  if (plants.size() == 1 && plants[0] == "all") {
    plants.clear();
    for (const auto& entry : std::filesystem::directory_iterator(dir))
      if (entry.path().extension() == ".json") plants.push_back(entry.path().stem().string());
    std::sort(plants.begin(), plants.end());
  }
  std::printf("%-6s %4s | %13s %13s %13s %9s | %13s %13s %9s %5s | %7s\n", "plant", "n",
              "kestrel gamma", "design gamma", "||T_zw||inf", "seconds", "SB10AD gamma", "||T_zw||inf", "seconds", "info", "ratio");
  for (const std::string& name : plants) {
    const kestrel::io::ModelFile file = kestrel::io::read_model(dir / (name + ".json"));
    const StateSpace& P = file.model;
    if (P.num_states() > 300) continue;
    const Index ncon = file.partition->ncon, nmeas = file.partition->nmeas;
    kestrel::lti::HinfSynthesisOptions options;
    options.relative_tolerance = 1e-6;
    options.suboptimality = 1e-3;
    if (regularize) options.regularization = -1.0;

    kestrel::lti::OutputFeedbackResult result;
    const double t_kestrel = seconds_per_call(
        [&] { result = kestrel::lti::hinf_output_feedback(P, nmeas, ncon, options); });
    // SB10AD gets the plant Kestrel designed for (the same eps, the same singular sides).
    bool changed = false;
    const StateSpace P_reference =
        regularize && result.regularization > 0.0
            ? regularized(P, nmeas, ncon, result.regularization, &changed)
            : P;
    double loop_norm = std::numeric_limits<double>::quiet_NaN();
    if (result.ok())
      loop_norm = verified_norm(kestrel::lti::lft_lower(P, result.controller, nmeas, ncon));
    // gamma_opt, and the gamma the verified controller was designed at (above (1 + 1e-3)
    // gamma_opt when the design point was backed off).
    std::printf("%-6s %4ld | %13.8g %13.8g %13.8g %9.4f |", name.c_str(),
                static_cast<long>(P.num_states()), result.gamma_opt, result.gamma, loop_norm,
                t_kestrel);
#ifdef KESTREL_HAVE_SLICOT
    Sb10adRun sb;
    const double gamma0 = 10.0 * (result.ok() ? result.gamma_opt : 1.0);
    const double gtol = 1e-6 * (result.ok() ? result.gamma_opt : 1.0);
    const double t_slicot = seconds_per_call(
        [&] { sb = run_sb10ad(P_reference, static_cast<int>(ncon), static_cast<int>(nmeas), gamma0, gtol); });
    std::printf(" %13.8g %13.8g %9.4f %5d | %7.2f\n", sb.gamma, sb.closed_loop, t_slicot, sb.info,
                t_kestrel / t_slicot);
#else
    std::printf(" %13s %13s %9s %5s | %7s\n", "-", "-", "-", "-", "-");
#endif
  }
  std::printf(
      "ratio = time(Kestrel) / time(SB10AD); Kestrel's time includes the assumption "
      "checks, the controller and its closed-loop verification.\n");
  return 0;
}
