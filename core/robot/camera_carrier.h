#pragma once
// A robot carrying the camera through an episode, in place of the protocol's
// free camera (oMc <- oMc exp(dt v)). The episode runner drives it; a robot
// adapter (ur5_carrier.h) fills it.
//
//   CameraCarrier carrier = simulatedUr5Carrier(object, Workcell::standard());
//   std::optional<Pose> reached = carrier.start(oMc0, joints);

#include "geometry/se3.h"

#include <Eigen/Core>

#include <functional>
#include <optional>

namespace hyperservo {

// `start` puts the camera at the episode's first pose and says where it got
// (within its inverse kinematics' tolerance), `move` applies one step's camera
// twist and says where the camera went. Both fill the robot's joints, and
// return nullopt when the robot cannot reach the pose or stopped itself (a
// protective stop; `collided` when it hit the table or the object).
struct CameraCarrier {
  std::function<std::optional<Pose>(const Pose& oMc0, Eigen::VectorXd& joints)> start;
  std::function<std::optional<Pose>(const Twist& cameraTwist, double dt, Eigen::VectorXd& joints, bool& collided)> move;
};

}  // namespace hyperservo
