#include "util/worker_pool.h"

#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace hyperservo {

void runOnWorkers(int workers, std::atomic<bool>& stop, const std::function<void(int worker)>& work) {
  std::mutex mutex;
  std::exception_ptr failure;
  auto guarded = [&](int worker) {
    try {
      work(worker);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!failure) failure = std::current_exception();
      stop = true;
    }
  };
  if (workers <= 1) {
    guarded(0);
  } else {
    std::vector<std::thread> pool;
    for (int worker = 0; worker < workers; ++worker) pool.emplace_back(guarded, worker);
    for (std::thread& thread : pool) thread.join();
  }
  if (failure) std::rethrow_exception(failure);
}

}  // namespace hyperservo
