// CAREX / DAREX benchmark equations, written from the published definitions
// (Benner-Laub-Mehrmann, TU Chemnitz SPC 95_22 / 95_23; Abels-Benner, SLICOT working notes
// 1999-14 / 1999-16). Matrices are given row by row as in the papers.
#include "kestrel/benchmarks/riccati_examples.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

#include "kestrel/base/random.hpp"
#include "kestrel/benchmarks/data_dir.hpp"

namespace kestrel::benchmarks {
namespace {

Matrix rows(Index r, Index c, std::initializer_list<double> values) {
  if (static_cast<Index>(values.size()) != r * c) throw std::logic_error("rows(): wrong count");
  Matrix M(r, c);
  auto it = values.begin();
  for (Index i = 0; i < r; ++i)
    for (Index j = 0; j < c; ++j) M(i, j) = *it++;
  return M;
}

Matrix eye(Index n) { return Matrix::Identity(n, n); }

double parameter(const ExampleOptions& options, std::size_t k, double fallback) {
  return options.parameters.size() > k ? options.parameters[k] : fallback;
}

std::string example_name(bool discrete, int group, int number) {
  return std::string(discrete ? "darex " : "carex ") + std::to_string(group) + "." +
         std::to_string(number);
}

// Consumes numbers from a data file row by row.
class DataReader {
 public:
  DataReader(const ExampleOptions& options, const std::string& file) {
    const std::filesystem::path dir =
        options.data_dir.empty() ? default_riccati_data_dir() : options.data_dir;
    path_ = dir / file;
    values_ = read_data_numbers(path_);
  }
  Matrix matrix(Index r, Index c) {
    if (next_ + static_cast<std::size_t>(r * c) > values_.size())
      throw std::runtime_error(path_.string() + ": expected at least " +
                               std::to_string(next_ + r * c) + " numbers, got " +
                               std::to_string(values_.size()));
    Matrix M(r, c);
    for (Index i = 0; i < r; ++i)
      for (Index j = 0; j < c; ++j) M(i, j) = values_[next_++];
    return M;
  }
  Vector vector(Index n) { return matrix(n, 1); }
  void finish() const {
    if (next_ != values_.size())
      throw std::runtime_error(path_.string() + ": expected " + std::to_string(next_) +
                               " numbers, got " + std::to_string(values_.size()));
  }

 private:
  std::filesystem::path path_;
  std::vector<double> values_;
  std::size_t next_ = 0;
};

void require_parameter(bool ok, const std::string& name, const std::string& what, double got) {
  if (!ok) {
    std::ostringstream s;
    s << name << " parameter: expected " << what << ", got " << got;
    throw InvalidInput(s.str());
  }
}

// CARE 0 = Q + A'X + XA - X B R^-1 B' X, Q = C' W C.
RiccatiExample care(int group, int number, std::string title, Matrix A, Matrix B, Matrix R,
                    Matrix Q, Matrix X = {}) {
  RiccatiExample e;
  e.name = example_name(false, group, number);
  e.title = std::move(title);
  e.group = group;
  e.number = number;
  e.problem.A = std::move(A);
  e.problem.B = std::move(B);
  e.problem.R = std::move(R);
  e.problem.Q = std::move(Q);
  e.X = std::move(X);
  return e;
}

RiccatiExample dare(int group, int number, std::string title, Matrix A, Matrix B, Matrix R,
                    Matrix Q, Matrix S = {}, Matrix X = {}) {
  RiccatiExample e = care(group, number, std::move(title), std::move(A), std::move(B), std::move(R),
                          std::move(Q), std::move(X));
  e.name = example_name(true, group, number);
  e.discrete = true;
  e.problem.S = std::move(S);
  return e;
}

// Integral of the hat function centred at i/(n+1) (width 1/(n+1)) over [lo, hi]: the
// Galerkin load vector of CAREX 4.2 (Rosen-Wang 1992, linear finite elements).
double hat_integral(Index i, Index n, double lo, double hi) {
  const double h = 1.0 / static_cast<double>(n + 1);
  const double left = std::max(static_cast<double>(i - 1) * h, lo);
  const double right = std::min(static_cast<double>(i + 1) * h, hi);
  if (left >= right) return 0.0;
  const double centre = static_cast<double>(i) * h;
  double value = 0.0;
  const double a1 = left, b1 = std::min(right, centre);
  if (a1 < b1)  // rising part phi = (x - (centre - h)) / h
    value +=
        ((b1 - centre + h) * (b1 - centre + h) - (a1 - centre + h) * (a1 - centre + h)) / (2 * h);
  const double a2 = std::max(left, centre), b2 = right;
  if (a2 < b2)  // falling part phi = ((centre + h) - x) / h
    value +=
        ((centre + h - a2) * (centre + h - a2) - (centre + h - b2) * (centre + h - b2)) / (2 * h);
  return value;
}

RiccatiExample carex_group1(int number, const ExampleOptions& options) {
  switch (number) {
    case 1:
      return care(1, 1, "Laub 1979, Ex.1", rows(2, 2, {0, 1, 0, 0}), rows(2, 1, {0, 1}), eye(1),
                  rows(2, 2, {1, 0, 0, 2}), rows(2, 2, {2, 1, 1, 2}));
    case 2: {
      const Matrix Q = rows(2, 2, {9, 6, 6, 4});
      return care(1, 2, "Laub 1979, Ex.2: uncontrollable-unobservable data",
                  rows(2, 2, {4, 3, -4.5, -3.5}), rows(2, 1, {1, -1}), eye(1), Q,
                  (1 + std::numbers::sqrt2) * Q);
    }
    case 3: {
      DataReader data(options, "BB01103.dat");
      Matrix A = data.matrix(4, 4), B = data.matrix(4, 2), Q = data.matrix(4, 4);
      data.finish();
      return care(1, 3, "Beale/Shafai 1989: model of L-1011 aircraft", A, B, eye(2), Q);
    }
    case 4: {
      DataReader data(options, "BB01104.dat");
      Matrix A = data.matrix(8, 8), B = data.matrix(8, 2), Q = data.matrix(8, 8);
      data.finish();
      return care(1, 4, "Bhattacharyya et al. 1983: binary distillation column", A, B, eye(2), Q);
    }
    case 5: {
      DataReader data(options, "BB01105.dat");
      Matrix A = data.matrix(9, 9), B = data.matrix(9, 3);
      data.finish();
      return care(1, 5, "Patnaik et al. 1980: tubular ammonia reactor", A, B, eye(3), eye(9));
    }
    case 6: {
      DataReader data(options, "BB01106.dat");
      Matrix A = data.matrix(30, 30), B = data.matrix(30, 3), C = data.matrix(5, 30);
      data.finish();
      return care(1, 6, "Davison/Gesing 1978: J-100 jet engine", A, B, eye(3), C.transpose() * C);
    }
    default:
      break;
  }
  throw InvalidInput("carex example: expected group 1 number 1..6, got 1." +
                     std::to_string(number));
}

RiccatiExample carex_group2(int number, const ExampleOptions& options) {
  const std::string name = "carex 2." + std::to_string(number);
  switch (number) {
    case 1: {  // Arnold/Laub 1984, Ex.1; (A, B) unstabilizable as eps -> 0
      const double e = parameter(options, 0, 1e-6);
      require_parameter(e != 0, name, "eps != 0", e);
      const double ee = e * e, s = std::sqrt(1 + ee), s2 = 2 + s;
      RiccatiExample x =
          care(2, 1, "Arnold/Laub 1984, Ex.1: (A,B) unstabilizable as EPS -> 0",
               rows(2, 2, {1, 0, 0, -2}), rows(2, 1, {e, 0}), eye(1), Matrix::Ones(2, 2),
               rows(2, 2, {(1 + s) / ee, 1 / s2, 1 / s2, (1 - ee / (s2 * s2)) / 4}));
      x.parameters = {e};
      return x;
    }
    case 2: {  // Arnold/Laub 1984, Ex.3; R singular as eps -> 0
      const double e = parameter(options, 0, 1e-8);
      require_parameter(e != 0, name, "eps != 0", e);
      const Matrix C = rows(1, 2, {10, 100});
      RiccatiExample x =
          care(2, 2, "Arnold/Laub 1984, Ex.3: control weighting matrix singular as EPS -> 0",
               rows(2, 2, {-0.1, 0, 0, -0.02}), rows(2, 2, {0.1, 0, 0.001, 0.01}),
               rows(2, 2, {1 + e, 1, 1, 1}), C.transpose() * C);
      x.parameters = {e};
      return x;
    }
    case 3: {  // Kenney/Laub/Wette 1989, Ex.2; ill conditioned as eps -> oo
      const double e = parameter(options, 0, 1e6);
      require_parameter(e != 0, name, "eps != 0", e);
      const double s = std::sqrt(1 + 2 * e);
      RiccatiExample x =
          care(2, 3, "Kenney/Laub/Wette 1989, Ex.2: ARE ill conditioned for EPS -> oo",
               rows(2, 2, {0, e, 0, 0}), rows(2, 1, {0, 1}), eye(1), eye(2),
               rows(2, 2, {s / e, 1, 1, s}));
      x.parameters = {e};
      return x;
    }
    case 4: {  // Bai/Qian 1994; ill-conditioned Hamiltonian as eps -> 0
      const double e = parameter(options, 0, 1e-7);
      const double d1 = e + 1;
      const double x1 = (2 * d1 + std::sqrt(2 * d1 * d1 + 2) + std::numbers::sqrt2 * e) / 2;
      const double x2 = x1 / (x1 - d1);
      RiccatiExample x = care(2, 4, "Bai/Qian 1994: ill-conditioned Hamiltonian for EPS -> 0",
                              rows(2, 2, {d1, 1, 1, d1}), eye(2), eye(2), e * e * eye(2),
                              rows(2, 2, {x1, x2, x2, x1}));
      x.parameters = {e};
      return x;
    }
    case 5: {  // Laub 1992; H-inf type, Hamiltonian eigenvalues +-eps +-i
      const double e = parameter(options, 0, 0.0);
      RiccatiExample x =
          care(2, 5, "Laub 1992: H-infinity problem, eigenvalues +/- EPS +/- i",
               rows(2, 2, {3 - e, 1, 4, 2 - e}), rows(2, 1, {1, 1}), eye(1),
               rows(2, 2, {4 * e - 11, 2 * e - 5, 2 * e - 5, 2 * e - 2}), rows(2, 2, {2, 1, 1, 1}));
      x.parameters = {e};
      return x;
    }
    case 6: {  // Petkov et al. 1987; badly scaled as eps -> oo
      const double e = parameter(options, 0, 1e6);
      require_parameter(e > 0, name, "eps > 0", e);
      const Matrix U = eye(3) - (2.0 / 3.0) * Matrix::Ones(3, 3);  // symmetric orthogonal
      const Matrix A = e * (U * Vector::LinSpaced(3, 1, 3).asDiagonal() * U);
      Matrix Q = U * Vector{{1 / e, 1, e}}.asDiagonal() * U;
      Q = (Q + Q.transpose()) / 2;
      const double ee = e * e;
      const Vector x{{ee + std::sqrt(1 + ee * ee), 2 * ee + std::sqrt(e + 4 * ee * ee),
                      3 * ee + e * std::sqrt(1 + 9 * ee)}};
      Matrix X = U * x.asDiagonal() * U;
      X = (X + X.transpose()) / 2;
      RiccatiExample r =
          care(2, 6, "Petkov et al. 1987: increasingly badly scaled Hamiltonian as EPS -> oo", A,
               eye(3), e * eye(3), Q, X);
      r.parameters = {e};
      return r;
    }
    case 7: {  // Chow/Kokotovic 1976; singularly perturbed magnetic tape drive
      const double e = parameter(options, 0, 1e-6);
      require_parameter(e != 0, name, "eps != 0", e);
      RiccatiExample x =
          care(2, 7, "Chow/Kokotovic 1976: magnetic tape control system",
               rows(4, 4,
                    {0, 0.4, 0, 0, 0, 0, 0.345, 0, 0, -0.524 / e, -0.465 / e, 0.262 / e, 0, 0, 0,
                     -1 / e}),
               rows(4, 1, {0, 0, 0, 1 / e}), eye(1), Vector{{1, 0, 1, 0}}.asDiagonal());
      x.parameters = {e};
      return x;
    }
    case 8: {  // Arnold/Laub 1984, Ex.2; poor separation of the closed-loop spectrum
      const double e = parameter(options, 0, 1e-6);
      RiccatiExample x =
          care(2, 8, "Arnold/Laub 1984, Ex.2: poor sep. of closed-loop spectrum as EPS -> 0",
               rows(4, 4, {-e, 1, 0, 0, -1, -e, 0, 0, 0, 0, e, 1, 0, 0, -1, e}), Matrix::Ones(4, 1),
               eye(1), Matrix::Ones(4, 4));
      x.parameters = {e};
      return x;
    }
    case 9: {  // IFAC benchmark 90-06: LQG design, modified Boeing B-767 at flutter condition
      // The state-feedback CARE (the collection's default; its Kalman-filter CARE from
      // BB012092.dat is not generated). BB012091.dat holds, in this order: the 2 x 2 diagonal
      // blocks of A at rows 1, 3, ..., 27 and 30, 32, ..., 44 (row by row), A(:, 46:55) row
      // by row, and C(1:6, 1:45) row by row; A(29, 29) = -5.301, the inputs enter at states
      // 48 and 51 with gain 8e5, C(7:10) pick states 47, 46, 50, 49, and Q = C'WC with
      // W = diag(0, 3.76e-14, 1.2e-13, 0, 0, 2.45e-12, 0, 0, 0, 0), R = diag(364.7, 14.59).
      DataReader data(options, "BB012091.dat");
      const Index n = 55;
      Matrix A = Matrix::Zero(n, n);
      auto diagonal_block = [&](Index i) { A.block(i, i, 2, 2) = data.matrix(2, 2); };
      for (Index i = 0; i < 28; i += 2) diagonal_block(i);
      for (Index i = 29; i < 45; i += 2) diagonal_block(i);
      A.rightCols(10) = data.matrix(n, 10);
      A(28, 28) = -5.301;
      Matrix C = Matrix::Zero(10, n);
      C.topLeftCorner(6, 45) = data.matrix(6, 45);
      data.finish();
      C(6, 46) = C(7, 45) = C(8, 49) = C(9, 48) = 1.0;
      Matrix B = Matrix::Zero(n, 2);
      B(47, 0) = B(50, 1) = 8e5;
      Vector w = Vector::Zero(10);
      w(1) = 0.376e-13;
      w(2) = 0.120e-12;
      w(5) = 0.245e-11;
      Matrix Q = C.transpose() * w.asDiagonal() * C;
      Q = (Q + Q.transpose()) / 2;
      return care(2, 9,
                  "IFAC Benchmark Problem #90-06: LQG design for modified Boeing B-767 at "
                  "flutter condition",
                  A, B, Vector{{364.7, 14.59}}.asDiagonal(), Q);
    }
    default:
      break;
  }
  throw InvalidInput("carex example: expected group 2 number 1..9, got 2." +
                     std::to_string(number));
}

RiccatiExample carex_group34(int group, int number, const ExampleOptions& options) {
  const std::string name = example_name(false, group, number);
  if (group == 3 && number == 1) {  // Laub 1979, Ex.4: string of l high-speed vehicles
    const Index l = options.scale > 0 ? options.scale : 20;
    require_parameter(l >= 2, name, "l >= 2", static_cast<double>(l));
    const Index n = 2 * l - 1;
    Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, l), C = Matrix::Zero(l - 1, n);
    for (Index i = 0; i < l - 1; ++i) {
      const Index k = 2 * i, j = 2 * i + 1;  // velocity k, distance j
      A(k, k) = -1;
      A(j, k) = 1;
      A(j, j + 1) = -1;
      B(k, i) = 1;
      C(i, j) = 1;
    }
    A(n - 1, n - 1) = -1;
    B(n - 1, l - 1) = 1;
    RiccatiExample x = care(3, 1, "Laub 1979, Ex.4: string of high speed vehicles", A, B, eye(l),
                            10 * C.transpose() * C);
    x.scale = l;
    return x;
  }
  if (group == 3 && number == 2) {  // Laub 1979, Ex.5: circulant matrices, exact X by FFT
    const Index n = options.scale > 0 ? options.scale : 64;
    require_parameter(n >= 2, name, "n >= 2", static_cast<double>(n));
    Matrix A = -2 * eye(n);
    for (Index i = 0; i + 1 < n; ++i) A(i, i + 1) = A(i + 1, i) = 1;
    A(0, n - 1) += 1;
    A(n - 1, 0) += 1;
    // A, G = I, Q = I are circulant: X = F* diag(x_k) F with x_k the stabilizing root of
    // x^2 - 2 a_k x - 1 = 0, a_k = -2 + 2 cos(2 pi k / n): X_ij = (1/n) sum_k x_k cos(2 pi k
    // (i-j)/n).
    Vector xk(n);
    for (Index k = 0; k < n; ++k) {
      const double a =
          -2 + 2 * std::cos(2 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(n));
      xk(k) = a + std::sqrt(a * a + 1);
    }
    Matrix X(n, n);
    for (Index d = 0; d < n; ++d) {
      double s = 0;
      for (Index k = 0; k < n; ++k)
        s += xk(k) *
             std::cos(2 * std::numbers::pi * static_cast<double>(k * d) / static_cast<double>(n));
      for (Index i = 0; i < n; ++i) X(i, (i + d) % n) = s / static_cast<double>(n);
    }
    X = (X + X.transpose()).eval() / 2;
    RiccatiExample x =
        care(3, 2, "Laub 1979, Ex.5: circulant matrices", A, eye(n), eye(n), eye(n), X);
    x.scale = n;
    return x;
  }
  if (group == 4 && number == 1) {  // Laub 1979, Ex.6: ill-conditioned, n-fold integrator
    const Index n = options.scale > 0 ? options.scale : 21;
    const double q = parameter(options, 0, 1.0), r = parameter(options, 1, 1.0);
    require_parameter(n >= 1, name, "n >= 1", static_cast<double>(n));
    require_parameter(r != 0, name, "r != 0", r);
    Matrix A = Matrix::Zero(n, n);
    for (Index i = 0; i + 1 < n; ++i) A(i, i + 1) = 1;
    Matrix B = Matrix::Zero(n, 1), Q = Matrix::Zero(n, n);
    B(n - 1, 0) = 1;
    Q(0, 0) = q;
    RiccatiExample x =
        care(4, 1, "Laub 1979, Ex.6: ill-conditioned Riccati equation", A, B, rows(1, 1, {r}), Q);
    x.parameters = {q, r};
    x.scale = n;
    return x;
  }
  if (group == 4 && number == 2) {  // Rosen/Wang 1992: 1-D heat flow, linear finite elements
    const Index n = options.scale > 0 ? options.scale : 100;
    const double a = parameter(options, 0, 0.01), b = parameter(options, 1, 1.0),
                 c = parameter(options, 2, 1.0), b1 = parameter(options, 3, 0.2),
                 b2 = parameter(options, 4, 0.3), c1 = parameter(options, 5, 0.2),
                 c2 = parameter(options, 6, 0.3);
    require_parameter(n >= 2, name, "n >= 2", static_cast<double>(n));
    const double h1 = static_cast<double>(n + 1);
    Matrix M = Matrix::Zero(n, n), K = Matrix::Zero(n, n);  // mass and stiffness
    for (Index i = 0; i < n; ++i) {
      M(i, i) = 4 / (6 * h1);
      K(i, i) = -2 * a * h1;
      if (i + 1 < n) {
        M(i, i + 1) = M(i + 1, i) = 1 / (6 * h1);
        K(i, i + 1) = K(i + 1, i) = a * h1;
      }
    }
    Vector bv(n), cv(n);
    for (Index i = 0; i < n; ++i) {
      bv(i) = b * hat_integral(i + 1, n, b1, b2);
      cv(i) = c * hat_integral(i + 1, n, c1, c2);
    }
    const Eigen::LLT<Matrix> mass(M);
    RiccatiExample x = care(4, 2, "Rosen/Wang 1992: lq control of 1-dimensional heat flow",
                            mass.solve(K), mass.solve(bv), eye(1), cv * cv.transpose());
    x.parameters = {a, b, c, b1, b2, c1, c2};
    x.scale = n;
    return x;
  }
  if (group == 4 && number == 3) {  // Hench et al. 1995: l coupled springs, dashpots, masses
    const Index l = options.scale > 0 ? options.scale : 30;
    const double mu = parameter(options, 0, 4.0), delta = parameter(options, 1, 4.0),
                 kappa = parameter(options, 2, 1.0);
    require_parameter(l >= 2, name, "l >= 2", static_cast<double>(l));
    require_parameter(mu != 0, name, "mu != 0", mu);
    const Index n = 2 * l;
    Matrix T = Matrix::Zero(l, l);  // stiffness pattern: [1 -1; -1 2 -1; ...; -1 1]
    for (Index i = 0; i < l; ++i) {
      T(i, i) = (i == 0 || i == l - 1) ? 1 : 2;
      if (i + 1 < l) T(i, i + 1) = T(i + 1, i) = -1;
    }
    Matrix A = Matrix::Zero(n, n);
    A.topRightCorner(l, l) = eye(l);
    A.bottomLeftCorner(l, l) = -kappa / mu * T;
    A.bottomRightCorner(l, l) = -delta / mu * eye(l);
    Matrix B = Matrix::Zero(n, 2);
    B(l, 0) = 1 / mu;
    B(n - 1, 1) = -1 / mu;
    RiccatiExample x =
        care(4, 3, "Hench et al. 1995: coupled springs, dashpots and masses", A, B, eye(2), eye(n));
    x.parameters = {mu, delta, kappa};
    x.scale = l;
    return x;
  }
  if (group == 4 && number == 4) {  // Lang/Penzl 1994: rotating axle, data mu, delta, gamma, kappa
    DataReader data(options, "BB01404.dat");
    const Index l = 211;
    const Vector mu = data.vector(l), delta = data.vector(l), gamma = data.vector(l - 1),
                 kappa = data.vector(l - 1);
    data.finish();
    const Index n = 2 * l - 1;
    Matrix A = Matrix::Zero(n, n);
    // Velocities v_1..v_l (rows 0..l-1), relative angles phi_1..phi_{l-1} (rows l..n-1).
    const Vector g1 = gamma.array() / mu.head(l - 1).array();  // gamma_i / mu_i
    const Vector g2 = gamma.array() / mu.tail(l - 1).array();  // gamma_i / mu_{i+1}
    A(0, 1) = -g1(0);
    for (Index i = 1; i < l; ++i) {
      A(i, i) = -(g1(i - 1) + g2(i - 1));
      if (i + 1 < l) A(i, i + 1) = g1(i);
      if (i >= 2) A(i, i - 1) = g2(i - 2);
    }
    const Vector d = delta.array() / mu.array();
    for (Index i = 0; i < l; ++i) A(i, i) -= d(i);
    for (Index i = 1; i < l; ++i) A(i, 0) += d(i) - d(i - 1);
    for (Index j = 1; j < l - 1; ++j)
      for (Index i = j + 1; i < l; ++i) A(i, j) += d(i - 1) - d(i);
    const Vector k1 = kappa.array() / mu.head(l - 1).array();
    const Vector k2 = kappa.array() / mu.tail(l - 1).array();
    A(0, l) = -k1(0);
    for (Index i = 1; i < l; ++i) {
      A(i, l + i - 1) = -(k1(i - 1) + k2(i - 1));
      if (i + 1 < l) A(i, l + i) = k1(i);
      if (i >= 2) A(i, l + i - 2) = k2(i - 2);
    }
    for (Index i = 0; i < l - 1; ++i) A(l + i, i + 1) = 1;
    Matrix B = Matrix::Zero(n, l);
    for (Index i = 0; i < l; ++i) {
      B(i, i) = (i == 0 ? 1 : -1) / mu(i);
      if (i + 1 < l) B(i + 1, i) = 1 / mu(i);
    }
    Matrix C = Matrix::Zero(l, n);
    C(0, 0) = 1;
    for (Index i = 1; i < l; ++i) {
      C(i, i) = gamma(i - 1);
      C(i, l + i - 1) = kappa(i - 1);
    }
    Vector w(l);
    for (Index i = 0; i < l; ++i) w(i) = 1 / C.row(i).squaredNorm();
    RiccatiExample x = care(4, 4, "Lang/Penzl 1994: rotating axle", A, B, eye(l),
                            C.transpose() * w.asDiagonal() * C);
    x.scale = l;
    return x;
  }
  throw InvalidInput("carex example: expected 3.1, 3.2 or 4.1..4.4, got " + name.substr(6));
}

RiccatiExample darex_group1(int number, const ExampleOptions& options) {
  switch (number) {
    case 1:
      return dare(1, 1, "Van Dooren 1981, Ex. II: singular R matrix", rows(2, 2, {2, -1, 1, 0}),
                  rows(2, 1, {1, 0}), rows(1, 1, {0}), rows(2, 2, {0, 0, 0, 1}), {}, eye(2));
    case 2: {
      const double d = -4.0 / 11.0;
      return dare(1, 2, "Ionescu/Weiss 1992: singular R matrix, nonzero S matrix",
                  rows(2, 2, {0, 1, 0, -1}), rows(2, 2, {1, 0, 2, 1}), rows(2, 2, {9, 3, 3, 1}),
                  rows(2, 2, {d, d, d, 7.0 / 11.0}), rows(2, 2, {3, 1, -1, 7}));
    }
    case 3:
      return dare(1, 3, "Jonckheere 1981: (A,B) controllable, no solution X <= 0",
                  rows(2, 2, {0, 1, 0, 0}), rows(2, 1, {0, 1}), eye(1), rows(2, 2, {1, 2, 2, 4}),
                  {}, rows(2, 2, {1, 2, 2, 2 + std::sqrt(5.0)}));
    case 4:
      // The collection lists X = diag(1e5, 1e3, 0), which leaves the residual diag(0, 0, -9.9)
      // with this Q; by hand (X diagonal, K = [0 .1 0; 0 0 0], Ac nilpotent) the stabilizing
      // solution of the equation as given is X = diag(1e5, 1e3, 1e-4 * 1e3 - 10).
      return dare(1, 4, "Sun 1998: R singular, Q non-definite",
                  rows(3, 3, {0, 0.1, 0, 0, 0, 0.01, 0, 0, 0}), rows(3, 2, {1, 0, 0, 0, 0, 1}),
                  rows(2, 2, {0, 0, 0, 1}), Vector{{1e5, 1e3, -10}}.asDiagonal(), {},
                  Vector{{1e5, 1e3, 0.1 - 10}}.asDiagonal());
    case 5: {
      DataReader data(options, "BB02105.dat");
      Matrix A = data.matrix(4, 4), B = data.matrix(4, 2);
      data.finish();
      return dare(
          1, 5, "Ackerson/Fu 1970: satellite control problem", A, B, eye(2),
          rows(4, 4,
               {1.87, 0, 0, -0.244, 0, 0.744, 0.205, 0, 0, 0.205, 0.589, 0, -0.244, 0, 0, 1.048}));
    }
    case 6: {
      DataReader data(options, "BB02106.dat");
      Matrix A = data.matrix(4, 4), B = data.matrix(4, 2);
      data.finish();
      return dare(1, 6, "Litkouhi 1983: system with slow and fast modes", A, B, eye(2),
                  0.01 * eye(4));
    }
    case 7: {
      DataReader data(options, "BB02107.dat");
      Matrix A = data.matrix(4, 4), B = data.matrix(4, 4);
      data.finish();
      const Matrix C = rows(4, 4, {1, 1, 2, 4, 0, 1, 1, 2, 0, 0, 1, 1, 0, 0, 0, 1});
      const Matrix Q0 = rows(4, 4, {2, -1, 0, 0, -1, 2, -1, 0, 0, -1, 2, 0, 0, 0, 0, 0});
      return dare(1, 7, "Lu/Lin 1993, Ex. 4.3", A, B, eye(4), C.transpose() * Q0 * C);
    }
    case 8: {
      DataReader data(options, "BB02108.dat");
      Matrix A = data.matrix(5, 5), B = data.matrix(5, 2);
      data.finish();
      return dare(1, 8, "Gajic/Shen 1993, Section 2.7.4: chemical plant", A, B, eye(2), eye(5));
    }
    case 9: {  // Davison/Wang 1974: Q = C'C, R = I + D'D, S = C'D
      Matrix A = Matrix::Zero(6, 6);
      A(0, 1) = A(1, 2) = A(3, 4) = A(4, 5) = 1;
      Matrix B = Matrix::Zero(6, 2);
      B(2, 0) = B(5, 1) = 1;
      const Matrix C = rows(2, 6, {1, 1, 0, 0, 0, 0, 0, 0, 0, 1, -1, 0});
      const Matrix D = rows(2, 2, {1, 0, 1, 0});
      return dare(1, 9, "Davison/Wang 1974: nonzero S matrix", A, B, eye(2) + D.transpose() * D,
                  C.transpose() * C, C.transpose() * D);
    }
    case 10: {
      DataReader data(options, "BB02110.dat");
      Matrix A = data.matrix(9, 9), B = data.matrix(9, 3);
      data.finish();
      Matrix Q = Matrix::Zero(9, 9);
      Q(0, 0) = Q(4, 4) = 50;  // C picks states 1 and 5, Q0 = 50 I
      return dare(1, 10, "Patnaik et al. 1980: tubular ammonia reactor", A, B, eye(3), Q);
    }
    case 11: {
      DataReader data(options, "BB02111.dat");
      Matrix A = data.matrix(11, 11), B = data.matrix(11, 2);
      data.finish();
      Matrix C = Matrix::Zero(4, 11);
      C(0, 5) = 15;
      C(1, 6) = 7;
      C(1, 7) = -5.357;
      C(1, 8) = -3.943;
      C(2, 9) = 1;
      C(3, 10) = 1;
      const Vector q0{{0.5, 5, 0.5, 5}};
      return dare(1, 11, "Sima 1996, Sec. 1.2.2: paper machine model error integrators", A, B,
                  Vector{{400, 700}}.asDiagonal(), C.transpose() * q0.asDiagonal() * C);
    }
    case 12: {  // Sima 1996, Ex. 2.6: paper machine with disturbance models, n = 13
      Matrix A = Matrix::Zero(13, 13);
      for (Index i : {0, 1, 2, 3, 4, 6, 8, 9}) A(i, i + 1) = 1;
      A(5, 5) = 0.7788;
      A(7, 6) = -0.4724;
      A(7, 7) = 1.3746;
      A(10, 10) = 0.8071;
      A(11, 0) = -3.318;
      A(11, 11) = 1;
      A(12, 0) = -1.5484;
      A(12, 6) = 0.3981;
      A(12, 7) = 0.5113;
      A(12, 8) = 5.7865;
      A(12, 12) = 1;
      Matrix B = Matrix::Zero(13, 2);
      B(5, 0) = B(7, 1) = 1;
      Matrix C = Matrix::Zero(4, 13);
      C(0, 0) = 3.318;
      C(1, 0) = 1.5484;
      C(1, 6) = -0.3981;
      C(1, 7) = -0.5113;
      C(1, 8) = -5.7865;
      C(2, 11) = 1;
      C(3, 12) = 1;
      const Vector q0{{0.5, 5, 0.5, 5}};
      return dare(1, 12, "Sima 1996, Ex. 2.6: paper machine model with disturbances", A, B,
                  Vector{{400, 700}}.asDiagonal(), C.transpose() * q0.asDiagonal() * C);
    }
    case 13: {  // Katayama et al. 1985: 20 plant states plus 6 integrators of the outputs
      DataReader data(options, "BB02113.dat");
      const Matrix A0 = data.matrix(20, 20), B0 = data.matrix(20, 6), C0 = data.matrix(6, 20);
      const Vector q = data.vector(6), r = data.vector(6);
      data.finish();
      Matrix A = Matrix::Zero(26, 26);
      A.topLeftCorner(20, 20) = A0;
      A.bottomLeftCorner(6, 20) = -C0;
      A.bottomRightCorner(6, 6) = eye(6);
      Matrix B = Matrix::Zero(26, 6);
      B.topRows(20) = B0;
      Matrix Q = Matrix::Zero(26, 26);
      Q.bottomRightCorner(6, 6) = q.asDiagonal();
      return dare(1, 13, "Power plant model, Katayama et al., 1985", A, B, r.asDiagonal(), Q);
    }
    default:
      break;
  }
  throw InvalidInput("darex example: expected group 1 number 1..13, got 1." +
                     std::to_string(number));
}

RiccatiExample darex_other(int group, int number, const ExampleOptions& options) {
  const std::string name = example_name(true, group, number);
  if (group == 2 && number == 1) {  // Laub 1979, Ex.2 with R = r: X = x Q, x^2 = r + x
    const double r = parameter(options, 0, 1e6);
    require_parameter(r > 0, name, "r > 0", r);
    const Matrix Q = rows(2, 2, {9, 6, 6, 4});
    RiccatiExample x = dare(2, 1, "Laub 1979, Ex. 2: uncontrollable-unobservable data",
                            rows(2, 2, {4, 3, -4.5, -3.5}), rows(2, 1, {1, -1}), rows(1, 1, {r}), Q,
                            {}, (1 + std::sqrt(1 + 4 * r)) / 2 * Q);
    x.parameters = {r};
    return x;
  }
  if (group == 2 && number == 2) {  // Laub 1979, Ex.3: R = diag(1/(3 eps), 3 eps)
    const double e = parameter(options, 0, 1e6);
    require_parameter(e > 0, name, "eps > 0", e);
    RiccatiExample x =
        dare(2, 2, "Laub 1979, Ex. 3: increasingly ill-conditioned R-matrix",
             rows(2, 2, {0.9512, 0, 0, 0.9048}), rows(2, 2, {4.877, 4.877, -1.1895, 3.569}),
             Vector{{1 / (3 * e), 3 * e}}.asDiagonal(), rows(2, 2, {0.005, 0, 0, 0.02}));
    x.parameters = {e};
    return x;
  }
  if (group == 2 && number == 3) {
    const double e = parameter(options, 0, 1e6);
    RiccatiExample x =
        dare(2, 3, "increasingly bad scaled system as eps -> oo", rows(2, 2, {0, e, 0, 0}),
             rows(2, 1, {0, 1}), eye(1), eye(2), {}, rows(2, 2, {1, 0, 0, 1 + e * e}));
    x.parameters = {e};
    return x;
  }
  if (group == 2 && number == 4) {  // Petkov et al. 1989
    const double e = parameter(options, 0, 1e6);
    require_parameter(e > 0, name, "eps > 0", e);
    const Matrix U = eye(3) - (2.0 / 3.0) * Matrix::Ones(3, 3);
    const Matrix A = U * Vector{{0, 1, 3}}.asDiagonal() * U;
    const Vector x{{1, (1 + std::sqrt(5.0)) / 2, (9 + std::sqrt(85.0)) / 2}};
    Matrix X = e * (U * x.asDiagonal() * U);
    X = (X + X.transpose()).eval() / 2;
    Matrix Q = e * (U * U);
    Q = (Q + Q.transpose()).eval() / 2;
    RiccatiExample r = dare(2, 4, "Petkov et. al. 1989: increasingly bad scaling as eps -> oo",
                            (A + A.transpose()) / 2, eye(3), e * eye(3), Q, {}, X);
    r.parameters = {e};
    return r;
  }
  if (group == 2 && number == 5) {  // Pappas et al. 1980: paper machine, tau D K r
    const double tau = parameter(options, 0, 1e8), D = parameter(options, 1, 1.0),
                 K = parameter(options, 2, 1.0), r = parameter(options, 3, 0.25);
    require_parameter(tau != 0 && D != 0 && K != 0, name, "tau, D, K nonzero", tau * D * K);
    const double alpha = 1 - D / tau, beta = K * D / tau;
    Matrix A = Matrix::Zero(4, 4);
    A(0, 0) = alpha;
    A(1, 0) = A(2, 1) = A(3, 2) = 1;
    Matrix B = Matrix::Zero(4, 1);
    B(0, 0) = beta;
    Matrix Q = Matrix::Zero(4, 4);
    Q(3, 3) = 1;
    const double d = (alpha + 1) * (alpha - 1);
    const double dd = (r * tau / K / D) * tau / K / D;
    Matrix X = eye(4);
    X(0, 0) = dd * d / 2 + 0.5 + std::sqrt(0.25 * (dd * d + 1) * (dd * d + 1) + dd);
    RiccatiExample x = dare(2, 5, "Pappas et al. 1980: process control of paper machine", A, B,
                            rows(1, 1, {r}), Q, {}, X);
    x.parameters = {tau, D, K, r};
    return x;
  }
  if (group == 4 && number == 1) {  // Pappas et al. 1980, Ex.3: shift, X = diag(1..n) for all r
    const Index n = options.scale > 0 ? options.scale : 100;
    const double r = parameter(options, 0, 1.0);
    require_parameter(n >= 1, name, "n >= 1", static_cast<double>(n));
    require_parameter(r > 0, name, "r > 0", r);
    Matrix A = Matrix::Zero(n, n);
    for (Index i = 0; i + 1 < n; ++i) A(i, i + 1) = 1;
    Matrix B = Matrix::Zero(n, 1);
    B(n - 1, 0) = 1;
    RiccatiExample x = dare(4, 1, "Pappas et al. 1980, Ex. 3", A, B, rows(1, 1, {r}), eye(n), {},
                            Vector::LinSpaced(n, 1, static_cast<double>(n)).asDiagonal());
    x.parameters = {r};
    x.scale = n;
    return x;
  }
  throw InvalidInput("darex example: expected 2.1..2.5 or 4.1, got " + name.substr(6));
}

// Random Gaussian matrix from a seeded engine: std::mt19937_64 (specified exactly by the
// standard; the published random-suite tables pin it) through the normal transform of the
// random-number policy (kestrel/base/random.hpp).
Matrix gaussian(Index r, Index c, std::mt19937_64& rng) {
  Matrix M(r, c);
  for (Index j = 0; j < c; ++j)
    for (Index i = 0; i < r; ++i) M(i, j) = standard_normal(rng);
  return M;
}

}  // namespace

std::filesystem::path default_riccati_data_dir() {
  return collection_dir("slicot", {}, "KESTREL_RICCATI_DATA");
}

std::vector<std::pair<int, int>> carex_examples() {
  std::vector<std::pair<int, int>> list;
  for (int k = 1; k <= 6; ++k) list.emplace_back(1, k);
  for (int k = 1; k <= 9; ++k) list.emplace_back(2, k);
  for (int k = 1; k <= 2; ++k) list.emplace_back(3, k);
  for (int k = 1; k <= 4; ++k) list.emplace_back(4, k);
  return list;
}

std::vector<std::pair<int, int>> darex_examples() {
  std::vector<std::pair<int, int>> list;
  for (int k = 1; k <= 13; ++k) list.emplace_back(1, k);
  for (int k = 1; k <= 5; ++k) list.emplace_back(2, k);
  list.emplace_back(4, 1);
  return list;
}

bool carex_needs_data(int group, int number) {
  return (group == 1 && number >= 3 && number <= 6) || (group == 2 && number == 9) ||
         (group == 4 && number == 4);
}

bool darex_needs_data(int group, int number) {
  return group == 1 &&
         ((number >= 5 && number <= 8) || number == 10 || number == 11 || number == 13);
}

RiccatiExample carex(int group, int number, const ExampleOptions& options) {
  switch (group) {
    case 1:
      return carex_group1(number, options);
    case 2:
      return carex_group2(number, options);
    case 3:
    case 4:
      return carex_group34(group, number, options);
    default:
      throw InvalidInput("carex group: expected 1..4, got " + std::to_string(group));
  }
}

RiccatiExample darex(int group, int number, const ExampleOptions& options) {
  if (group == 1) return darex_group1(number, options);
  if (group == 2 || group == 4) return darex_other(group, number, options);
  throw InvalidInput("darex group: expected 1, 2 or 4, got " + std::to_string(group));
}

RiccatiExample random_care(Index n, Index m, std::uint64_t seed) {
  if (n < 1 || m < 1)
    throw InvalidInput("random_care: expected n, m >= 1, got " + std::to_string(n) + ", " +
                       std::to_string(m));
  std::mt19937_64 rng(seed);
  Matrix A = gaussian(n, n, rng) / std::sqrt(static_cast<double>(n));  // spectrum ~ unit disc
  A -= 0.5 * eye(n);  // about a third of the eigenvalues keep Re > 0
  RiccatiExample e;
  e.name = "random care n=" + std::to_string(n) + " seed=" + std::to_string(seed);
  e.title = "random stabilizable system";
  e.scale = n;
  e.problem.A = A;
  e.problem.B = gaussian(n, m, rng);
  const Matrix C = gaussian(m, n, rng);
  e.problem.Q = C.transpose() * C;
  e.problem.R = eye(m);
  return e;
}

RiccatiExample random_dare(Index n, Index m, std::uint64_t seed) {
  RiccatiExample e = random_care(n, m, seed);
  e.problem.A += 0.5 * eye(n);  // back to the unit disc ...
  e.problem.A *= 1.2;           // ... then scaled so that some eigenvalues leave it
  e.discrete = true;
  e.name = "random dare n=" + std::to_string(n) + " seed=" + std::to_string(seed);
  return e;
}

RiccatiExample scaled(const RiccatiExample& example, double s) {
  if (!(s > 0) || !std::isfinite(s))
    throw InvalidInput("scaled: expected s > 0, got " + std::to_string(s));
  RiccatiExample e = example;
  e.name += " scaled " + [&] {
    std::ostringstream o;
    o << s;
    return o.str();
  }();
  e.problem.B /= std::sqrt(s);  // G -> G / s
  e.problem.Q *= s;
  if (e.X.size() > 0) e.X *= s;
  return e;
}

std::vector<double> read_data_numbers(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": cannot open (collection data file)");
  std::vector<double> values;
  std::string token;
  while (in >> token) {
    for (char& c : token)
      if (c == 'D' || c == 'd') c = 'e';
    // Fortran list input also accepts an exponent without its letter: "0.12317-02".
    if (token.find_first_of("eE") == std::string::npos) {
      const std::size_t sign = token.find_last_of("+-");
      if (sign != std::string::npos && sign > 0 &&
          std::isdigit(static_cast<unsigned char>(token[sign - 1])))
        token = token.substr(0, sign) + "e" + token.substr(sign);
    }
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(token, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != token.size() || !std::isfinite(v))
      throw std::runtime_error(file.string() + ": expected a number, got '" + token + "'");
    values.push_back(v);
  }
  return values;
}

}  // namespace kestrel::benchmarks
