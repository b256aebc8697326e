#include "observe/heatmap_decoding.h"

#include "nn/observer_network.h"
#include "observe/neural_observer.h"

#include <algorithm>
#include <limits>

namespace hyperservo {

namespace {

// The tracking step (NeuralObserver::kTrackingPeak): sets `o` found where it succeeds.
void trackFromPrevious(const torch::Tensor& heatmaps, int stride, const Eigen::VectorXd& previous, double toCamera,
                       const CameraModel& camera, const ObjectModel& object, Observation& o) {
  constexpr double kTrackingPeak = NeuralObserver::kTrackingPeak, kTrackingRadiusPx = NeuralObserver::kTrackingRadiusPx;
  const std::size_t n = object.size();
  const std::vector<std::vector<HeatmapPeak>> peaks = heatmapLocalPeaks(heatmaps, stride, kTrackingPeak, 64);
  // Each keypoint's hypotheses near its last position, in camera pixels.
  std::vector<std::vector<std::pair<Eigen::Vector2d, double>>> near(n);
  for (std::size_t k = 0; k < n; ++k) {
    for (const HeatmapPeak& p : peaks[k]) {
      const Eigen::Vector2d uv((p.x + 0.5) * toCamera - 0.5, (p.y + 0.5) * toCamera - 0.5);
      if ((uv - previous.segment<2>(2 * k)).norm() <= kTrackingRadiusPx && near[k].size() < 3) near[k].emplace_back(uv, p.value);
    }
    if (near[k].empty()) return;  // keep the untracked message
  }
  // Every set of one hypothesis per keypoint (at most 3^n), the strongest first.
  std::vector<std::vector<std::size_t>> sets(1, std::vector<std::size_t>(n, 0));
  for (std::size_t k = 0; k < n; ++k) {
    std::vector<std::vector<std::size_t>> more;
    for (const auto& set : sets)
      for (std::size_t i = 0; i < near[k].size(); ++i) {
        more.push_back(set);
        more.back()[k] = i;
      }
    sets = std::move(more);
  }
  auto strength = [&](const std::vector<std::size_t>& set) {
    double sum = 0;
    for (std::size_t k = 0; k < n; ++k) sum += near[k][set[k]].second;
    return sum;
  };
  std::stable_sort(sets.begin(), sets.end(), [&](const auto& l, const auto& r) { return strength(l) > strength(r); });
  for (const auto& set : sets) {
    Eigen::VectorXd pixels(2 * n);
    for (std::size_t k = 0; k < n; ++k) pixels.segment<2>(2 * k) = near[k][set[k]].first;
    if (rigidReprojectionRmsPx(camera, object, pixels) <= NeuralObserver::kMaximumReprojectionPx) {
      o.found = true;
      o.pixels = pixels;
      o.states.assign(n, Visibility::Visible);
      o.message.clear();
      return;
    }
  }
}

}  // namespace

Observation decodeHeatmaps(const torch::Tensor& heatmaps, int stride, double toCamera, const CameraModel& camera,
                           const ObjectModel& object, const std::optional<Eigen::VectorXd>& previous) {
  Observation o;
  const std::size_t n = object.size();
  o.states.assign(n, Visibility::Unlabeled);
  o.pixels = Eigen::VectorXd::Constant(2 * n, std::numeric_limits<double>::quiet_NaN());
  const torch::Tensor positions = heatmapPeakPositions(heatmaps.unsqueeze(0), stride)[0];  // [n, 2] input pixels
  const torch::Tensor peaks = std::get<0>(heatmaps.flatten(1).max(1));   // trained to peak at 1
  int seen = 0;
  for (std::size_t k = 0; k < n; ++k) {
    o.pixels(2 * k) = (positions[k][0].item<double>() + 0.5) * toCamera - 0.5;
    o.pixels(2 * k + 1) = (positions[k][1].item<double>() + 0.5) * toCamera - 0.5;
    if (peaks[k].item<double>() >= NeuralObserver::kMinimumPeak) {
      o.states[k] = Visibility::Visible;
      ++seen;
    }
  }
  o.found = seen == static_cast<int>(n);
  if (!o.found) {
    o.message = std::to_string(n - seen) + " keypoint(s) below the confidence threshold";
  } else {
    const double reprojectionPx = rigidReprojectionRmsPx(camera, object, o.pixels);
    if (reprojectionPx > NeuralObserver::kMaximumReprojectionPx) {
      o.found = false;
      o.message = "the keypoints fit no rigid view of the object (reprojection " + std::to_string(reprojectionPx) + " px)";
    }
  }
  if (!o.found && previous && n >= 4 && previous->size() == static_cast<Eigen::Index>(2 * n) && previous->allFinite()) {
    trackFromPrevious(heatmaps, stride, *previous, toCamera, camera, object, o);
  }
  return o;
}

}  // namespace hyperservo
