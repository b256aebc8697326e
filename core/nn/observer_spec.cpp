#include "nn/observer_spec.h"

#include "util/errors.h"

namespace hyperservo {

void checkObserverArchitecture(const std::string& backbone, int stride) {
  if (backbone != "light" && backbone != "resnet18") {
    throw InputError("--backbone: expected light or resnet18, got \"" + backbone + "\"");
  }
  if (backbone == "light" && stride != 4 && stride != 8) {
    throw InputError("--stride: the light backbone has heatmaps at stride 4 or 8, not " + std::to_string(stride));
  }
  if (backbone == "resnet18" && stride != 8) {
    throw InputError("--stride: the resnet18 backbone has heatmaps at stride 8, not " + std::to_string(stride));
  }
}

}  // namespace hyperservo
