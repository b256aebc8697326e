// object_pose.cpp: the object's pose from its keypoints' pixels.
#include "scene/object_pose.h"

#include <gtest/gtest.h>

#include <limits>

namespace hyperservo {
namespace {

TEST(ObjectPose, ExactProjectionsGiveTheTruePoseAndAMissingPixelNone) {
  const CameraModel camera = CameraModel::defaultCamera();
  for (const char* name : {"apriltag", "charging_port", "toy_horse"}) {
    const ObjectModel object = ObjectModel::loadByNameOrPath(name);
    const Pose oMc = lookAt({0.04, -0.03, 0.3}, object.centroid(), 0.7);
    Eigen::VectorXd pixels = projectPoints(camera, oMc, object.points()).pixels;
    const std::optional<Pose> cMo = estimateObjectPose(camera, object, pixels);
    ASSERT_TRUE(cMo.has_value()) << name;
    EXPECT_TRUE(cMo->isApprox(oMc.inverse(), 1e-6)) << name;
    EXPECT_FALSE(estimateObjectPoses(camera, object, pixels).empty()) << name;
    pixels(0) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(estimateObjectPose(camera, object, pixels).has_value()) << name;
  }
}

}  // namespace
}  // namespace hyperservo
