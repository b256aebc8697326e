#pragma once
// One visited state of a servo episode, in simulation (eval) or on a robot
// (the servo loop), and the keypoint error both judge convergence by.

#include "geometry/se3.h"

#include <Eigen/Core>

namespace hyperservo {

struct StepRecord {
  int step = 0;
  Pose oMc;
  Eigen::VectorXd s, sStar;                  // true projections, pixels
  Eigen::VectorXd sObserved, sStarObserved;  // what the controller saw (noise)
  Eigen::VectorXd Z, ZStar;                  // depths in the current and desired camera
  Twist v = Twist::Zero();                   // commanded twist after clipping
  bool hasCommand = false;                   // false on the episode's last state
  Eigen::VectorXd robotJoints;               // the carrying robot's joints (rad), when a robot carries the camera
};

// Sum over keypoints of |u - u*| + |v - v*| in pixels: the protocol's δf test.
inline double keypointErrorPx(const Eigen::VectorXd& keypoints, const Eigen::VectorXd& sStar) {
  return (keypoints - sStar).cwiseAbs().sum();
}

}  // namespace hyperservo
