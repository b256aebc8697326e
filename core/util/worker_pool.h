#pragma once
// Runs one job on several threads that share a stop flag: the first exception
// any of them throws stops the others and is rethrown once all have ended.
//
//   std::atomic<bool> stop{false};
//   runOnWorkers(jobs, stop, [&](int worker) { while (!stop && ...) ...; });

#include <atomic>
#include <functional>

namespace hyperservo {

// work(worker) for worker = 0..workers-1, each on its own thread (on this one
// when workers is 1).
void runOnWorkers(int workers, std::atomic<bool>& stop, const std::function<void(int worker)>& work);

}  // namespace hyperservo
