// The UR driver against the emulator over loopback TCP: the real wire formats.
#include "robot/ur_driver.h"
#include "loopback_emulator.h"
#include "robot/rtde_protocol.h"
#include "robot/tcp_socket.h"
#include "robot/ur_emulator.h"

#include <gtest/gtest.h>

#include <thread>

namespace hyperservo {
namespace {

using namespace std::chrono_literals;

UrEmulatorOptions loopback() { return test_support::loopbackEmulator(); }

UrDriverOptions driverFor(const UrEmulator& emulator) {
  UrDriverOptions o;
  o.rtdePort = emulator.rtdePort();
  o.scriptPort = emulator.scriptPort();
  o.reconnectInterval = 0.1;
  return o;
}

TEST(UrDriver, HandshakesAndStreamsState) {
  UrEmulator emulator(loopback());
  UrDriverOptions o = driverFor(emulator);
  o.extraOutputs = {"output_int_register_0"};
  UrDriver robot(o);
  robot.connect();
  EXPECT_TRUE(robot.connected());
  EXPECT_EQ(robot.controllerVersion().major, 5u);
  const RobotState first = robot.state();
  std::this_thread::sleep_for(200ms);
  const RobotState later = robot.state();
  EXPECT_GT(later.timestamp, first.timestamp + 0.1);
  EXPECT_EQ(later.robotMode, static_cast<int>(RobotMode::Running));
  EXPECT_EQ(later.safetyMode, static_cast<int>(SafetyMode::Normal));
  EXPECT_TRUE(later.bMe.isApprox(emulator.arm().state().bMe, 1e-6));
  EXPECT_TRUE(robot.output("output_int_register_0").has_value());
  const UrEmulatorStats stats = emulator.stats();
  EXPECT_EQ(stats.requests, stats.replies);  // one reply per request
  EXPECT_EQ(stats.requests, 4);              // version, controller version, outputs, start
  EXPECT_GT(stats.dataPackagesSent, 10);
}

TEST(UrDriver, UnknownVariableIsAClearError) {
  UrEmulator emulator(loopback());
  UrDriverOptions o = driverFor(emulator);
  o.extraOutputs = {"actual_tcp_pose"};
  UrDriver robot(o);
  try {
    robot.connect();
    FAIL() << "connected with an unknown variable";
  } catch (const RobotError& e) {
    EXPECT_NE(std::string(e.what()).find("\"actual_tcp_pose\" is NOT_FOUND"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(robot.connected());
}

TEST(UrDriver, RegisterInUseIsAClearError) {
  UrEmulatorOptions e = loopback();
  e.inputsInUse = {"input_int_register_24"};
  UrEmulator emulator(e);
  UrDriverOptions o = driverFor(emulator);
  o.inputs = {"input_double_register_24", "input_int_register_24"};
  UrDriver robot(o);
  try {
    robot.connect();
    FAIL() << "connected with a register in use";
  } catch (const RobotError& error) {
    EXPECT_NE(std::string(error.what()).find("\"input_int_register_24\" is IN_USE"), std::string::npos) << error.what();
  }
}

TEST(UrDriver, InputRegistersReachTheController) {
  UrEmulator emulator(loopback());
  UrDriverOptions o = driverFor(emulator);
  o.inputs = {"input_double_register_24"};
  o.extraOutputs = {"input_double_register_24"};  // the controller echoes inputs as outputs
  UrDriver robot(o);
  robot.connect();
  robot.writeInputs({0.625});
  for (int i = 0; i < 100 && robot.output("input_double_register_24").value_or(0) != 0.625; ++i)
    std::this_thread::sleep_for(5ms);
  EXPECT_EQ(robot.output("input_double_register_24").value_or(0), 0.625);
  // A second client cannot take the same register.
  UrDriver other(o);
  EXPECT_THROW(other.connect(), RobotError);
}

TEST(UrDriver, SpeedlMovesTheEmulatedTcpAsCommanded) {
  UrEmulator emulator(loopback());
  UrDriver robot(driverFor(emulator));
  robot.connect();
  const Eigen::Vector3d start = robot.state().bMe.translation();
  Twist v = Twist::Zero();
  v(0) = 0.05;  // 5 cm/s along base x
  const auto begin = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - begin < 1s) {
    ASSERT_TRUE(robot.sendFlangeTwist(v).sent);
    std::this_thread::sleep_for(50ms);
  }
  std::this_thread::sleep_for(400ms);  // let it stop
  const Eigen::Vector3d moved = robot.state().bMe.translation() - start;
  // 1 s at 5 cm/s, less the acceleration ramp (0.1 s at 0.5 m/s^2): ~4.75 cm, then the
  // 0.2 s command timeout ramps down: about +1 cm.
  EXPECT_NEAR(moved.x(), 0.055, 0.012) << moved.transpose();
  EXPECT_NEAR(moved.y(), 0.0, 1e-3);
  EXPECT_NEAR(moved.z(), 0.0, 1e-3);
  EXPECT_TRUE(robot.state().bMe.linear().isApprox(emulator.arm().state().bMe.linear(), 1e-6));
}

TEST(UrDriver, SilenceStopsTheEmulatedRobot) {
  UrEmulator emulator(loopback());
  UrDriver robot(driverFor(emulator));
  robot.connect();
  Twist v = Twist::Zero();
  v(1) = 0.05;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(robot.sendFlangeTwist(v).sent);
    std::this_thread::sleep_for(50ms);
  }
  const double moving = emulator.arm().state().tcpSpeed.head<3>().norm();
  EXPECT_GT(moving, 0.02);
  // 0.3 s of silence: stopping (speedl's t ran out at 0.2 s), then still.
  std::this_thread::sleep_for(300ms);
  EXPECT_LT(emulator.arm().state().tcpSpeed.head<3>().norm(), 0.25 * moving);
  std::this_thread::sleep_for(200ms);
  EXPECT_LT(emulator.arm().state().tcpSpeed.norm(), 1e-9);
}

TEST(UrDriver, DroppedConnectionStopsAndReinitialises) {
  UrEmulator emulator(loopback());
  UrDriver robot(driverFor(emulator));
  robot.connect();
  Twist v = Twist::Zero();
  v(0) = 0.03;
  ASSERT_TRUE(robot.sendFlangeTwist(v).sent);
  emulator.dropConnections();
  for (int i = 0; i < 100 && robot.connected(); ++i) std::this_thread::sleep_for(5ms);
  const CommandOutcome refused = robot.sendFlangeTwist(v);
  EXPECT_FALSE(refused.sent);
  EXPECT_NE(refused.reason.find("not connected: connection lost"), std::string::npos) << refused.reason;
  std::this_thread::sleep_for(300ms);
  EXPECT_LT(emulator.arm().state().tcpSpeed.norm(), 1e-9);
  // The driver redoes the handshake and recipes by itself.
  for (int i = 0; i < 200 && !robot.connected(); ++i) std::this_thread::sleep_for(10ms);
  EXPECT_TRUE(robot.connected());
  EXPECT_GE(robot.reconnections(), 1);
  EXPECT_TRUE(robot.sendFlangeTwist(Twist::Zero()).sent);
}

TEST(UrDriver, ProtectiveStopBlocksFurtherMotion) {
  UrEmulatorOptions e = loopback();
  e.protectiveStopAfterSeconds = 0.3;
  UrEmulator emulator(e);
  UrDriver robot(driverFor(emulator));
  robot.connect();
  std::this_thread::sleep_for(400ms);
  Twist v = Twist::Zero();
  v(0) = 0.05;
  const Pose before = emulator.arm().state().bMe;
  const CommandOutcome out = robot.sendFlangeTwist(v);
  EXPECT_FALSE(out.sent);
  EXPECT_NE(out.reason.find("PROTECTIVE_STOP"), std::string::npos) << out.reason;
  std::this_thread::sleep_for(200ms);
  EXPECT_TRUE(emulator.arm().state().bMe.isApprox(before, 1e-12));
}

TEST(UrDriver, StaleDataIsRefused) {
  UrEmulatorOptions e = loopback();
  e.staleAfterSeconds = 0.2;
  UrEmulator emulator(e);
  UrDriver robot(driverFor(emulator));
  robot.connect();
  std::this_thread::sleep_for(400ms);
  const CommandOutcome out = robot.sendFlangeTwist(Twist::Zero());
  EXPECT_FALSE(out.sent);
  EXPECT_NE(out.reason.find("stale"), std::string::npos) << out.reason;
}

TEST(UrDriver, NothingListeningIsAClearError) {
  int port = 0;
  {
    TcpListener probe("127.0.0.1", 0);
    port = probe.port();
  }
  UrDriverOptions o;
  o.rtdePort = port;
  o.connectTimeout = 0.5;
  UrDriver robot(o);
  try {
    robot.connect();
    FAIL();
  } catch (const RobotError& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(port)), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hyperservo
