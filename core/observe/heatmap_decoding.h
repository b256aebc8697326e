#pragma once
// From a heatmap network's output to an Observation: NeuralObserver's
// decoding, apart so that tests can drive it with heatmaps they draw.
// Includes torch: only core's sources and tests include it.

#include "observe/observer.h"
#include "observe/observer_rules.h"

#include <torch/torch.h>

#include <optional>

namespace hyperservo {

// An input pixel (the network's resized image) in camera pixels: a double,
// or a tensor of them (stage 3's differentiable keypoints).
template <class Pixel>
Pixel toCameraPixel(const Pixel& input, double toCamera) {
  return (input + 0.5) * toCamera - 0.5;
}
// Its inverse: a camera pixel in the network's input pixels.
inline double toInputPixel(double camera, double toCamera) { return (camera + 0.5) / toCamera - 0.5; }

// `heatmaps`: one image's [n, h, w] maps at `stride` input pixels per cell;
// `toCamera`: camera pixels per input pixel. Each keypoint at its map's
// peak, found when every peak reaches rules.minimumPeak and (4 keypoints or
// more) they fit a rigid view that, without `previous`, is no grazing view
// of a planar object; where they do not, the search down to
// rules.searchPeak and then the completion, near `previous` (the last
// keypoints found, camera pixels) when it is given. ObserverRules documents
// each rule.
Observation decodeHeatmaps(const torch::Tensor& heatmaps, int stride, double toCamera, const CameraModel& camera,
                           const ObjectModel& object, const std::optional<Eigen::VectorXd>& previous,
                           const ObserverRules& rules = ObserverRules());

}  // namespace hyperservo
