#include "kestrel/solvers/memory_policy.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace kestrel::solvers {
namespace {

#if defined(__GLIBC__)
// After the policy, a block of several MiB (far above glibc's default 128 KiB mmap threshold)
// comes from the heap rather than its own mapping, and stays there as free memory once freed.
// The block is larger than the heap's free memory, so it cannot just reuse a free chunk.
TEST(MemoryPolicy, FreedLargeBlocksStayInTheHeap) {
  ASSERT_TRUE(retain_freed_memory());
  const std::size_t size = std::min<std::size_t>(mallinfo2().fordblks + (4u << 20), 30u << 20);
  const std::size_t mapped_before = mallinfo2().hblkhd;
  void* block = std::malloc(size);
  ASSERT_NE(block, nullptr);
  std::memset(block, 1, size);  // touched: its pages are resident
  EXPECT_EQ(mallinfo2().hblkhd, mapped_before);  // no separate mapping
  std::free(block);
  EXPECT_GE(mallinfo2().fordblks, size);  // kept, not returned to the kernel
}
#else
TEST(MemoryPolicy, NotAvailableWithoutGlibc) { EXPECT_FALSE(retain_freed_memory()); }
#endif

}  // namespace
}  // namespace kestrel::solvers
