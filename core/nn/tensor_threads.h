#pragma once
// How many threads LibTorch (and the OpenMP BLAS under it) gives one
// computation, without including torch: a run that spreads episodes over
// threads sets 1, so two workers do not each ask for every core.

namespace hyperservo {

// Sets LibTorch's intra-op threads for the process (threads started later
// take it too); 0: one per core. Returns the count before.
int setTensorThreads(int threads);

// Sets `threads` (when above 0) for its lifetime, then what was set before.
class TensorThreadsDuringRun {
 public:
  explicit TensorThreadsDuringRun(int threads) : before_(threads > 0 ? setTensorThreads(threads) : 0) {}
  ~TensorThreadsDuringRun() {
    if (before_ > 0) setTensorThreads(before_);
  }
  TensorThreadsDuringRun(const TensorThreadsDuringRun&) = delete;
  TensorThreadsDuringRun& operator=(const TensorThreadsDuringRun&) = delete;

 private:
  int before_;
};

}  // namespace hyperservo
