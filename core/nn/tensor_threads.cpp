#include "nn/tensor_threads.h"

#include <torch/torch.h>

#include <algorithm>
#include <thread>

namespace hyperservo {

int setTensorThreads(int threads) {
  const int before = torch::get_num_threads();
  torch::set_num_threads(threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  return before;
}

}  // namespace hyperservo
