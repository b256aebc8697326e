// ur_dashboard.cpp: the Dashboard client against the emulator's Dashboard
// server over loopback TCP, with the arm's modes read back through RTDE.
#include "robot/ur_dashboard.h"
#include "loopback_emulator.h"
#include "robot/tcp_socket.h"
#include "robot/ur_driver.h"
#include "robot/ur_emulator.h"

#include <gtest/gtest.h>

#include <thread>

namespace hyperservo {
namespace {

using namespace std::chrono_literals;

UrEmulatorOptions loopback() {
  UrEmulatorOptions options = test_support::loopbackEmulator();
  options.protectiveStopUnlockDelaySeconds = 0.3;
  return options;
}

UrDriverOptions driverFor(const UrEmulator& emulator) {
  UrDriverOptions o;
  o.rtdePort = emulator.rtdePort();
  o.scriptPort = emulator.scriptPort();
  return o;
}

// The RTDE state catches up with a mode change within a few data packages.
int robotModeAfterAWhile(const UrDriver& robot) {
  std::this_thread::sleep_for(100ms);
  return robot.state().robotMode;
}

TEST(UrDashboard, PowerAndBrakesGateMotionAsOnTheController) {
  UrEmulator emulator(loopback());
  DashboardClient dashboard("127.0.0.1", emulator.dashboardPort());
  dashboard.connect();
  UrDriver robot(driverFor(emulator));
  robot.connect();
  Twist v = Twist::Zero();
  v(0) = 0.02;

  EXPECT_EQ(dashboard.robotMode(), "RUNNING");
  const DashboardReply off = dashboard.powerOff();
  EXPECT_TRUE(off.accepted) << off.text;
  EXPECT_EQ(dashboard.robotMode(), "POWER_OFF");
  EXPECT_EQ(robotModeAfterAWhile(robot), static_cast<int>(RobotMode::PowerOff));
  const CommandOutcome refused = robot.sendFlangeTwist(v);
  EXPECT_FALSE(refused.sent);
  EXPECT_NE(refused.reason.find("POWER_OFF"), std::string::npos) << refused.reason;

  EXPECT_TRUE(dashboard.powerOn().accepted);
  EXPECT_EQ(dashboard.robotMode(), "IDLE");  // powered, brakes engaged
  EXPECT_FALSE(robot.sendFlangeTwist(v).sent);
  const DashboardReply release = dashboard.brakeRelease();
  EXPECT_TRUE(release.accepted) << release.text;
  EXPECT_EQ(dashboard.robotMode(), "RUNNING");
  EXPECT_EQ(robotModeAfterAWhile(robot), static_cast<int>(RobotMode::Running));
  EXPECT_TRUE(robot.sendFlangeTwist(v).sent);
  robot.halt();
}

TEST(UrDashboard, ProtectiveStopIsUnlockedOnlyAfterTheControllersDelay) {
  UrEmulator emulator(loopback());
  DashboardClient dashboard("127.0.0.1", emulator.dashboardPort());
  dashboard.connect();
  EXPECT_EQ(dashboard.safetyStatus(), "NORMAL");
  const DashboardReply nothingToUnlock = dashboard.unlockProtectiveStop();
  EXPECT_FALSE(nothingToUnlock.accepted) << nothingToUnlock.text;

  emulator.arm().protectiveStop("test");
  EXPECT_EQ(dashboard.safetyStatus(), "PROTECTIVE_STOP");
  EXPECT_TRUE(emulator.arm().safetyPopupOpen());
  const DashboardReply early = dashboard.unlockProtectiveStop();
  EXPECT_FALSE(early.accepted);
  EXPECT_NE(early.text.find("Cannot unlock"), std::string::npos) << early.text;
  EXPECT_EQ(dashboard.safetyStatus(), "PROTECTIVE_STOP");

  EXPECT_TRUE(dashboard.closeSafetyPopup().accepted);
  EXPECT_FALSE(emulator.arm().safetyPopupOpen());
  std::this_thread::sleep_for(400ms);
  const DashboardReply unlocked = dashboard.unlockProtectiveStop();
  EXPECT_TRUE(unlocked.accepted) << unlocked.text;
  EXPECT_EQ(dashboard.safetyStatus(), "NORMAL");
}

TEST(UrDashboard, EmergencyStopCannotBeReleasedRemotely) {
  UrEmulator emulator(loopback());
  DashboardClient dashboard("127.0.0.1", emulator.dashboardPort());
  emulator.arm().emergencyStop();
  std::this_thread::sleep_for(400ms);
  EXPECT_FALSE(dashboard.unlockProtectiveStop().accepted);
  EXPECT_FALSE(dashboard.brakeRelease().accepted);
  EXPECT_EQ(dashboard.safetyStatus(), "ROBOT_EMERGENCY_STOP");
}

TEST(UrDashboard, UnknownCommandsAndSilenceAreClearErrors) {
  UrEmulator emulator(loopback());
  DashboardClient dashboard("127.0.0.1", emulator.dashboardPort());
  EXPECT_EQ(dashboard.send("fly"), "could not understand: 'fly'");
  // A port that is not a Dashboard server (RTDE waits for a request first).
  DashboardClient wrong("127.0.0.1", emulator.rtdePort(), 0.3);
  try {
    wrong.connect();
    FAIL() << "connected to the RTDE port as a Dashboard";
  } catch (const RobotError& e) {
    EXPECT_NE(std::string(e.what()).find("no reply within"), std::string::npos) << e.what();
  }
  int closedPort = 0;
  {
    TcpListener probe("127.0.0.1", 0);
    closedPort = probe.port();
  }
  DashboardClient nobody("127.0.0.1", closedPort, 0.3);
  EXPECT_THROW(nobody.connect(), RobotError);
}

TEST(UrDashboard, SimulatedDashboardDrivesTheInProcessArm) {
  SimulatedUr5 arm;
  SimulatedDashboard dashboard(arm, 0.0);
  EXPECT_TRUE(dashboard.powerOff().accepted);
  EXPECT_EQ(arm.robotMode(), static_cast<int>(RobotMode::PowerOff));
  EXPECT_TRUE(dashboard.brakeRelease().accepted);  // powers on first
  EXPECT_EQ(arm.robotMode(), static_cast<int>(RobotMode::Running));
  // The same commands by their Dashboard names, as the Robot page's buttons send them.
  EXPECT_TRUE(dashboard.command("power off").accepted);
  EXPECT_EQ(arm.robotMode(), static_cast<int>(RobotMode::PowerOff));
  EXPECT_THROW(dashboard.command("fly"), RobotError);
}

}  // namespace
}  // namespace hyperservo
