// allocator.cpp: freed large blocks stay in the process heap, so the next
// training batch's tensors do not page-fault in anew.
#include "util/allocator.h"

#include <gtest/gtest.h>

#include <malloc.h>
#include <cstdlib>
#include <cstring>

namespace hyperservo {
namespace {

TEST(Allocator, AFreedLargeBlockStaysInTheHeap) {
  keepFreedMemoryInTheHeap();
  const std::size_t size = std::size_t{48} << 20;  // above glibc's 32 MiB mmap threshold
  // volatile, so that the compiler cannot drop the allocation (it may elide a malloc/free pair)
  char* volatile block = static_cast<char*>(std::malloc(size));
  ASSERT_NE(block, nullptr);
  std::memset(block, 1, size);
  EXPECT_EQ(block[size / 2], 1);
  std::free(block);
  EXPECT_GE(mallinfo2().fordblks, size);  // free bytes kept by malloc, not given back
}

}  // namespace
}  // namespace hyperservo
