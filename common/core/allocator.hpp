// Process-wide allocator settings for the executables (never called by the
// library itself).
#pragma once

#include "core/status.hpp"

namespace cobsp {

// Keeps large, short-lived buffers on the heap. A smoother's batch step
// allocates and frees its Jacobian and Cholesky factor (tens of MB each) at
// every re-linearisation; glibc serves such blocks by mmap and hands them
// back to the kernel on free, so each reuse pays page faults on fresh zeroed
// pages (~12% of a 1000-keyframe run in kernel time). Serves blocks up to
// 256 MiB from the heap (glibc's mmap threshold) and stops trimming the
// heap's top below 1 GiB: freed memory is reused, and the process keeps its
// peak heap. Measured in docs/performance.md. An error where the C library
// does not offer these settings or refuses them.
Status keep_large_allocations_on_heap();

}  // namespace cobsp
