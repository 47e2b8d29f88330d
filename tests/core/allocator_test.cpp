#include "core/allocator.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace cobsp {
namespace {

// After the settings a 64 MB block (above glibc's default mmap threshold,
// 32 MiB at most) comes from the heap, not from mmap, and freeing it keeps
// the heap (no trim below 1 GiB): the next such block reuses the pages.
// mallinfo2 counts glibc's mmapped blocks (hblks) and the heap (arena).
TEST(Allocator, LargeBlocksComeFromTheHeapAndStayThere) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer replaces malloc";
#elif defined(__GLIBC__)
  const Status s = keep_large_allocations_on_heap();
  ASSERT_TRUE(s) << s.to_string();
  constexpr std::size_t kBlock = std::size_t{64} << 20;
  const struct mallinfo2 before = mallinfo2();
  void* block = std::malloc(kBlock);
  ASSERT_NE(block, nullptr);
  std::memset(block, 1, kBlock);
  const struct mallinfo2 held = mallinfo2();
  EXPECT_EQ(held.hblks, before.hblks) << "the block was mmapped";
  EXPECT_GE(held.arena, before.arena + kBlock) << "the block is not on the heap";
  std::free(block);
  const struct mallinfo2 freed = mallinfo2();
  EXPECT_GE(freed.arena, kBlock) << "the heap was trimmed";
  EXPECT_GE(freed.fordblks, kBlock) << "the freed block is not kept for reuse";
#else
  GTEST_SKIP() << "glibc's malloc settings only";
#endif
}

}  // namespace
}  // namespace cobsp
