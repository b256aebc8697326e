#pragma once
// One robot interface (ViSP's vpRobot idea) for the simulated UR5 and the
// real UR driver, with the safety layer inside it: every motion goes through
// sendCameraTwist / sendFlangeTwist, which no caller can bypass.
//
//   std::unique_ptr<Robot> robot = makeRobot("sim", options);   // or "ur://10.0.0.2"
//   robot->connect();
//   CommandOutcome out = robot->sendCameraTwist(v);  // camera frame, mapped through eMc
//   if (!out.sent) std::cerr << out.reason;          // refused: nothing moved
//   robot->stop();                                   // always works; latched until resume()

#include "geometry/se3.h"

#include <Eigen/Geometry>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>

namespace hyperservo {

using Joints6 = Eigen::Matrix<double, 6, 1>;

// The robot cannot be reached or answered something the driver cannot use.
class RobotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// UR controller modes, numbered as RTDE's robot_mode, safety_mode and runtime_state.
enum class RobotMode : int {
  NoController = -1,
  Disconnected = 0,
  ConfirmSafety = 1,
  Booting = 2,
  PowerOff = 3,
  PowerOn = 4,
  Idle = 5,
  Backdrive = 6,
  Running = 7,
  UpdatingFirmware = 8
};
enum class SafetyMode : int {
  Normal = 1,
  Reduced = 2,
  ProtectiveStop = 3,
  Recovery = 4,
  SafeguardStop = 5,
  SystemEmergencyStop = 6,
  RobotEmergencyStop = 7,
  Violation = 8,
  Fault = 9
};
enum class RuntimeState : int { Stopping = 0, Stopped = 1, Playing = 2, Pausing = 3, Paused = 4, Resuming = 5 };
std::string robotModeName(int mode);
std::string safetyModeName(int mode);
std::string runtimeStateName(int state);

struct RobotState {
  double timestamp = 0.0;          // controller time, s
  Pose bMe = Pose::Identity();     // flange (TCP) in the base frame
  Joints6 q = Joints6::Zero();     // joint positions, rad
  Twist tcpSpeed = Twist::Zero();  // flange twist in the base frame
  int robotMode = static_cast<int>(RobotMode::Disconnected);
  int safetyMode = static_cast<int>(SafetyMode::Normal);
  int runtimeState = static_cast<int>(RuntimeState::Stopped);
};

struct SafetyLimits {
  double maxLinearSpeed = 0.15;         // m/s, per axis
  double maxAngularSpeed = 0.15;        // rad/s, per axis
  double maxLinearAcceleration = 0.5;   // m/s^2, per axis between commands
  double maxAngularAcceleration = 1.0;  // rad/s^2
  // Flange and camera must stay in this box (base frame) at the predicted pose.
  Eigen::AlignedBox3d workspace{Eigen::Vector3d(-0.9, -0.9, 0.02), Eigen::Vector3d(0.9, 0.9, 1.0)};
  double predictionHorizon = 0.2;  // s: the predicted pose is where the twist takes the flange
  double commandTimeout = 0.2;     // s: a command lasts this long, then the robot stops itself
  double staleStateAfter = 0.1;    // s without a fresh state: stop
};

struct CommandOutcome {
  bool sent = false;
  std::string reason;                 // why it was refused (empty when sent)
  Twist flangeTwist = Twist::Zero();  // what was sent, base frame, after the limits
  bool scaled = false;                // the speed or acceleration limit shrank it
};

// Camera twist [v; w] in the camera frame -> flange twist in the base frame
// (velocity of the flange origin, angular velocity), the camera held at eMc.
Twist cameraTwistToFlange(const Pose& bMe, const Pose& eMc, const Twist& cameraTwist);

class Robot {
 public:
  Robot(const SafetyLimits& limits, const Pose& eMc) : limits_(limits), eMc_(eMc) {}
  virtual ~Robot() = default;
  Robot(const Robot&) = delete;
  Robot& operator=(const Robot&) = delete;

  virtual std::string name() const = 0;
  virtual void connect() = 0;  // throws RobotError
  virtual void disconnect() = 0;
  virtual bool connected() const = 0;
  virtual RobotState state() const = 0;  // the latest state read
  // Seconds since the controller's state last changed (timestamp advanced).
  virtual double stateAgeSeconds() const = 0;
  // Why the connection ended, when it did (empty otherwise).
  virtual std::string connectionError() const { return {}; }

  // The safety layer. Refused commands stop the robot and say why.
  CommandOutcome sendCameraTwist(const Twist& cameraTwist);
  CommandOutcome sendFlangeTwist(const Twist& flangeTwist);
  // STOP: always sends a stop and latches, so nothing moves until resume().
  void stop() noexcept;
  void resume();
  // Stops the motion now without latching (the end of an episode).
  void halt() noexcept { commandStop(limits_.maxLinearAcceleration * 4); }
  bool stopLatched() const { return stopLatched_.load(); }

  const SafetyLimits& limits() const { return limits_; }
  const Pose& handEye() const { return eMc_; }
  Pose cameraPose(const RobotState& robotState) const { return robotState.bMe * eMc_; }  // bMc

 protected:
  virtual void commandFlangeTwist(const Twist& flangeTwist, double linearAcceleration, double angularAcceleration,
                                  double duration) = 0;
  virtual void commandStop(double deceleration) noexcept = 0;

 private:
  CommandOutcome refuse(const std::string& reason) noexcept;

  SafetyLimits limits_;
  Pose eMc_;
  std::mutex commandMutex_;
  std::atomic<bool> stopLatched_{false};
  Twist lastSent_ = Twist::Zero();
  std::chrono::steady_clock::time_point lastSentAt_{};
};

}  // namespace hyperservo
