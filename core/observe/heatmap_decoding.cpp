#include "observe/heatmap_decoding.h"

#include "nn/observer_network.h"
#include "observe/neural_observer.h"
#include "scene/object_pose.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace hyperservo {

namespace {

// The poses of `object` that put every keypoint but `left` at `pixels`.
std::vector<Pose> posesWithout(const CameraModel& camera, const ObjectModel& object, const Eigen::VectorXd& pixels,
                               std::size_t left) {
  ObjectModel others = object;
  others.keypoints.erase(others.keypoints.begin() + static_cast<std::ptrdiff_t>(left));
  Eigen::VectorXd seen(2 * others.size());
  for (std::size_t k = 0, j = 0; k < object.size(); ++k) {
    if (k != left) seen.segment<2>(2 * j++) = pixels.segment<2>(2 * k);
  }
  return estimateObjectPoses(camera, others, seen);
}

// Why a set of keypoints (camera pixels) is not a view the observer believes,
// or nothing where it is one: a rigid view of the object within
// rules.maximumReprojectionPx and, without a prior, one no steeper than
// rules.viewLimitDeg allows.
std::optional<std::string> viewDoubt(const CameraModel& camera, const ObjectModel& object,
                                     const Eigen::VectorXd& pixels, bool withPrior, const ObserverRules& rules) {
  const std::optional<Pose> cMo = estimateObjectPose(camera, object, pixels);
  const double reprojectionPx =
      cMo ? rigidReprojectionRmsPx(camera, object, pixels, *cMo) : std::numeric_limits<double>::infinity();
  if (reprojectionPx > rules.maximumReprojectionPx) {
    return "the keypoints fit no rigid view of the object (reprojection " + std::to_string(reprojectionPx) + " px)";
  }
  if (withPrior) return std::nullopt;
  const bool planar = object.planeNormal().has_value();
  const double angleDeg = viewAngleDeg(object, *cMo), limitDeg = rules.viewLimitDeg(planar);
  if (angleDeg <= limitDeg) return std::nullopt;
  auto degrees = [](double angle) { return std::to_string(static_cast<int>(std::lround(angle))); };
  if (planar && limitDeg >= rules.maximumPlanarViewAngleDeg) {
    return "the keypoints fit only a grazing view of the planar object (" + degrees(angleDeg) +
           " degrees from its normal; maximum_planar_view_angle_deg " + degrees(limitDeg) + ")";
  }
  return "the keypoints fit only a view " + degrees(angleDeg) + " degrees from the object's " +
         (planar ? "normal" : "z axis") + ", steeper than the model's training views (up to " +
         degrees(rules.trainedViewAngleDeg) + " degrees; beyond_training_views_deg " +
         degrees(rules.beyondTrainingViewsDeg) + ")";
}

bool believableView(const CameraModel& camera, const ObjectModel& object, const Eigen::VectorXd& pixels, bool withPrior,
                    const ObserverRules& rules) {
  return !viewDoubt(camera, object, pixels, withPrior, rules);
}

// `predicted`: a keypoint placed where the others' view puts it, not seen.
void setFound(Observation& observation, const Eigen::VectorXd& pixels,
              std::optional<std::size_t> predicted = std::nullopt) {
  observation.found = true;
  observation.pixels = pixels;
  observation.states.assign(pixels.size() / 2, Visibility::Visible);
  if (predicted) observation.states[*predicted] = Visibility::Occluded;
  observation.message.clear();
}

// The search down to rules.searchPeak: each keypoint's strongest local
// maxima (near its last position, with `previous`), the strongest set that
// fits a plausible rigid view; failing that, the completion of
// rules.completionPeak. Sets `o` found where either succeeds.
void searchHypotheses(const torch::Tensor& heatmaps, int stride, const Eigen::VectorXd* previous, double toCamera,
                      const CameraModel& camera, const ObjectModel& object, const ObserverRules& rules,
                      Observation& observation) {
  const std::size_t count = object.size();
  const std::vector<std::vector<HeatmapPeak>> peaks = heatmapLocalPeaks(heatmaps, stride, rules.completionPeak, 64);
  auto nearPrevious = [&](const Eigen::Vector2d& uv, std::size_t keypoint) {
    return !previous || (uv - previous->segment<2>(2 * keypoint)).norm() <= rules.trackingRadiusPx;
  };
  // Each keypoint's hypotheses, in camera pixels: few enough that the sets
  // to check stay at most 3^5 = 243 PnP solutions (2^8 for 6 to 8 keypoints).
  const std::size_t perKeypoint = count <= 5 ? 3 : count <= 8 ? 2 : 1;
  std::vector<std::vector<std::pair<Eigen::Vector2d, double>>> hypotheses(count);
  std::vector<std::size_t> without;  // keypoints with no hypothesis
  for (std::size_t k = 0; k < count; ++k) {
    for (const HeatmapPeak& p : peaks[k]) {
      const Eigen::Vector2d uv(toCameraPixel(p.x, toCamera), toCameraPixel(p.y, toCamera));
      if (p.value >= rules.searchPeak && nearPrevious(uv, k) && hypotheses[k].size() < perKeypoint) {
        hypotheses[k].emplace_back(uv, p.value);
      }
    }
    if (hypotheses[k].empty()) without.push_back(k);
  }
  if (without.size() > 1) return;  // keep the message of the strongest peaks
  if (without.empty()) {
    // Every set of one hypothesis per keypoint, the strongest first.
    std::vector<std::vector<std::size_t>> sets(1, std::vector<std::size_t>(count, 0));
    for (std::size_t k = 0; k < count; ++k) {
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
      for (std::size_t k = 0; k < count; ++k) sum += hypotheses[k][set[k]].second;
      return sum;
    };
    std::stable_sort(sets.begin(), sets.end(),
                     [&](const auto& lhs, const auto& rhs) { return strength(lhs) > strength(rhs); });
    for (const auto& set : sets) {
      Eigen::VectorXd pixels(2 * count);
      for (std::size_t k = 0; k < count; ++k) pixels.segment<2>(2 * k) = hypotheses[k][set[k]].first;
      if (believableView(camera, object, pixels, previous != nullptr, rules)) {
        setFound(observation, pixels);
        return;
      }
    }
  }
  // Completion: one keypoint's strong maxima all lie on look-alikes (or it
  // has none), the others' strongest are right. Their view (PnP, or each of
  // P3P's solutions) predicts where it is; its strongest local maximum there,
  // down to kCompletionPeak, completes the set. The strongest believable
  // completion wins.
  std::vector<std::size_t> candidates = without;
  if (candidates.empty())
    for (std::size_t k = 0; k < count; ++k) candidates.push_back(k);
  Eigen::VectorXd base = Eigen::VectorXd::Constant(2 * count, std::numeric_limits<double>::quiet_NaN());
  for (std::size_t k = 0; k < count; ++k) {
    if (!hypotheses[k].empty()) base.segment<2>(2 * k) = hypotheses[k].front().first;
  }
  double bestStrength = -std::numeric_limits<double>::infinity();
  Eigen::VectorXd best;
  std::optional<std::size_t> bestPredicted;
  for (const std::size_t left : candidates) {
    double othersStrength = 0;
    for (std::size_t k = 0; k < count; ++k) {
      if (k != left) othersStrength += hypotheses[k].front().second;
    }
    for (const Pose& cMo : posesWithout(camera, object, base, left)) {
      const Projection predicted = projectPoints(camera, cMo.inverse(), object.points());
      if (!predicted.allInFront) continue;
      const Eigen::Vector2d where = predicted.pixels.segment<2>(2 * left);
      bool nearAPeak = false;
      for (const HeatmapPeak& p : peaks[left]) {  // strongest first
        const Eigen::Vector2d uv(toCameraPixel(p.x, toCamera), toCameraPixel(p.y, toCamera));
        if ((uv - where).norm() > rules.completionRadiusPx || !nearPrevious(uv, left)) continue;
        nearAPeak = true;
        Eigen::VectorXd pixels = base;
        pixels.segment<2>(2 * left) = uv;
        if (othersStrength + p.value > bestStrength &&
            believableView(camera, object, pixels, previous != nullptr, rules)) {
          bestStrength = othersStrength + p.value;
          best = pixels;
          bestPredicted.reset();
        }
        break;
      }
      // Tracking, with no maximum at all where the others' view puts the
      // keypoint (a corner lost in the table's print for a few frames): the
      // prediction itself, the view nearest to the keypoint's last position
      // first, after every completion a maximum backs.
      if (!nearAPeak && previous && nearPrevious(where, left)) {
        const double strength =
            othersStrength - 1.0 - (where - previous->segment<2>(2 * left)).norm() / rules.trackingRadiusPx;
        Eigen::VectorXd pixels = base;
        pixels.segment<2>(2 * left) = where;
        if (strength > bestStrength && believableView(camera, object, pixels, true, rules)) {
          bestStrength = strength;
          best = pixels;
          bestPredicted = left;
        }
      }
    }
  }
  if (best.size() > 0) setFound(observation, best, bestPredicted);
}

// A found keypoint the model learnt to tell hidden (ObserverRules::seenAtPeak):
// the strongest cell within one of its position decides.
void markHidden(const torch::Tensor& heatmaps, int stride, double toCamera, const ObserverRules& rules,
                Observation& observation) {
  if (!observation.found || rules.learntOccludedPeak >= rules.visiblePeak) return;
  const torch::Tensor maps = heatmaps.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  const int64_t rows = maps.size(1), cols = maps.size(2);
  const float* data = maps.data_ptr<float>();
  for (std::size_t k = 0; k < observation.states.size(); ++k) {
    if (observation.states[k] != Visibility::Visible) continue;
    auto cellOf = [&](double cameraPixel) {
      return static_cast<int64_t>(std::lround((toInputPixel(cameraPixel, toCamera) - 0.5 * (stride - 1)) / stride));
    };
    const int64_t cx = cellOf(observation.pixels(2 * k)), cy = cellOf(observation.pixels(2 * k + 1));
    float peak = 0.0f;
    for (int64_t y = std::max<int64_t>(0, cy - 1); y <= std::min(rows - 1, cy + 1); ++y)
      for (int64_t x = std::max<int64_t>(0, cx - 1); x <= std::min(cols - 1, cx + 1); ++x)
        peak = std::max(peak, data[(static_cast<int64_t>(k) * rows + y) * cols + x]);
    if (!rules.seenAtPeak(peak)) observation.states[k] = Visibility::Occluded;
  }
}

}  // namespace

Observation decodeHeatmaps(const torch::Tensor& heatmaps, int stride, double toCamera, const CameraModel& camera,
                           const ObjectModel& object, const std::optional<Eigen::VectorXd>& previous,
                           const ObserverRules& rules) {
  Observation observation;
  const std::size_t count = object.size();
  observation.states.assign(count, Visibility::Unlabeled);
  observation.pixels = Eigen::VectorXd::Constant(2 * count, std::numeric_limits<double>::quiet_NaN());
  const std::vector<HeatmapPeak> peaks = heatmapStrongestPeaks(heatmaps, stride);  // input pixels; trained to peak at 1
  int seen = 0;
  for (std::size_t k = 0; k < count; ++k) {
    observation.pixels(2 * k) = toCameraPixel(peaks[k].x, toCamera);
    observation.pixels(2 * k + 1) = toCameraPixel(peaks[k].y, toCamera);
    if (peaks[k].value >= rules.minimumPeak) {
      observation.states[k] = Visibility::Visible;
      ++seen;
    }
  }
  observation.found = seen == static_cast<int>(count);
  const bool usable = previous && previous->size() == static_cast<Eigen::Index>(2 * count) && previous->allFinite();
  if (!observation.found) {
    observation.message = std::to_string(count - seen) + " keypoint(s) below the confidence threshold";
  } else if (count >= 4) {
    // Without a prior the strongest peaks meet the search's view-angle rule
    // too: a corner on a look-alike can still fit a rigid view, a grazing one.
    if (std::optional<std::string> doubt = viewDoubt(camera, object, observation.pixels, usable, rules)) {
      observation.found = false;
      observation.message = std::move(*doubt);
    }
  }
  if (!observation.found && count >= 4) {
    searchHypotheses(heatmaps, stride, usable ? &*previous : nullptr, toCamera, camera, object, rules, observation);
  }
  markHidden(heatmaps, stride, toCamera, rules, observation);
  return observation;
}

}  // namespace hyperservo
