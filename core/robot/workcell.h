#pragma once
// Where things are around the robot: the object on the table (bMo) and the
// camera on the flange (eMc). The simulated robot, the emulator and the
// simulated camera share one, so the camera sees what the arm points at.
//
//   Workcell cell = Workcell::standard();
//   arm.moveFlangeTo(cell.flangeFor(episode.oMc0));   // camera at oMc0
//   Pose oMc = cell.cameraInObject(state.bMe);

#include "geometry/se3.h"

namespace hyperservo {

struct Workcell {
  Pose bMo = Pose::Identity();  // object frame in the robot base frame (table at z = 0 of both)
  Pose eMc = Pose::Identity();  // camera frame on the flange

  // The object 0.45 m in front of the base, the camera 5 cm off the flange
  // axis and 3 cm out, looking along the flange's z (a typical eye-in-hand mount).
  static Workcell standard() {
    Workcell cell;
    cell.bMo.translation() = Eigen::Vector3d(0.0, -0.45, 0.0);
    cell.eMc.translation() = Eigen::Vector3d(0.0, -0.05, 0.03);
    return cell;
  }
  Pose flangeFor(const Pose& oMc) const { return bMo * oMc * eMc.inverse(); }
  Pose cameraInObject(const Pose& bMe) const { return bMo.inverse() * bMe * eMc; }
};

}  // namespace hyperservo
