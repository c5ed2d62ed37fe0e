#include "triangular_lyapunov.hpp"

#include <complex>
#include <cstddef>
#include <type_traits>

#define lapack_complex_float std::complex<float>
#define lapack_complex_double std::complex<double>
#include <lapacke.h>

#include "dense_kernels.hpp"

extern "C" {
void dsyr2k_(const char* uplo, const char* trans, const int* n, const int* k, const double* alpha,
             const double* a, const int* lda, const double* b, const int* ldb, const double* beta,
             double* c, const int* ldc);
}

namespace kestrel::solvers::detail {
namespace {

// Below this order one dtrsyl3 on the block is as fast as splitting it further.
constexpr int kLeafOrder = 64;

// A view of a block of T (const) or C: its first entry and the leading dimension.
template <class Scalar>
struct Block {
  Scalar* data;
  int ld;
  Scalar& at(int i, int j) const { return data[i + static_cast<std::ptrdiff_t>(j) * ld]; }
  Block sub(int i, int j) const { return {&at(i, j), ld}; }
  // The rows x cols block at this corner, for the products of dense_kernels.hpp.
  auto view(int rows, int cols) const {
    using Plain = std::conditional_t<std::is_const_v<Scalar>, const Matrix, Matrix>;
    return Eigen::Map<Plain, 0, Eigen::OuterStride<>>(data, rows, cols, Eigen::OuterStride<>(ld));
  }
};
using TBlock = Block<const double>;
using CBlock = Block<double>;

// The split point near n / 2 that keeps T's 2 x 2 diagonal blocks whole.
int split_point(const TBlock& T, int n) {
  int k = n / 2;
  if (T.at(k, k - 1) != 0.0) ++k;
  return k;
}

// C (n x n block) <- its upper triangle mirrored into the lower one.
void mirror_upper(const CBlock& C, int n) {
  for (int j = 0; j < n; ++j)
    for (int i = j + 1; i < n; ++i) C.at(i, j) = C.at(j, i);
}

// One dtrsyl3 on blocks; false unless it solved without scaling or perturbation.
bool sylvester_block(char ta, char tb, const TBlock& A, int m, const TBlock& B, int n,
                     const CBlock& C) {
  double scale = 1.0;
  const lapack_int info = LAPACKE_dtrsyl3(LAPACK_COL_MAJOR, ta, tb, 1, m, n, A.data, A.ld, B.data,
                                          B.ld, C.data, C.ld, &scale);
  return info == 0 && scale == 1.0;
}

// The recursion of the header comment on the n x n blocks T and C (C symmetric on entry,
// X symmetric on exit); false when a block solve needed scaling or a perturbation.
bool solve_recursive(bool transposed, const TBlock& T, const CBlock& C, int n) {
  if (n <= kLeafOrder)
    return sylvester_block(transposed ? 'T' : 'N', transposed ? 'N' : 'T', T, n, T, n, C);
  const int k = split_point(T, n), r = n - k;
  const TBlock T11 = T, T12 = T.sub(0, k), T22 = T.sub(k, k);
  const CBlock C11 = C, C12 = C.sub(0, k), C22 = C.sub(k, k);
  const double one = 1.0, minus_one = -1.0;
  if (transposed) {
    if (!solve_recursive(true, T11, C11, k)) return false;
    // C12 <- C12 - X11 T12, then T11'X12 + X12 T22 = C12.
    gemm_blocks(-1.0, C11.view(k, k), false, T12.view(k, r), false, 1.0, C12.view(k, r));
    if (!sylvester_block('T', 'N', T11, k, T22, r, C12)) return false;
    // C22 <- C22 - T12'X12 - X12'T12 (upper triangle), mirrored, then X22.
    dsyr2k_("U", "T", &r, &k, &minus_one, T12.data, &T.ld, C12.data, &C.ld, &one, C22.data,
            &C.ld);
    mirror_upper(C22, r);
    if (!solve_recursive(true, T22, C22, r)) return false;
  } else {
    if (!solve_recursive(false, T22, C22, r)) return false;
    // C12 <- C12 - T12 X22, then T11 X12 + X12 T22' = C12.
    gemm_blocks(-1.0, T12.view(k, r), false, C22.view(r, r), false, 1.0, C12.view(k, r));
    if (!sylvester_block('N', 'T', T11, k, T22, r, C12)) return false;
    // C11 <- C11 - T12 X12' - X12 T12' (upper triangle), mirrored, then X11.
    dsyr2k_("U", "N", &k, &r, &minus_one, T12.data, &T.ld, C12.data, &C.ld, &one, C11.data,
            &C.ld);
    mirror_upper(C11, k);
    if (!solve_recursive(false, T11, C11, k)) return false;
  }
  // X21 = X12'.
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < r; ++i) C.at(k + i, j) = C12.at(j, i);
  return true;
}

}  // namespace

double triangular_lyapunov(bool transposed, const Matrix& T, Matrix& C, int& info) {
  info = 0;
  const int n = static_cast<int>(T.rows());
  if (n == 0) return 1.0;
  const Matrix original = C;
  if (solve_recursive(transposed, TBlock{T.data(), n}, CBlock{C.data(), n}, n)) return 1.0;
  C = original;
  double scale = 1.0;
  info = LAPACKE_dtrsyl3(LAPACK_COL_MAJOR, transposed ? 'T' : 'N', transposed ? 'N' : 'T', 1, n,
                         n, T.data(), n, T.data(), n, C.data(), n, &scale);
  return scale;
}

}  // namespace kestrel::solvers::detail
