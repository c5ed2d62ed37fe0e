#include "blas_threads.hpp"

// OpenBLAS's own interface (the build requires OpenBLAS: cmake/KestrelDependencies.cmake).
extern "C" {
void openblas_set_num_threads(int num_threads);
int openblas_get_num_threads(void);
}

namespace kestrel::solvers::detail {

SingleThreadedBlas::SingleThreadedBlas(bool engaged) : saved_(engaged ? openblas_get_num_threads() : 0) {
  if (saved_ > 1) openblas_set_num_threads(1);
}

SingleThreadedBlas::~SingleThreadedBlas() {
  if (saved_ > 1) openblas_set_num_threads(saved_);
}

}  // namespace kestrel::solvers::detail
