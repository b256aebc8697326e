#pragma once
// Where a trainer is inside an epoch (collecting steps, training batches,
// validating), so that a long first epoch shows progress before it ends.

#include <functional>
#include <string>

namespace hyperservo {

struct PhaseProgress {
  int epoch = 0, epochs = 0;  // 1-based epoch
  std::string phase;          // "collect", "train" or "validate"
  long done = 0, total = 0;   // of this phase's units
  std::string unit;           // "steps", "batches", "images", "episodes"
};
using PhaseProgressCallback = std::function<void(const PhaseProgress&)>;

}  // namespace hyperservo
