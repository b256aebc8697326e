#pragma once
// The UR driver: state over RTDE (port 30004, protocol v2), motion as
// URScript speedl/stopl lines on port 30002. speedl's own time argument is
// the command timeout, so the controller stops the arm by itself when
// commands stop coming, even if this process hangs or dies. We chose direct
// URScript over an uploaded program reading RTDE input registers (ur_rtde's
// way) because at the paper's 10 Hz a new speedl per step is cheap, needs no
// program on the robot, and keeps the robot-side timeout; at 500 Hz the
// register program would be the better design.
//
//   UrDriverOptions o; o.host = "10.0.0.2";
//   UrDriver robot(o);
//   robot.connect();                       // handshake, recipes, start
//   robot.sendCameraTwist(v);              // through the safety layer
//
// After a dropped connection the reader re-initialises RTDE (handshake and
// recipes again) every `reconnectInterval` seconds; commands are refused
// until it has.

#include "robot/robot.h"

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace hyperservo {

class TcpSocket;

struct UrDriverOptions {
  std::string host = "127.0.0.1";
  int rtdePort = 30004, scriptPort = 30002;
  double frequency = 125.0;               // RTDE output rate asked for
  std::vector<std::string> extraOutputs;  // e.g. output_int_register_0
  std::vector<std::string> inputs;        // input registers this client writes
  double connectTimeout = 2.0;
  double dataTimeout = 1.0;  // no data package this long: the connection is dead
  double reconnectInterval = 0.5;
  bool reconnect = true;
  SafetyLimits limits;
  Pose eMc = Pose::Identity();
};

// Host and RTDE port from "ur://HOST" or "ur://HOST:PORT" into `options`;
// InputError naming the address otherwise.
void parseUrAddress(const std::string& address, UrDriverOptions& options);

class UrDriver : public Robot {
 public:
  explicit UrDriver(const UrDriverOptions& options);
  ~UrDriver() override;

  std::string name() const override { return "ur://" + options_.host; }
  void connect() override;
  void disconnect() override;
  bool connected() const override { return connected_.load(); }
  RobotState state() const override;
  double stateAgeSeconds() const override;
  std::string connectionError() const override;

  struct ControllerVersion {
    std::uint32_t major = 0, minor = 0, bugfix = 0, build = 0;
  };
  ControllerVersion controllerVersion() const;
  // Output registers in the recipe (extraOutputs), by name, latest values.
  std::optional<double> output(const std::string& name) const;
  // Writes the input recipe's values (in the order of options.inputs).
  void writeInputs(const std::vector<double>& values);
  int reconnections() const { return reconnections_.load(); }

 protected:
  void commandFlangeTwist(const Twist& flangeTwist, double linearAcceleration, double angularAcceleration,
                          double duration) override;
  void commandStop(double deceleration) noexcept override;

 private:
  struct Session;
  std::unique_ptr<Session> handshake();  // throws RobotError
  void openConnections();                // RTDE session and script socket, both or neither
  void readLoop();
  void sendScript(const std::string& line);

  UrDriverOptions options_;
  std::unique_ptr<Session> session_;
  std::unique_ptr<TcpSocket> script_;
  mutable std::mutex stateMutex_, scriptMutex_, sessionMutex_;
  RobotState state_;
  std::vector<double> outputValues_;
  std::chrono::steady_clock::time_point lastChange_{};
  ControllerVersion version_;
  std::string error_;
  std::atomic<bool> connected_{false}, running_{false};
  std::atomic<int> reconnections_{0};
  std::thread reader_;
};

}  // namespace hyperservo
