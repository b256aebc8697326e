// sim_robot.cpp: the simulated UR5 behind the Robot interface: connected it
// runs, a twist moves the flange through the safety layer, disconnected it stops.
#include "robot/sim_robot.h"

#include <gtest/gtest.h>

#include <thread>

namespace hyperservo {
namespace {

TEST(SimRobot, RunsWhenConnectedAndMovesTheFlangeItIsTold) {
  SimRobotOptions options;
  options.arm = SimulatedUr5Options::inWorkcell(Workcell::standard(), ObjectModel::loadByNameOrPath("apriltag"));
  SimRobot robot(options);
  EXPECT_FALSE(robot.connected());
  robot.connect();
  ASSERT_TRUE(robot.connected());
  EXPECT_EQ(robot.state().robotMode, static_cast<int>(RobotMode::Running));
  const double z0 = robot.state().bMe.translation().z();
  Twist up = Twist::Zero();
  up(2) = 0.05;
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(robot.sendFlangeTwist(up).sent);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  robot.halt();
  EXPECT_GT(robot.state().bMe.translation().z() - z0, 0.005);
  robot.disconnect();
  EXPECT_FALSE(robot.connected());
}

}  // namespace
}  // namespace hyperservo
