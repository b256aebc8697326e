// pbvs_pnp.cpp: PBVS on the PnP pose: equal to PBVS on exact keypoints, every
// P3P solution for three keypoints, still when keypoints are missing.
#include "control/pbvs_pnp.h"

#include "control/pbvs.h"

#include "control_fixture.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hyperservo {
namespace {

using test_support::Fixture;

TEST(PbvsPnp, EqualsPbvsOnExactKeypoints) {
  Fixture f;
  PbvsPnpController pnp(f.camera, f.object, 0.4);
  PbvsController truth(0.4);
  pnp.setDesired(f.desired());
  truth.setDesired(f.desired());
  EXPECT_NEAR((pnp.velocity(f.state()) - truth.velocity(f.state())).norm(), 0.0, 1e-8);
  const auto cMo = estimateObjectPose(f.camera, f.object, f.state().s);
  ASSERT_TRUE(cMo);
  EXPECT_NEAR((cMo->matrix() - f.oMc.inverse().matrix()).norm(), 0.0, 1e-8);
}

TEST(PbvsPnp, ThreeKeypointsGiveEveryP3PSolutionAndTheTrueOneAmongThem) {
  Fixture f;
  ObjectModel three = f.object;
  three.keypoints.pop_back();
  const Eigen::VectorXd pixels = f.state().s.head(6);
  const std::vector<Pose> poses = estimateObjectPoses(f.camera, three, pixels);
  ASSERT_FALSE(poses.empty());
  EXPECT_LE(poses.size(), 4u);
  double nearest = std::numeric_limits<double>::infinity();
  for (const Pose& cMo : poses) nearest = std::min(nearest, (cMo.matrix() - f.oMc.inverse().matrix()).norm());
  EXPECT_LT(nearest, 5e-3);  // OpenCV's P3P, unrefined: about a millimetre
  // Four keypoints: the one PnP pose; a missing pixel: none.
  EXPECT_EQ(estimateObjectPoses(f.camera, f.object, f.state().s).size(), 1u);
  Eigen::VectorXd missing = pixels;
  missing(1) = std::nan("");
  EXPECT_TRUE(estimateObjectPoses(f.camera, three, missing).empty());
}

TEST(PbvsPnp, HoldsStillWhenKeypointsAreMissing) {
  Fixture f;
  PbvsPnpController pnp(f.camera, f.object, 0.4);
  pnp.setDesired(f.desired());
  ServoState s = f.state();
  s.s(0) = std::nan("");
  EXPECT_EQ(pnp.velocity(s), Twist::Zero());
}

}  // namespace
}  // namespace hyperservo
