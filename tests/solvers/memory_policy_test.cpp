#include "kestrel/solvers/memory_policy.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace kestrel::solvers {
namespace {

#if defined(__GLIBC__)
// After the policy, a freed 4 MiB block (above glibc's default 128 KiB mmap threshold) stays
// in the heap as free memory instead of going back to the kernel.
TEST(MemoryPolicy, FreedLargeBlocksStayInTheHeap) {
  ASSERT_TRUE(retain_freed_memory());
  const std::size_t size = 4u << 20;
  const std::size_t free_before = mallinfo2().fordblks;
  void* block = std::malloc(size);
  ASSERT_NE(block, nullptr);
  std::memset(block, 1, size);  // touched: its pages are resident
  EXPECT_GE(mallinfo2().uordblks, size);  // taken from the heap, not a separate mapping
  std::free(block);
  EXPECT_GE(mallinfo2().fordblks, free_before + size);
}
#else
TEST(MemoryPolicy, NotAvailableWithoutGlibc) { EXPECT_FALSE(retain_freed_memory()); }
#endif

}  // namespace
}  // namespace kestrel::solvers
