#pragma once
// The UR Dashboard server (TCP port 29999, one text line per command and per
// reply): power, brakes, protective-stop recovery, safety popups and modes,
// which a real arm needs before RTDE and URScript can move it.
//
//   DashboardClient dashboard("10.0.0.2");          // or SimulatedDashboard(arm)
//   dashboard.connect();
//   DashboardReply r = dashboard.brakeRelease();    // r.accepted, r.text as the robot said it
//   std::string mode = dashboard.robotMode();       // "RUNNING", "IDLE", "POWER_OFF", ...
//
// answerDashboardCommand is the controller's side, for the emulator and the
// in-process simulated arm.

#include "robot/tcp_socket.h"

#include <memory>
#include <string>

namespace hyperservo {

class SimulatedUr5;

struct DashboardReply {
  bool accepted = false;
  std::string text;  // the controller's reply line
};

class RobotDashboard {
 public:
  virtual ~RobotDashboard() = default;
  virtual void connect() = 0;  // throws RobotError
  virtual bool connected() const = 0;
  // One command line, one reply line. Throws RobotError when the connection fails.
  virtual std::string send(const std::string& command) = 0;

  DashboardReply powerOn();
  DashboardReply powerOff();
  DashboardReply brakeRelease();
  DashboardReply unlockProtectiveStop();
  DashboardReply closeSafetyPopup();
  // One of the five commands above by its Dashboard name ("power on", "brake
  // release", ...); throws RobotError naming any other.
  DashboardReply command(const std::string& name);
  std::string robotMode();     // e.g. "RUNNING"
  std::string safetyStatus();  // e.g. "PROTECTIVE_STOP"

 private:
  DashboardReply expect(const std::string& command, const std::string& acceptedPrefix);
  std::string value(const std::string& command, const std::string& prefix);
};

class DashboardClient : public RobotDashboard {
 public:
  explicit DashboardClient(std::string host, int port = 29999, double timeoutSeconds = 2.0);
  void connect() override;
  bool connected() const override { return socket_.valid(); }
  std::string send(const std::string& command) override;
  void disconnect();

 private:
  std::string readLine();

  std::string host_;
  int port_;
  double timeout_;
  TcpSocket socket_;
  std::string pending_;
};

// The Dashboard of an arm simulated in this process (the Robot page's "sim").
class SimulatedDashboard : public RobotDashboard {
 public:
  explicit SimulatedDashboard(SimulatedUr5& arm, double unlockDelaySeconds = 5.0)
      : arm_(arm), unlockDelay_(unlockDelaySeconds) {}
  void connect() override {}
  bool connected() const override { return true; }
  std::string send(const std::string& command) override;

 private:
  SimulatedUr5& arm_;
  double unlockDelay_;
};

// The reply of a UR controller to one Dashboard command line, acting on `arm`.
// A protective stop can be unlocked only unlockDelaySeconds after it happened, as on the real controller.
std::string answerDashboardCommand(SimulatedUr5& arm, const std::string& line, double unlockDelaySeconds = 5.0);
extern const char kDashboardGreeting[];

}  // namespace hyperservo
