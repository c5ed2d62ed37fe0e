// Private to kestrel_solvers: OpenBLAS threading for the LAPACK kernels that lose by it.
// OpenBLAS splits each BLAS call across its threads. LAPACK's Hessenberg QR (dgeev, dgees),
// the tall-skinny QR (dgeqrf / dorgqr) and dsyevd of the doubling's recompression, and dgetrf
// below order 512 are long sequences of small calls whose synchronization costs more than a
// second core brings. Measured at n = 400 on two cores, one thread against two:
//   dgeev 39 vs 47 ms, dgees 67 vs 82 ms, dgeqrf + dorgqr of 400 x 160 1.9 vs 3.3 ms,
//   dsyevd of order 160 1.7 vs 2.7 ms, dgetrf 1.4 vs 1.6 ms (at n = 800 two threads win);
// dgemm and dgetrs with many right-hand sides stay threaded (1.6 vs 2.7 ms for a product).
#pragma once

namespace kestrel::solvers::detail {

// BLAS calls in this scope run on one OpenBLAS thread; the previous count comes back when the
// last guard (of any thread) ends. The setting is process-wide: BLAS calls other threads make
// meanwhile run on one thread as well (never wrongly, only without the split).
class SingleThreadedBlas {
 public:
  // engaged = false leaves the threads as they are (for size-dependent choices).
  explicit SingleThreadedBlas(bool engaged = true);
  ~SingleThreadedBlas();
  SingleThreadedBlas(const SingleThreadedBlas&) = delete;
  SingleThreadedBlas& operator=(const SingleThreadedBlas&) = delete;

 private:
  bool engaged_;
};

// Orders up to which one thread is faster: dgetrf (two threads win from about 600), and the
// Hessenberg QR of dgeev / dgees (even at 800, two threads win at 1200).
constexpr long kLuOneThreadMaxOrder = 512;
constexpr long kHessenbergQrOneThreadMaxOrder = 800;

}  // namespace kestrel::solvers::detail
