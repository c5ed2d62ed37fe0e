// Process-wide heap policy for the Kestrel executables (not called by the libraries).
//
// The dense solvers allocate and free many n x n matrices. glibc returns large freed blocks
// to the kernel (mmap threshold, heap trimming), so the next allocation of the same size
// faults its pages in again: at n = 400 one 1.3 MB matrix costs 313 page faults, about 8 ms
// on the virtual machines measured (25 us per fault), as much as four 400 x 400 products.
// retain_freed_memory() keeps freed blocks below 32 MiB in the heap for reuse (mallopt
// M_MMAP_THRESHOLD and M_TRIM_THRESHOLD); the resident size then stays at its peak.
// Programs embedding the libraries can do the same with
// GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=1073741824.
#pragma once

namespace kestrel::solvers {

// True when the policy was applied (glibc); false elsewhere, which changes nothing else.
bool retain_freed_memory();

}  // namespace kestrel::solvers
