#pragma once
// The camera, object and poses the control tests share.

#include "control/controller.h"

namespace hyperservo::test_support {

struct Fixture {
  CameraModel camera = CameraModel::defaultCamera();
  ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  Pose oMd = lookAt({0.02, -0.01, 0.15}, {0, 0, 0}, 0.3);
  Pose oMc = lookAt({-0.06, 0.04, 0.3}, {0, 0, 0}, -1.2);

  DesiredObservation desired() const {
    const Projection p = projectPoints(camera, oMd, object.points());
    return {p.pixels, p.depths, oMd};
  }
  ServoState state() const {
    const Projection p = projectPoints(camera, oMc, object.points());
    return {p.pixels, p.depths, oMc};
  }
};

}  // namespace hyperservo::test_support
