#include "blas_threads.hpp"

#include <mutex>

// OpenBLAS's own interface (the build requires OpenBLAS: cmake/KestrelDependencies.cmake).
extern "C" {
void openblas_set_num_threads(int num_threads);
int openblas_get_num_threads(void);
}

namespace kestrel::solvers::detail {
namespace {

// Guards nest and may live in several threads at once (solves run concurrently in campaigns):
// the first one in saves the count, the last one out restores it.
std::mutex guard_mutex;
int active_guards = 0;
int saved_threads = 1;

}  // namespace

SingleThreadedBlas::SingleThreadedBlas(bool engaged) : engaged_(engaged) {
  if (!engaged_) return;
  const std::lock_guard<std::mutex> lock(guard_mutex);
  if (active_guards++ == 0) {
    saved_threads = openblas_get_num_threads();
    if (saved_threads > 1) openblas_set_num_threads(1);
  }
}

SingleThreadedBlas::~SingleThreadedBlas() {
  if (!engaged_) return;
  const std::lock_guard<std::mutex> lock(guard_mutex);
  if (--active_guards == 0 && saved_threads > 1) openblas_set_num_threads(saved_threads);
}

}  // namespace kestrel::solvers::detail
