#include "train/motion_labels.h"

#include "observe/observer.h"
#include "scene/object_pose.h"

#include <Eigen/Cholesky>

#include <cmath>
#include <limits>

namespace hyperservo {

namespace {

constexpr int kMaximumGuesses = 40;  // bounds the O(guesses x frames) vote on long episodes

// The keypoints where the object at bMo appears in a camera at bMc; empty
// when one is behind the camera.
Eigen::VectorXd projected(const CameraModel& camera, const ObjectModel& object, const Pose& bMo, const Pose& bMc) {
  const Projection projection = projectPoints(camera, bMo.inverse() * bMc, object.points());
  return projection.allInFront ? projection.pixels : Eigen::VectorXd();
}

// How far a frame's detection lies from the object at bMo (infinity behind the camera).
double reprojectionRms(const CameraModel& camera, const ObjectModel& object, const Pose& bMo,
                       const MotionLabelFrame& frame) {
  return rigidReprojectionRmsPx(camera, object, *frame.observed, frame.bMc.inverse() * bMo);
}

double meanReprojectionRms(const CameraModel& camera, const ObjectModel& object, const Pose& bMo,
                           const std::vector<MotionLabelFrame>& frames, const std::vector<std::size_t>& which) {
  if (which.empty()) return std::numeric_limits<double>::infinity();
  double sum = 0.0;
  for (std::size_t i : which) sum += reprojectionRms(camera, object, bMo, frames[i]);
  return sum / static_cast<double>(which.size());
}

std::vector<std::size_t> agreeing(const CameraModel& camera, const ObjectModel& object, const Pose& bMo,
                                  const std::vector<MotionLabelFrame>& frames, const std::vector<std::size_t>& observed,
                                  double inlierPx) {
  std::vector<std::size_t> inliers;
  for (std::size_t i : observed)
    if (reprojectionRms(camera, object, bMo, frames[i]) <= inlierPx) inliers.push_back(i);
  return inliers;
}

// Gauss-Newton (damped) on bMo <- bMo * exp(delta), the reprojection error
// summed over the agreeing frames; a numeric Jacobian (6 columns) suffices.
Pose refine(const CameraModel& camera, const ObjectModel& object, Pose bMo, const std::vector<MotionLabelFrame>& frames,
            const std::vector<std::size_t>& inliers) {
  const int perFrame = 2 * static_cast<int>(object.size());
  auto residuals = [&](const Pose& pose, Eigen::VectorXd& stacked) {
    stacked.resize(perFrame * static_cast<int>(inliers.size()));
    for (std::size_t k = 0; k < inliers.size(); ++k) {
      const Eigen::VectorXd frameProjection = projected(camera, object, pose, frames[inliers[k]].bMc);
      if (frameProjection.size() == 0) return false;
      stacked.segment(perFrame * static_cast<int>(k), perFrame) = frameProjection - *frames[inliers[k]].observed;
    }
    return true;
  };
  Eigen::VectorXd residual;
  if (!residuals(bMo, residual)) return bMo;
  double cost = residual.squaredNorm();
  for (int iteration = 0; iteration < 10; ++iteration) {
    Eigen::MatrixXd jacobianMatrix(residual.size(), 6);
    for (int j = 0; j < 6; ++j) {
      Twist delta = Twist::Zero();
      delta(j) = 1e-6;
      Eigen::VectorXd rj;
      if (!residuals(bMo * se3Exp(delta), rj)) return bMo;
      jacobianMatrix.col(j) = (rj - residual) / 1e-6;
    }
    Eigen::Matrix<double, 6, 6> normal = jacobianMatrix.transpose() * jacobianMatrix;
    normal.diagonal() *= 1.0 + 1e-6;
    const Twist step = -normal.ldlt().solve(jacobianMatrix.transpose() * residual);
    const Pose next = bMo * se3Exp(step);
    Eigen::VectorXd rn;
    if (!step.allFinite() || !residuals(next, rn) || rn.squaredNorm() >= cost) break;
    bMo = next;
    residual = rn;
    cost = rn.squaredNorm();
  }
  return bMo;
}

}  // namespace

MotionLabels labelFromMotion(const CameraModel& camera, const ObjectModel& object,
                             const std::vector<MotionLabelFrame>& frames, const MotionLabelOptions& options) {
  MotionLabels labels;
  std::vector<std::size_t> observed;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto& seen = frames[i].observed;
    if (!seen || seen->size() != 2 * static_cast<Eigen::Index>(object.size()) || !seen->allFinite()) continue;
    observed.push_back(i);
  }
  labels.observedFrames = static_cast<int>(observed.size());
  const int needed =
      std::max(options.minimumInliers,
               static_cast<int>(std::ceil(options.minimumInlierShare * static_cast<double>(observed.size()))));
  if (object.size() < 4) {
    labels.message = "the object has fewer than 4 keypoints: one view's pose is not checked";
    return labels;
  }
  if (static_cast<int>(observed.size()) < needed) {
    labels.message = "the observer found the object in " + std::to_string(observed.size()) + " frames, fewer than " +
                     std::to_string(needed);
    return labels;
  }
  // The vote: each observed frame's guess, scored by how many frames agree with it.
  const std::size_t stride = std::max<std::size_t>(1, observed.size() / kMaximumGuesses);
  std::vector<std::size_t> best;
  double bestRms = std::numeric_limits<double>::infinity();
  for (std::size_t g = 0; g < observed.size(); g += stride) {
    const MotionLabelFrame& frame = frames[observed[g]];
    const std::optional<Pose> cMo = estimateObjectPose(camera, object, *frame.observed);
    if (!cMo) continue;
    const Pose guess = frame.bMc * *cMo;
    const std::vector<std::size_t> inliers = agreeing(camera, object, guess, frames, observed, options.inlierPx);
    const double rms = meanReprojectionRms(camera, object, guess, frames, inliers);
    if (inliers.size() > best.size() || (inliers.size() == best.size() && rms < bestRms)) {
      best = inliers;
      bestRms = rms;
      labels.bMo = guess;
    }
  }
  // Refine on the agreeing frames, then once more on those that agree with the refined pose.
  for (int round = 0; round < 2 && !best.empty(); ++round) {
    labels.bMo = refine(camera, object, labels.bMo, frames, best);
    best = agreeing(camera, object, labels.bMo, frames, observed, options.inlierPx);
  }
  labels.inlierFrames = static_cast<int>(best.size());
  if (labels.inlierFrames < needed) {
    labels.message = std::to_string(labels.inlierFrames) + " of " + std::to_string(observed.size()) +
                     " frames agree on one object pose, fewer than " + std::to_string(needed);
    return labels;
  }
  labels.inlierRmsPx = meanReprojectionRms(camera, object, labels.bMo, frames, best);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const MotionLabelFrame& frame : frames) {
    const Projection projection = projectPoints(camera, labels.bMo.inverse() * frame.bMc, object.points());
    Eigen::VectorXd pixels = projection.pixels;
    for (Eigen::Index k = 0; k < static_cast<Eigen::Index>(object.size()); ++k) {
      if (projection.depths(k) <= 0 || !camera.inImage(pixels.segment<2>(2 * k)))
        pixels.segment<2>(2 * k).setConstant(nan);
    }
    labels.pixels.push_back(pixels);
  }
  labels.found = true;
  return labels;
}

}  // namespace hyperservo
