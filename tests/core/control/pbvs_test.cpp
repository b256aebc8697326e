// pbvs.cpp: the PBVS law on a hand-computed case, in the desired frame, and
// the centroid variant that keeps the centroid on its image line.
#include "control/pbvs.h"

#include "control_fixture.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hyperservo {
namespace {

using test_support::Fixture;

TEST(Pbvs, HandComputedCase) {
  // dMc: 10 cm along x of the desired camera and 0.2 rad about its z.
  Pose dMc = Pose::Identity();
  dMc.linear() = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  dMc.translation() = Eigen::Vector3d(0.1, 0.0, 0.0);
  const Twist v = pbvsVelocity(dMc, 0.4);
  // v = -λ R^T t = -0.4 (0.1 cos 0.2, -0.1 sin 0.2, 0); w = -0.4 (0, 0, 0.2).
  EXPECT_NEAR(v(0), -0.4 * 0.1 * std::cos(0.2), 1e-15);
  EXPECT_NEAR(v(1), 0.4 * 0.1 * std::sin(0.2), 1e-15);
  EXPECT_NEAR(v(2), 0.0, 1e-15);
  EXPECT_NEAR(v(3), 0.0, 1e-15);
  EXPECT_NEAR(v(4), 0.0, 1e-15);
  EXPECT_NEAR(v(5), -0.08, 1e-15);
}

TEST(Pbvs, ControllerUsesTheDesiredFrame) {
  Fixture f;
  PbvsController pbvs(0.4);
  pbvs.setDesired(f.desired());
  const Twist v = pbvs.velocity(f.state());
  EXPECT_NEAR((v - pbvsVelocity(f.oMd.inverse() * f.oMc, 0.4)).norm(), 0.0, 1e-15);
  // At the desired pose the command is zero.
  ServoState atGoal = f.state();
  atGoal.oMc = f.oMd;
  EXPECT_NEAR(pbvs.velocity(atGoal).norm(), 0.0, 1e-15);
}

TEST(PbvsCentroid, KeepsTheCentroidOnItsImageLine) {
  Fixture f;
  PbvsCentroidController controller(f.object, 0.4);
  controller.setDesired(f.desired());
  // Without clipping the centroid moves in the camera frame as
  // d(c t_o)/dt = -λ (c t_o - d t_o): a straight line to its goal.
  Pose oMc = f.oMc;
  const Eigen::Vector3d dTo = f.oMd.inverse() * f.object.centroid();
  const Eigen::Vector3d start = oMc.inverse() * f.object.centroid();
  for (int i = 0; i < 50; ++i) {
    ServoState s = f.state();
    s.oMc = oMc;
    oMc = oMc * se3Exp(controller.velocity(s), 0.01);
    const Eigen::Vector3d cTo = oMc.inverse() * f.object.centroid();
    const Eigen::Vector3d along = (dTo - start).normalized();
    const Eigen::Vector3d offset = (cTo - start) - (cTo - start).dot(along) * along;
    EXPECT_LT(offset.norm(), 1e-4) << "step " << i;
  }
}

}  // namespace
}  // namespace hyperservo
