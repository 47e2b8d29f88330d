#include "core/allocator.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace cobsp {

Status keep_large_allocations_on_heap() {
#if defined(__GLIBC__)
  constexpr int kMmapThreshold = 256 << 20;
  constexpr int kTrimThreshold = 1 << 30;
  if (mallopt(M_MMAP_THRESHOLD, kMmapThreshold) != 1) {
    return {StatusCode::kUnavailable, "mallopt(M_MMAP_THRESHOLD, 256 MiB) refused"};
  }
  if (mallopt(M_TRIM_THRESHOLD, kTrimThreshold) != 1) {
    return {StatusCode::kUnavailable, "mallopt(M_TRIM_THRESHOLD, 1 GiB) refused"};
  }
  return Status::ok();
#else
  return {StatusCode::kUnavailable, "allocator settings need glibc's mallopt"};
#endif
}

}  // namespace cobsp
