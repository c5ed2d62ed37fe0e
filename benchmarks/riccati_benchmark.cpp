// Riccati benchmark: Kestrel's backends side by side with SLICOT's SB02MD (Schur, SCAL = 'N'),
// SB02OD (extended pencil) and SB02RD (Schur with condition and error estimates), on CAREX
// and DAREX defaults, on random stabilizable systems (n = 100, 200, 400, 800 by default) and on
// scaled CAREX 3.2 / 4.2 / 4.3. SLICOT (Debian's GPL build) is linked only into this program,
// never into Kestrel's libraries or the kestrel executable.
//
// Usage: kestrel_riccati_benchmark [--sizes 100,200,400,800] [--methods auto,schur,...]
//                                  [--skip-random] [--skip-collections]
//        kestrel_riccati_benchmark --ratios [--sizes ...] [--repeat 3]: auto / SB02MD time
//        ratios, interleaved and repeated (random, CAREX 3.2, 4.2, 4.3 at size n).
//        --default-heap: leave glibc's heap policy as it is (the kestrel executable, and by
//        default this benchmark, keep freed memory for reuse: memory_policy.hpp); both
//        Kestrel and SLICOT run under the same policy in the same process.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "kestrel/benchmarks/riccati_harness.hpp"
#include "kestrel/solvers/memory_policy.hpp"

#ifdef KESTREL_HAVE_SLICOT
#include "kestrel/reference/slicot.hpp"
#endif

namespace kb = kestrel::benchmarks;
using kestrel::Index;
using kestrel::Matrix;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

#ifdef KESTREL_HAVE_SLICOT
Matrix g_matrix(const kestrel::solvers::RiccatiProblem& p) {
  return p.B * p.R.partialPivLu().solve(p.B.transpose());
}

template <typename F>
kb::BenchmarkRow timed(const kb::RiccatiExample& e, const char* backend, F&& call) {
  kb::BenchmarkRow row;
  row.example = e.name;
  row.n = e.problem.A.rows();
  row.backend = backend;
  row.error_bound = row.rcond = kNaN;
  Matrix X;
  int info = 0;
  const auto start = std::chrono::steady_clock::now();
  call(X, info, row);
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  row.status = info == 0 ? "ok" : "info=" + std::to_string(info);
  kb::complete_row(e, info == 0 ? X : Matrix(), row);
  return row;
}

// SB02MD: Laub's Schur method on the Hamiltonian / symplectic matrix, no scaling. The DARE form
// needs R nonsingular and S = 0 (G = B R^-1 B'); A must be nonsingular for DICO = 'D'.
kb::BenchmarkRow run_sb02md(const kb::RiccatiExample& e) {
  return timed(e, "SB02MD", [&](Matrix& X, int& info, kb::BenchmarkRow& row) {
    const int n = static_cast<int>(e.problem.A.rows()), n2 = 2 * n;
    Matrix A = e.problem.A, G = g_matrix(e.problem), Q = e.problem.Q;
    Matrix S(n2, n2), U(n2, n2);
    std::vector<double> wr(n2), wi(n2);
    std::vector<int> iwork(n2), bwork(n2);
    const int ldwork = std::max(6 * n, 2) * 16;
    std::vector<double> dwork(ldwork);
    double rcond = 0;
    sb02md_(e.discrete ? "D" : "C", "D", "U", "N", "S", &n, A.data(), &n, G.data(), &n, Q.data(),
            &n, &rcond, wr.data(), wi.data(), S.data(), &n2, U.data(), &n2, iwork.data(),
            dwork.data(), &ldwork, bwork.data(), &info, 1, 1, 1, 1, 1);
    row.rcond = rcond;  // rcond of U11, not of the equation
    X = Q.selfadjointView<Eigen::Upper>();
  });
}

// SB02OD: Arnold-Laub / Van Dooren extended pencil with B, R, S (never forms R^-1).
kb::BenchmarkRow run_sb02od(const kb::RiccatiExample& e) {
  return timed(e, "SB02OD", [&](Matrix& X, int& info, kb::BenchmarkRow& row) {
    const auto& p = e.problem;
    const int n = static_cast<int>(p.A.rows()), m = static_cast<int>(p.B.cols()), pp = 1;
    const int lds = 2 * n + m, n2 = 2 * n;
    const Matrix L = p.S.size() > 0 ? p.S : Matrix::Zero(n, m);
    Matrix Xo(n, n), S(lds, lds), T(lds, n2), U(n2, n2);
    std::vector<double> alfar(n2), alfai(n2), beta(n2);
    std::vector<int> iwork(std::max({1, m, n2})), bwork(n2);
    const int ldwork = std::max({7 * (2 * n + 1) + 16, 16 * n, 2 * n + m, 3 * m}) * 8;
    std::vector<double> dwork(ldwork);
    double rcond = 0, tol = 0;
    sb02od_(e.discrete ? "D" : "C", "B", "N", "U", p.S.size() > 0 ? "N" : "Z", "S", &n, &m, &pp,
            p.A.data(), &n, p.B.data(), &n, p.Q.data(), &n, p.R.data(), &m, L.data(), &n, &rcond,
            Xo.data(), &n, alfar.data(), alfai.data(), beta.data(), S.data(), &lds, T.data(), &lds,
            U.data(), &n2, &tol, iwork.data(), dwork.data(), &ldwork, bwork.data(), &info, 1, 1, 1,
            1, 1, 1);
    row.rcond = rcond;  // rcond of the basis U11
    X = Xo;
  });
}

// SB02RD: Schur method with the Byers/Sun condition estimate and forward-error bound (JOB = 'A').
kb::BenchmarkRow run_sb02rd(const kb::RiccatiExample& e) {
  return timed(e, "SB02RD", [&](Matrix& X, int& info, kb::BenchmarkRow& row) {
    const int n = static_cast<int>(e.problem.A.rows()), n2 = 2 * n;
    Matrix A = e.problem.A, G = g_matrix(e.problem), Q = e.problem.Q, T(n, n), V(n, n), Xo(n, n),
           S(n2, n2);
    std::vector<double> wr(n2), wi(n2);
    std::vector<int> iwork(std::max(n2, n * n)), bwork(n2);
    const int ldwork = std::max(5 + 4 * n * n + 8 * n, 6 * n) * 2 + 64 * n;
    std::vector<double> dwork(ldwork);
    double sep = 0, rcond = 0, ferr = 0;
    sb02rd_("A", e.discrete ? "D" : "C", "D", "N", "U", "N", "S", "N", "O", &n, A.data(), &n,
            T.data(), &n, V.data(), &n, G.data(), &n, Q.data(), &n, Xo.data(), &n, &sep, &rcond,
            &ferr, wr.data(), wi.data(), S.data(), &n2, iwork.data(), dwork.data(), &ldwork,
            bwork.data(), &info, 1, 1, 1, 1, 1, 1, 1, 1, 1);
    row.rcond = rcond;
    row.error_bound = ferr;
    X = Xo.selfadjointView<Eigen::Upper>();
  });
}
#endif

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) items.push_back(item);
  return items;
}

void run_suite(const std::string& title, const std::vector<kb::RiccatiExample>& examples,
               const std::vector<kestrel::solvers::RiccatiMethod>& methods, bool with_slicot) {
  std::vector<kb::BenchmarkRow> rows;
  for (const auto& e : examples) {
    for (const auto method : methods) {
      rows.push_back(kb::run_kestrel(e, method));
      if (method == kestrel::solvers::RiccatiMethod::automatic) {
        // The same solve without the condition estimate: the like-for-like time vs SB02MD/OD.
        kestrel::solvers::RiccatiOptions o;
        o.estimate_condition = false;
        kb::BenchmarkRow fast = kb::run_kestrel(e, method, o);
        fast.backend = "auto-nc";
        rows.push_back(fast);
      }
    }
#ifdef KESTREL_HAVE_SLICOT
    if (with_slicot) {
      const bool g_ok = e.problem.R.fullPivLu().isInvertible() && e.problem.S.size() == 0;
      if (g_ok) rows.push_back(run_sb02md(e));
      rows.push_back(run_sb02od(e));
      if (g_ok) rows.push_back(run_sb02rd(e));
    }
#else
    (void)with_slicot;
#endif
    std::cerr << "." << std::flush;
  }
  std::cerr << "\n";
  std::cout << "== " << title << " (ratios: time and relres / SB02MD)\n"
            << kb::format_riccati_table(rows, with_slicot ? "SB02MD" : "auto") << "\n";
}

#ifdef KESTREL_HAVE_SLICOT
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The speed target of issue 3: auto (with and without the condition estimate) against SB02MD
// on the same problem in the same process, interleaved, `repeat` times; medians and ratios.
// SB02MD returns X and rcond(U11) only, like auto without the estimate ("nc"); SB02RD
// (JOB = 'A') also returns Byers' condition estimate and a forward-error bound, like auto.
void run_ratios(const std::vector<Index>& sizes, int repeat) {
  std::printf("== time ratio auto / SB02MD (median of %d interleaved runs; relres of the last)\n",
              repeat);
  std::printf("%-28s %5s %9s %9s %9s %9s %8s %8s %8s %9s %9s %9s\n", "problem", "n", "auto_s",
              "auto-nc_s", "SB02MD_s", "SB02RD_s", "auto/MD", "nc/MD", "auto/RD", "relres",
              "relres_nc", "relres_MD");
  for (Index n : sizes) {
    std::vector<kb::RiccatiExample> problems;
    problems.push_back(kb::random_care(n, std::max<Index>(1, n / 10), 1000 + n));
    kb::ExampleOptions o;
    o.scale = n;
    problems.push_back(kb::carex(3, 2, o));
    problems.push_back(kb::carex(4, 2, o));
    o.scale = n / 2;  // 4.3: n = 2 l
    problems.push_back(kb::carex(4, 3, o));
    for (const auto& e : problems) {
      std::vector<double> ta, tn, tm, tr;
      kb::BenchmarkRow a, nc, md, rd;
      kestrel::solvers::RiccatiOptions no_condition;
      no_condition.estimate_condition = false;
      for (int k = 0; k < repeat; ++k) {
        a = kb::run_kestrel(e, kestrel::solvers::RiccatiMethod::automatic);
        nc = kb::run_kestrel(e, kestrel::solvers::RiccatiMethod::automatic, no_condition);
        md = run_sb02md(e);
        rd = run_sb02rd(e);
        ta.push_back(a.seconds);
        tn.push_back(nc.seconds);
        tm.push_back(md.seconds);
        tr.push_back(rd.seconds);
      }
      const double ma = median(ta), mn = median(tn), mm = median(tm), mr = median(tr);
      std::string name = e.name.substr(0, 28);  // "random care n=1000 seed=2000"
      std::printf("%-28s %5lld %9.4f %9.4f %9.4f %9.4f %8.2f %8.2f %8.2f %9.1e %9.1e %9.1e\n",
                  name.c_str(), static_cast<long long>(e.problem.A.rows()), ma, mn, mm, mr,
                  ma / mm, mn / mm, ma / mr, a.relative_residual, nc.relative_residual,
                  md.relative_residual);
      std::fflush(stdout);
    }
  }
}
#endif

}  // namespace

int main(int argc, char** argv) {
  std::vector<Index> sizes = {100, 200, 400, 800};
  std::string method_list = "auto,schur,gschur,newton,sign,sda";
  bool random = true, collections = true, slicot = true, ratios = false;
  int repeat = 3;
  bool default_heap = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--sizes" && i + 1 < argc) {
      sizes.clear();
      for (const auto& s : split(argv[++i])) sizes.push_back(std::stoll(s));
    } else if (a == "--methods" && i + 1 < argc) {
      method_list = argv[++i];
    } else if (a == "--skip-random") {
      random = false;
    } else if (a == "--skip-collections") {
      collections = false;
    } else if (a == "--no-slicot") {
      slicot = false;
    } else if (a == "--ratios") {
      ratios = true;
    } else if (a == "--repeat" && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--default-heap") {
      default_heap = true;
    } else {
      std::cerr << "usage: " << argv[0]
                << " [--sizes 100,200,400,800] [--methods auto,...] [--skip-random] "
                   "[--skip-collections] [--no-slicot] [--ratios [--repeat 3]] [--default-heap]\n";
      return 1;
    }
  }
  const bool retained = !default_heap && kestrel::solvers::retain_freed_memory();
  std::cout << "heap: " << (retained ? "freed memory retained for reuse" : "glibc default")
            << "\n";
#ifndef KESTREL_HAVE_SLICOT
  slicot = false;
  std::cout << "SLICOT not linked: Kestrel backends only\n";
#endif
  if (ratios) {
#ifdef KESTREL_HAVE_SLICOT
    run_ratios(sizes, repeat);
    return 0;
#else
    std::cerr << "--ratios needs SLICOT\n";
    return 1;
#endif
  }
  std::vector<kestrel::solvers::RiccatiMethod> methods;
  for (const auto& m : split(method_list))
    methods.push_back(kestrel::solvers::riccati_method_from_string(m));
  const auto data = kb::default_riccati_data_dir();
  if (collections) {
    std::vector<std::string> skipped;
    run_suite("CAREX defaults", kb::riccati_suite("carex", {}, data, &skipped), methods, slicot);
    run_suite("DAREX defaults", kb::riccati_suite("darex", {}, data, &skipped), methods, slicot);
    for (const auto& s : skipped) std::cout << "skipped: " << s << "\n";
    std::vector<kb::RiccatiExample> scaled;
    for (const auto& [g, k] : std::vector<std::pair<int, int>>{{3, 2}, {4, 2}, {4, 3}})
      for (double s : {1e-6, 1e6}) scaled.push_back(kb::scaled(kb::carex(g, k), s));
    run_suite("scaled CAREX 3.2 / 4.2 / 4.3 (B / sqrt(s), s Q)", scaled, methods, slicot);
  }
  if (random)
    run_suite("random stabilizable CARE (seed 1000 + n, m = n / 10)",
              kb::riccati_suite("random", sizes, data), methods, slicot);
  return 0;
}
