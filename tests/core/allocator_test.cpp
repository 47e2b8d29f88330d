#include "core/allocator.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace cobsp {
namespace {

// The settings are accepted as written (mallopt refuses values it cannot
// honour, which would silently leave glibc's defaults), and large buffers
// allocated and freed afterwards still work.
TEST(Allocator, KeepsLargeAllocationsOnTheHeap) {
#if defined(__GLIBC__)
  const Status s = keep_large_allocations_on_heap();
  ASSERT_TRUE(s) << s.to_string();
#endif
  for (int round = 0; round < 3; ++round) {
    std::vector<double> block(std::size_t{8} << 20, 1.0);    // 64 MB, above the threshold
    std::vector<double> smaller(std::size_t{2} << 20, 2.0);  // 16 MB, below it
    EXPECT_EQ(block.back() + smaller.back(), 3.0);
  }
}

}  // namespace
}  // namespace cobsp
