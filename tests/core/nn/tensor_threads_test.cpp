// tensor_threads.cpp: LibTorch's thread count set for the process and the
// previous one given back; 0 means one per core.
#include "nn/tensor_threads.h"

#include <gtest/gtest.h>

#include <thread>

namespace hyperservo {
namespace {

TEST(TensorThreads, SetsTheCountAndGivesBackThePreviousOne) {
  const int original = setTensorThreads(3);
  EXPECT_EQ(setTensorThreads(1), 3);
  EXPECT_EQ(setTensorThreads(0), 1);
  EXPECT_EQ(setTensorThreads(original), static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
}

}  // namespace
}  // namespace hyperservo
