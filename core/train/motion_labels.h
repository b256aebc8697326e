#pragma once
// Keypoint labels from the robot's motion: stage 3's optional second
// self-supervision, beside L_E2E. The object stays put while the robot knows
// where its camera is in some fixed frame b (its base, through kinematics and
// hand-eye; in simulation any frame). Each frame where the observer found the
// object gives a guess bMo = bMc * cMo (PnP). The guess that the most frames
// agree with, refined on those frames, is projected into every frame of the
// episode, those the observer missed or got wrong included: labels for the
// scene the robot is in, with no one clicking.
//
//   std::vector<MotionLabelFrame> frames = ...;  // bMc and what the observer found, per image
//   MotionLabels labels = labelFromMotion(camera, object, frames);
//   if (labels.found) train on (image i, labels.pixels[i]) for every i

#include "geometry/camera.h"
#include "geometry/se3.h"
#include "scene/object_model.h"

#include <optional>
#include <string>
#include <vector>

namespace hyperservo {

struct MotionLabelFrame {
  Pose bMc;                                 // the camera in the robot's fixed frame
  std::optional<Eigen::VectorXd> observed;  // the observer's keypoints (camera pixels, 2n), where it found the object
};

struct MotionLabelOptions {
  double inlierPx = 3.0;   // a frame agrees with a guess within this reprojection RMS
  int minimumInliers = 5;  // frames that must agree
  // ...and this share of the frames where the observer found something: a
  // minority view (a mislabelled symmetry, a distractor) labels nothing.
  double minimumInlierShare = 0.5;
};

struct MotionLabels {
  bool found = false;
  Pose bMo = Pose::Identity();
  int observedFrames = 0, inlierFrames = 0;
  double inlierRmsPx = 0.0;  // mean reprojection RMS over the agreeing frames
  // Per frame, the object's keypoints projected (camera pixels, 2n); NaN
  // for a keypoint behind the camera or outside the image.
  std::vector<Eigen::VectorXd> pixels;
  std::string message;  // why nothing was labelled
};

MotionLabels labelFromMotion(const CameraModel& camera, const ObjectModel& object,
                             const std::vector<MotionLabelFrame>& frames, const MotionLabelOptions& options = {});

}  // namespace hyperservo
