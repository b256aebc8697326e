// robot.cpp: the camera twist through the hand-eye, and the safety layer over the simulated robot.
#include "robot/robot.h"
#include "robot/sim_robot.h"
#include "robot/workcell.h"

#include <gtest/gtest.h>

#include <thread>

namespace hyperservo {
namespace {

TEST(TwistMapping, CameraTwistThroughHandEyeMatchesAHandComputedCase) {
  // Flange at the base origin turned 90 deg about z; camera 0.1 m along the flange's x.
  Pose bMe = Pose::Identity();
  bMe.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Pose eMc = Pose::Identity();
  eMc.translation() = Eigen::Vector3d(0.1, 0, 0);
  // Camera: 0.02 m/s along its x, 0.5 rad/s about its z.
  Twist v;
  v << 0.02, 0, 0, 0, 0, 0.5;
  const Twist flange = cameraTwistToFlange(bMe, eMc, v);
  // By hand: bRc = Rz(90): the camera's x is the base's y, so the camera moves
  // at (0, 0.02, 0) and turns at (0, 0, 0.5). The camera sits at bRe * (0.1, 0, 0)
  // = (0, 0.1, 0); the flange origin is at -(0, 0.1, 0) from it, so
  // v_e = (0, 0.02, 0) + (0, 0, 0.5) x (0, -0.1, 0) = (0.05, 0.02, 0).
  Twist expected;
  expected << 0.05, 0.02, 0, 0, 0, 0.5;
  EXPECT_TRUE(flange.isApprox(expected, 1e-12)) << flange.transpose();
}

SimRobotOptions looking(const Workcell& cell) {
  SimRobotOptions o;
  o.arm.eMc = cell.eMc;
  return o;
}

TEST(SafetyLayer, ScalesTheWholeTwistToThePerAxisLimit) {
  SimRobot robot(looking(Workcell::standard()));
  robot.connect();
  Twist v;
  v << 0.3, 0.15, 0, 0, 0, 0;  // x twice the limit
  // Repeated commands, so the acceleration limit has let the speed through.
  CommandOutcome out;
  for (int i = 0; i < 8; ++i) {
    out = robot.sendFlangeTwist(v);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(out.sent) << out.reason;
  EXPECT_NEAR(out.flangeTwist(0), 0.15, 1e-9);
  EXPECT_NEAR(out.flangeTwist(1), 0.075, 1e-9);  // direction kept
  robot.stop();
}

TEST(SafetyLayer, LimitsTheAccelerationBetweenCommands) {
  SimRobot robot(looking(Workcell::standard()));
  robot.connect();
  Twist v = Twist::Zero();
  v(0) = 0.15;
  const CommandOutcome out = robot.sendFlangeTwist(v);
  ASSERT_TRUE(out.sent) << out.reason;
  EXPECT_TRUE(out.scaled);
  EXPECT_LE(out.flangeTwist(0), robot.limits().maxLinearAcceleration * robot.limits().commandTimeout + 1e-9);
}

TEST(SafetyLayer, RefusesAPoseOutsideTheWorkspaceBox) {
  SimRobotOptions o = looking(Workcell::standard());
  o.limits.workspace = Eigen::AlignedBox3d(Eigen::Vector3d(-0.9, -0.9, 0.0), Eigen::Vector3d(0.9, 0.9, 0.2));
  SimRobot robot(o);
  robot.connect();
  ASSERT_GT(robot.state().bMe.translation().z(), 0.2);  // starts above the box top
  const CommandOutcome out = robot.sendFlangeTwist(Twist::Zero());
  EXPECT_FALSE(out.sent);
  EXPECT_NE(out.reason.find("workspace box"), std::string::npos) << out.reason;
}

TEST(SafetyLayer, ProtectiveStopBlocksMotion) {
  SimRobot robot(looking(Workcell::standard()));
  robot.connect();
  robot.arm().protectiveStop("test");
  Twist v = Twist::Zero();
  v(2) = 0.05;
  const Pose before = robot.state().bMe;
  const CommandOutcome out = robot.sendCameraTwist(v);
  EXPECT_FALSE(out.sent);
  EXPECT_NE(out.reason.find("PROTECTIVE_STOP"), std::string::npos) << out.reason;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(robot.state().bMe.isApprox(before, 1e-12));
}

TEST(SafetyLayer, StopLatchesUntilResume) {
  SimRobot robot(looking(Workcell::standard()));
  robot.connect();
  robot.stop();
  EXPECT_FALSE(robot.sendCameraTwist(Twist::Zero()).sent);
  robot.resume();
  EXPECT_TRUE(robot.sendCameraTwist(Twist::Zero()).sent);
}

TEST(SafetyLayer, SilenceStopsTheRobot) {
  SimRobot robot(looking(Workcell::standard()));
  robot.connect();
  Twist v = Twist::Zero();
  v(0) = 0.05;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(robot.sendCameraTwist(v).sent);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const double moving = robot.state().tcpSpeed.head<3>().norm();
  EXPECT_GT(moving, 0.01);
  // No command: after 0.3 s of silence the arm is stopping (the command ran
  // out at 0.2 s; the ramp down at 0.5 m/s^2 takes 0.1 s more), then still.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_LT(robot.state().tcpSpeed.head<3>().norm(), 0.25 * moving);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_LT(robot.state().tcpSpeed.norm(), 1e-9);
  const Pose still = robot.state().bMe;
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_TRUE(robot.state().bMe.isApprox(still, 1e-12));
}

}  // namespace
}  // namespace hyperservo
