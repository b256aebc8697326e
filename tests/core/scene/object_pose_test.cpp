// object_pose.cpp: the object's pose from its keypoints' pixels.
#include "scene/object_pose.h"

#include "scene/episode_sampler.h"
#include "scene/procedural_object.h"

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

// SQPnP alone stopped in a poor minimum for about a quarter of the desired views
// of non-coplanar four-keypoint objects; every object of four or more keypoints
// must get its true pose from exact pixels. (Objects 1500000 on, a development range.)
TEST(ObjectPose, EveryProceduralObjectOfFourOrMoreKeypointsGetsItsTruePose) {
  const CameraModel camera = CameraModel::defaultCamera();
  int views = 0, fourNonCoplanar = 0;
  for (std::uint64_t seed = 1500000; seed < 1500200; ++seed) {
    const ObjectModel object = proceduralObject(seed);
    if (object.size() < 4) continue;
    bool coplanar = true;
    for (const Keypoint& k : object.keypoints) coplanar = coplanar && k.position.z() == 0.0;
    EpisodeSampler sampler(object, camera, ProtocolConfig::simulation(), 3);
    for (int i = 0; i < 5; ++i) {
      const Pose oMc = sampler.episode(i).oMd;
      const std::optional<Pose> cMo =
          estimateObjectPose(camera, object, projectPoints(camera, oMc, object.points()).pixels);
      ASSERT_TRUE(cMo.has_value()) << "object " << seed << ", view " << i;
      EXPECT_TRUE((*cMo * oMc).isApprox(Pose::Identity(), 1e-6))
          << "object " << seed << " (" << object.size() << " keypoints), view " << i;
      ++views;
      if (object.size() == 4 && !coplanar) ++fourNonCoplanar;
    }
  }
  EXPECT_GT(views, 500);
  EXPECT_GE(fourNonCoplanar, 40);
}

}  // namespace
}  // namespace hyperservo
