#include "robot/robot.h"

#include <algorithm>
#include <cstdio>

namespace hyperservo {

std::string robotModeName(int mode) {
  switch (static_cast<RobotMode>(mode)) {
    case RobotMode::NoController:
      return "NO_CONTROLLER";
    case RobotMode::Disconnected:
      return "DISCONNECTED";
    case RobotMode::ConfirmSafety:
      return "CONFIRM_SAFETY";
    case RobotMode::Booting:
      return "BOOTING";
    case RobotMode::PowerOff:
      return "POWER_OFF";
    case RobotMode::PowerOn:
      return "POWER_ON";
    case RobotMode::Idle:
      return "IDLE";
    case RobotMode::Backdrive:
      return "BACKDRIVE";
    case RobotMode::Running:
      return "RUNNING";
    case RobotMode::UpdatingFirmware:
      return "UPDATING_FIRMWARE";
  }
  return "UNKNOWN(" + std::to_string(mode) + ")";
}

std::string safetyModeName(int mode) {
  switch (static_cast<SafetyMode>(mode)) {
    case SafetyMode::Normal:
      return "NORMAL";
    case SafetyMode::Reduced:
      return "REDUCED";
    case SafetyMode::ProtectiveStop:
      return "PROTECTIVE_STOP";
    case SafetyMode::Recovery:
      return "RECOVERY";
    case SafetyMode::SafeguardStop:
      return "SAFEGUARD_STOP";
    case SafetyMode::SystemEmergencyStop:
      return "SYSTEM_EMERGENCY_STOP";
    case SafetyMode::RobotEmergencyStop:
      return "ROBOT_EMERGENCY_STOP";
    case SafetyMode::Violation:
      return "VIOLATION";
    case SafetyMode::Fault:
      return "FAULT";
  }
  return "UNKNOWN(" + std::to_string(mode) + ")";
}

std::string runtimeStateName(int state) {
  switch (static_cast<RuntimeState>(state)) {
    case RuntimeState::Stopping:
      return "STOPPING";
    case RuntimeState::Stopped:
      return "STOPPED";
    case RuntimeState::Playing:
      return "PLAYING";
    case RuntimeState::Pausing:
      return "PAUSING";
    case RuntimeState::Paused:
      return "PAUSED";
    case RuntimeState::Resuming:
      return "RESUMING";
  }
  return "UNKNOWN(" + std::to_string(state) + ")";
}

Twist cameraTwistToFlange(const Pose& bMe, const Pose& eMc, const Twist& cameraTwist) {
  const Eigen::Matrix3d bRc = bMe.linear() * eMc.linear();
  const Eigen::Vector3d angular = bRc * cameraTwist.tail<3>();
  // The flange origin sits at -bRe * etc from the camera origin.
  const Eigen::Vector3d flangeFromCamera = -(bMe.linear() * eMc.translation());
  Twist out;
  out.head<3>() = bRc * cameraTwist.head<3>() + angular.cross(flangeFromCamera);
  out.tail<3>() = angular;
  return out;
}

CommandOutcome Robot::refuse(const std::string& reason) noexcept {
  commandStop(limits_.maxLinearAcceleration);
  lastSent_.setZero();
  CommandOutcome out;
  out.reason = reason;
  return out;
}

CommandOutcome Robot::sendCameraTwist(const Twist& cameraTwist) {
  // Not connected: the flange pose is stale, and sendFlangeTwist refuses anyway.
  return sendFlangeTwist(cameraTwistToFlange(state().bMe, eMc_, cameraTwist));
}

CommandOutcome Robot::sendFlangeTwist(const Twist& requested) {
  std::lock_guard<std::mutex> lock(commandMutex_);
  if (stopLatched_) return refuse("STOP is latched: resume the robot first");
  if (!connected()) return refuse("not connected" + (connectionError().empty() ? "" : ": " + connectionError()));
  if (!requested.allFinite()) return refuse("the twist is not finite");
  const RobotState current = state();
  if (stateAgeSeconds() > limits_.staleStateAfter) {
    char buffer[96];
    std::snprintf(buffer, sizeof buffer, "the robot state is stale (unchanged for %.2f s)", stateAgeSeconds());
    return refuse(buffer);
  }
  if (current.robotMode != static_cast<int>(RobotMode::Running))
    return refuse("robot mode is " + robotModeName(current.robotMode) + ", not RUNNING");
  if (current.safetyMode != static_cast<int>(SafetyMode::Normal))
    return refuse("safety mode is " + safetyModeName(current.safetyMode) + ", not NORMAL");

  CommandOutcome out;
  // Per-axis speed limits, met by scaling the whole twist so its direction holds.
  double scale = 1.0;
  for (int i = 0; i < 6; ++i) {
    const double limit = i < 3 ? limits_.maxLinearSpeed : limits_.maxAngularSpeed;
    scale = std::max(scale, std::abs(requested(i)) / limit);
  }
  Twist limited = requested / scale;
  // Acceleration limit against the last command still in force.
  const auto now = std::chrono::steady_clock::now();
  const double dt = std::chrono::duration<double>(now - lastSentAt_).count();
  const Twist previous = dt < limits_.commandTimeout ? lastSent_ : Twist::Zero();
  const double step = std::clamp(dt, 1e-3, limits_.commandTimeout);
  Twist change = limited - previous;
  double changeScale = 1.0;
  for (int i = 0; i < 6; ++i) {
    const double limit = (i < 3 ? limits_.maxLinearAcceleration : limits_.maxAngularAcceleration) * step;
    changeScale = std::max(changeScale, std::abs(change(i)) / limit);
  }
  limited = previous + change / changeScale;
  out.scaled = scale > 1.0 || changeScale > 1.0;

  // The workspace box, on where this twist takes the flange and the camera.
  const double horizon = limits_.predictionHorizon;
  Pose next = Pose::Identity();
  next.linear() = thetaUToRotation(limited.tail<3>() * horizon) * current.bMe.linear();
  next.translation() = current.bMe.translation() + limited.head<3>() * horizon;
  const Eigen::Vector3d points[2] = {next.translation(), (next * eMc_).translation()};
  const char* names[2] = {"flange", "camera"};
  for (int k = 0; k < 2; ++k) {
    if (!limits_.workspace.contains(points[k])) {
      char buffer[200];
      std::snprintf(buffer, sizeof buffer,
                    "the %s would leave the workspace box: (%.3f, %.3f, %.3f) m is outside [%.2f, %.2f] x [%.2f, %.2f] "
                    "x [%.2f, %.2f]",
                    names[k], points[k].x(), points[k].y(), points[k].z(), limits_.workspace.min().x(),
                    limits_.workspace.max().x(), limits_.workspace.min().y(), limits_.workspace.max().y(),
                    limits_.workspace.min().z(), limits_.workspace.max().z());
      return refuse(buffer);
    }
  }
  try {
    commandFlangeTwist(limited, limits_.maxLinearAcceleration, limits_.maxAngularAcceleration, limits_.commandTimeout);
  } catch (const RobotError& e) {
    return refuse(std::string("the command could not be sent: ") + e.what());
  }
  lastSent_ = limited;
  lastSentAt_ = now;
  out.sent = true;
  out.flangeTwist = limited;
  return out;
}

void Robot::stop() noexcept {
  stopLatched_ = true;
  commandStop(limits_.maxLinearAcceleration * 4);
}

void Robot::resume() {
  std::lock_guard<std::mutex> lock(commandMutex_);
  lastSent_.setZero();
  stopLatched_ = false;
}

}  // namespace hyperservo
