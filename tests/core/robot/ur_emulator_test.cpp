// ur_emulator.cpp, spoken to on the wire with no driver between: the RTDE
// handshake and recipes (NOT_FOUND, IN_USE), URScript lines that move the arm,
// and Dashboard lines that power it off.
#include "robot/ur_emulator.h"
#include "loopback_emulator.h"

#include <gtest/gtest.h>

#include <thread>

#include "robot/rtde_protocol.h"
#include "robot/tcp_socket.h"

namespace hyperservo {
namespace {

UrEmulatorOptions loopback() { return test_support::loopbackEmulator(); }

// A bare RTDE client: one request, its one reply.
class RawRtdeClient {
 public:
  explicit RawRtdeClient(int port) : socket_(TcpSocket::connectTo("127.0.0.1", port, 2.0)) {}
  rtde::Reader request(std::uint8_t type, const rtde::Writer& body) {
    socket_.sendAll(rtde::encodePacket(type, body.bytes()));
    std::uint8_t buffer[4096];
    for (int attempt = 0; attempt < 40; ++attempt) {
      while (auto packet = reader_.next())
        if (packet->type == type) return rtde::Reader(packet->payload, "reply");
      reader_.feed(buffer, socket_.receiveSome(buffer, sizeof buffer, 0.05));
    }
    throw std::runtime_error("no reply to " + rtde::packetTypeName(type));
  }

 private:
  TcpSocket socket_;
  rtde::PacketReader reader_;
};

std::string receiveLine(TcpSocket& socket) {
  std::string text;
  std::uint8_t buffer[256];
  for (int attempt = 0; attempt < 40 && text.find('\n') == std::string::npos; ++attempt) {
    const std::size_t received = socket.receiveSome(buffer, sizeof buffer, 0.05);
    text.append(reinterpret_cast<const char*>(buffer), received);
  }
  return text.substr(0, text.find('\n'));
}

TEST(UrEmulator, AcceptsProtocolTwoAndNamesTheOutputsItLacks) {
  UrEmulator emulator(loopback());
  RawRtdeClient client(emulator.rtdePort());
  rtde::Writer version;
  EXPECT_EQ(client.request(rtde::kRequestProtocolVersion, version.u16(2)).u8(), 1);
  rtde::Writer outputs;
  rtde::Reader reply = client.request(rtde::kSetupOutputs, outputs.f64(125.0).text("timestamp,actual_nothing"));
  EXPECT_EQ(reply.u8(), 0);  // recipe refused
  EXPECT_EQ(reply.rest(), "DOUBLE,NOT_FOUND");
  rtde::Writer good;
  rtde::Reader accepted = client.request(rtde::kSetupOutputs, good.f64(125.0).text("timestamp,actual_q"));
  EXPECT_GT(accepted.u8(), 0);
  EXPECT_EQ(accepted.rest(), "DOUBLE,VECTOR6D");
}

TEST(UrEmulator, AnInputRegisterHeldElsewhereIsInUse) {
  UrEmulatorOptions options = loopback();
  options.inputsInUse = {"input_double_register_0"};
  UrEmulator emulator(options);
  RawRtdeClient client(emulator.rtdePort());
  rtde::Writer version;
  ASSERT_EQ(client.request(rtde::kRequestProtocolVersion, version.u16(2)).u8(), 1);
  rtde::Writer inputs;
  rtde::Reader reply =
      client.request(rtde::kSetupInputs, inputs.text("input_double_register_0,input_double_register_1"));
  EXPECT_EQ(reply.u8(), 0);
  EXPECT_EQ(reply.rest(), "IN_USE,DOUBLE");
}

TEST(UrEmulator, AScriptSpeedlLineMovesTheArm) {
  UrEmulator emulator(loopback());
  const Pose start = emulator.arm().state().bMe;
  TcpSocket script = TcpSocket::connectTo("127.0.0.1", emulator.scriptPort(), 2.0);
  script.sendAll(std::string("speedl([0, 0.05, 0, 0, 0, 0], 1.0, 0.2)\n"));
  for (int wait = 0; wait < 100 && emulator.stats().scriptCommands == 0; ++wait)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // the 0.2 s command runs out
  EXPECT_EQ(emulator.stats().scriptCommands, 1);
  const Eigen::Vector3d moved = emulator.arm().state().bMe.translation() - start.translation();
  EXPECT_NEAR(moved.y(), 0.01, 2e-3);  // 5 cm/s for 0.2 s, less the ramps
  EXPECT_NEAR(moved.x(), 0.0, 5e-4);
}

TEST(UrEmulator, DashboardLinesDriveThePower) {
  UrEmulator emulator(loopback());
  TcpSocket dashboard = TcpSocket::connectTo("127.0.0.1", emulator.dashboardPort(), 2.0);
  EXPECT_NE(receiveLine(dashboard).find("Dashboard"), std::string::npos);  // the greeting
  dashboard.sendAll(std::string("power off\n"));
  EXPECT_EQ(receiveLine(dashboard), "Powering off");
  EXPECT_EQ(emulator.arm().robotMode(), static_cast<int>(RobotMode::PowerOff));
  dashboard.sendAll(std::string("robotmode\n"));
  EXPECT_EQ(receiveLine(dashboard), "Robotmode: POWER_OFF");
  EXPECT_EQ(emulator.stats().dashboardCommands, 2);
}

}  // namespace
}  // namespace hyperservo
