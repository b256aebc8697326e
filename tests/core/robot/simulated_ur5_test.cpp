// simulated_ur5.cpp: speedl moves the flange by its twist for its duration and
// then stops, motion waits for power and brakes, and the camera hitting the
// table is a protective stop.
#include "robot/simulated_ur5.h"

#include <gtest/gtest.h>

#include "robot/workcell.h"

namespace hyperservo {
namespace {

void runFor(SimulatedUr5& arm, double seconds) {
  for (int i = 0; i < static_cast<int>(seconds / 0.002); ++i) arm.step(0.002);
}

TEST(SimulatedUr5, SpeedlMovesTheFlangeByItsTwistOverItsDurationThenStops) {
  SimulatedUr5 arm;
  const Pose start = arm.state().bMe;
  Twist forward = Twist::Zero();
  forward(0) = 0.05;  // 5 cm/s along base x
  arm.speedl(forward, 10.0, 10.0, 0.2);
  runFor(arm, 0.4);
  const Eigen::Vector3d moved = arm.state().bMe.translation() - start.translation();
  // 1 cm, less the 2.5 ms ramps at each end (about 0.1 mm).
  EXPECT_NEAR(moved.x(), 0.01, 3e-4);
  EXPECT_NEAR(moved.y(), 0.0, 1e-4);
  EXPECT_NEAR(moved.z(), 0.0, 1e-4);
  EXPECT_LT(rotationAngle(start.inverse() * arm.state().bMe), 1e-3);
  EXPECT_LT(arm.state().tcpSpeed.norm(), 1e-6);
}

TEST(SimulatedUr5, MotionWaitsForPowerAndBrakes) {
  SimulatedUr5 arm;
  const Pose start = arm.state().bMe;
  Twist forward = Twist::Zero();
  forward(1) = 0.05;
  arm.powerOff();
  EXPECT_EQ(arm.robotMode(), static_cast<int>(RobotMode::PowerOff));
  arm.speedl(forward, 10.0, 10.0, 0.2);
  runFor(arm, 0.1);
  EXPECT_TRUE(arm.state().bMe.isApprox(start, 1e-12));
  arm.powerOn();
  EXPECT_EQ(arm.robotMode(), static_cast<int>(RobotMode::Idle));
  arm.speedl(forward, 10.0, 10.0, 0.2);
  runFor(arm, 0.1);
  EXPECT_TRUE(arm.state().bMe.isApprox(start, 1e-12));
  arm.releaseBrakes();
  EXPECT_EQ(arm.robotMode(), static_cast<int>(RobotMode::Running));
  arm.speedl(forward, 10.0, 10.0, 0.2);
  runFor(arm, 0.1);
  EXPECT_GT(arm.state().bMe.translation().y() - start.translation().y(), 0.003);
}

TEST(SimulatedUr5, SetJointsPutsTheFlangeWhereTheKinematicsSay) {
  SimulatedUr5 arm;
  Joints joints = Ur5Kinematics::lookingDown();
  joints(0) += 0.3;
  joints(4) -= 0.2;
  arm.setJoints(joints);
  EXPECT_TRUE(arm.state().q.isApprox(joints, 1e-12));
  EXPECT_TRUE(arm.state().bMe.isApprox(Ur5Kinematics().forward(joints), 1e-9));
}

TEST(SimulatedUr5, CameraHittingTheTableIsAProtectiveStop) {
  const Workcell cell = Workcell::standard();
  SimulatedUr5 arm(SimulatedUr5Options::inWorkcell(cell, ObjectModel::loadByNameOrPath("apriltag")));
  ASSERT_TRUE(
      arm.moveFlangeTo(cell.flangeFor(lookAt(Eigen::Vector3d(0.02, 0.01, 0.05), Eigen::Vector3d::Zero(), 0.0))));
  Twist down = Twist::Zero();
  down(2) = -0.1;  // base z: toward the table
  arm.speedl(down, 1.0, 1.0, 1.0);
  for (int i = 0; i < 500 && arm.state().safetyMode == static_cast<int>(SafetyMode::Normal); ++i) arm.step(0.002);
  EXPECT_EQ(arm.state().safetyMode, static_cast<int>(SafetyMode::ProtectiveStop));
  EXPECT_NE(arm.lastSafetyEvent().find("table"), std::string::npos) << arm.lastSafetyEvent();
}

}  // namespace
}  // namespace hyperservo
