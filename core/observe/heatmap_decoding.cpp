#include "observe/heatmap_decoding.h"

#include "control/pbvs_pnp.h"
#include "nn/observer_network.h"
#include "observe/neural_observer.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hyperservo {

namespace {

// An input pixel (the network's resized image) in camera pixels.
double toCameraPixel(double input, double toCamera) { return (input + 0.5) * toCamera - 0.5; }

// The search of NeuralObserver::kSearchPeak: each keypoint's strongest local
// maxima (near its last position, with `previous`), the strongest set that
// fits a plausible rigid view. Sets `o` found where it succeeds.
void searchHypotheses(const torch::Tensor& heatmaps, int stride, const Eigen::VectorXd* previous, double toCamera,
                      const CameraModel& camera, const ObjectModel& object, Observation& o) {
  const std::size_t n = object.size();
  const std::vector<std::vector<HeatmapPeak>> peaks = heatmapLocalPeaks(heatmaps, stride, NeuralObserver::kSearchPeak, 64);
  // Each keypoint's hypotheses, in camera pixels: few enough that the sets
  // to check stay at most 3^5 = 243 PnP solutions (2^8 for 6 to 8 keypoints).
  const std::size_t perKeypoint = n <= 5 ? 3 : n <= 8 ? 2 : 1;
  std::vector<std::vector<std::pair<Eigen::Vector2d, double>>> hypotheses(n);
  for (std::size_t k = 0; k < n; ++k) {
    for (const HeatmapPeak& p : peaks[k]) {
      const Eigen::Vector2d uv(toCameraPixel(p.x, toCamera), toCameraPixel(p.y, toCamera));
      const bool near = !previous || (uv - previous->segment<2>(2 * k)).norm() <= NeuralObserver::kTrackingRadiusPx;
      if (near && hypotheses[k].size() < perKeypoint) hypotheses[k].emplace_back(uv, p.value);
    }
    if (hypotheses[k].empty()) return;  // keep the message of the strongest peaks
  }
  // Every set of one hypothesis per keypoint, the strongest first.
  std::vector<std::vector<std::size_t>> sets(1, std::vector<std::size_t>(n, 0));
  for (std::size_t k = 0; k < n; ++k) {
    std::vector<std::vector<std::size_t>> more;
    for (const auto& set : sets)
      for (std::size_t i = 0; i < hypotheses[k].size(); ++i) {
        more.push_back(set);
        more.back()[k] = i;
      }
    sets = std::move(more);
  }
  auto strength = [&](const std::vector<std::size_t>& set) {
    double sum = 0;
    for (std::size_t k = 0; k < n; ++k) sum += hypotheses[k][set[k]].second;
    return sum;
  };
  std::stable_sort(sets.begin(), sets.end(), [&](const auto& l, const auto& r) { return strength(l) > strength(r); });
  const double minimumViewCosine = std::cos(NeuralObserver::kMaximumSearchViewAngleRad);
  for (const auto& set : sets) {
    Eigen::VectorXd pixels(2 * n);
    for (std::size_t k = 0; k < n; ++k) pixels.segment<2>(2 * k) = hypotheses[k][set[k]].first;
    const std::optional<Pose> cMo = estimateObjectPose(camera, object, pixels);
    if (!cMo || rigidReprojectionRmsPx(camera, object, pixels, *cMo) > NeuralObserver::kMaximumReprojectionPx) continue;
    if (!previous) {
      // The angle between the line of sight and the object's z axis (up from its table).
      const Eigen::Vector3d up = cMo->linear().col(2), towards = cMo->translation().normalized();
      if (std::abs(up.dot(towards)) < minimumViewCosine) continue;
    }
    o.found = true;
    o.pixels = pixels;
    o.states.assign(n, Visibility::Visible);
    o.message.clear();
    return;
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
    o.pixels(2 * k) = toCameraPixel(positions[k][0].item<double>(), toCamera);
    o.pixels(2 * k + 1) = toCameraPixel(positions[k][1].item<double>(), toCamera);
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
  if (!o.found && n >= 4) {
    const bool usable = previous && previous->size() == static_cast<Eigen::Index>(2 * n) && previous->allFinite();
    searchHypotheses(heatmaps, stride, usable ? &*previous : nullptr, toCamera, camera, object, o);
  }
  return o;
}

}  // namespace hyperservo
