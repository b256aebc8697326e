// ur5_kinematics.cpp: the DH table, the Jacobian, inverse kinematics, joint frames.
#include "robot/ur5_kinematics.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

TEST(Ur5Kinematics, ZeroConfigurationMatchesTheDhTable) {
  // At q = 0 the UR5 lies stretched along -x: x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
  const Pose T = Ur5Kinematics().forward(Joints::Zero());
  EXPECT_NEAR(T.translation().x(), -0.425 - 0.39225, 1e-9);
  EXPECT_NEAR(T.translation().y(), -(0.10915 + 0.0823), 1e-9);
  EXPECT_NEAR(T.translation().z(), 0.089159 - 0.09465, 1e-9);
}

TEST(Ur5Kinematics, JacobianMatchesFiniteDifferences) {
  const Ur5Kinematics ur5;
  Joints q;
  q << 0.3, -1.2, 1.4, -1.7, -1.5, 0.4;
  const Matrix6d J = ur5.jacobian(q);
  const Pose T0 = ur5.forward(q);
  const double h = 1e-7;
  for (int i = 0; i < 6; ++i) {
    Joints q1 = q;
    q1(i) += h;
    const Pose T1 = ur5.forward(q1);
    const Eigen::Vector3d v = (T1.translation() - T0.translation()) / h;
    const Eigen::Vector3d w = T0.linear() * rotationToThetaU(T0.linear().transpose() * T1.linear()) / h;
    EXPECT_LT((v - J.block<3, 1>(0, i)).norm(), 1e-5) << "joint " << i;
    EXPECT_LT((w - J.block<3, 1>(3, i)).norm(), 1e-5) << "joint " << i;
  }
}

TEST(Ur5Kinematics, InverseReachesAForwardPose) {
  const Ur5Kinematics ur5;
  Joints q;
  q << 0.2, -1.4, 1.3, -1.5, -1.6, 0.1;
  const Pose target = ur5.forward(q);
  const auto solved = ur5.inverse(target, Ur5Kinematics::lookingDown());
  ASSERT_TRUE(solved.has_value());
  EXPECT_TRUE(ur5.forward(*solved).isApprox(target, 1e-6));
}

TEST(Ur5Kinematics, JointFramesEndAtTheFlangeWithLinksOfTheDhLengths) {
  const Ur5Kinematics ur5;
  const Joints q = Ur5Kinematics::lookingDown();
  const std::array<Pose, 7> frames = ur5.jointFrames(q);
  EXPECT_TRUE(frames[0].isApprox(Pose::Identity()));
  EXPECT_TRUE(frames[6].isApprox(ur5.forward(q), 1e-12));
  // Shoulder to elbow and elbow to wrist are the UR5's upper arm and forearm.
  EXPECT_NEAR((frames[2].translation() - frames[1].translation()).norm(), 0.425, 1e-9);
  EXPECT_NEAR((frames[3].translation() - frames[2].translation()).norm(), 0.39225, 1e-9);
}

}  // namespace
}  // namespace hyperservo
