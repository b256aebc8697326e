#include "robot/simulated_ur5.h"

#include "scene/collision_scene.h"

#include <algorithm>
#include <chrono>
#include <limits>

namespace hyperservo {

SimulatedUr5::SimulatedUr5(const SimulatedUr5Options& options) : options_(options), q_(options.q0) {
  if (options_.object) collisions_ = std::make_unique<CollisionScene>(*options_.object);
}

SimulatedUr5::~SimulatedUr5() = default;

void SimulatedUr5::speedl(const Twist& flangeTwist, double acceleration, double angularAcceleration, double duration) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!movableLocked()) return;  // the real controller ignores motion too
  target_ = flangeTwist;
  acceleration_ = std::max(1e-3, acceleration);
  angularAcceleration_ = std::max(1e-3, angularAcceleration);
  remaining_ = duration > 0 ? duration : 1e9;
}

void SimulatedUr5::stopl(double deceleration) {
  std::lock_guard<std::mutex> lock(mutex_);
  target_.setZero();
  remaining_ = 0.0;
  acceleration_ = std::max(1e-3, deceleration);
  angularAcceleration_ = std::max(acceleration_, angularAcceleration_);
}

void SimulatedUr5::step(double dt) {
  std::lock_guard<std::mutex> lock(mutex_);
  time_ += dt;
  if (!movableLocked()) {
    current_.setZero();
    qd_.setZero();
    return;
  }
  if (remaining_ > 0) {
    remaining_ -= dt;
    if (remaining_ <= 0) target_.setZero();  // speedl's t ran out: the arm stops itself
  }
  // Ramp the tool twist toward the target, keeping the direction of the change.
  Twist change = target_ - current_;
  const double linear = change.head<3>().norm(), angular = change.tail<3>().norm();
  if (linear > acceleration_ * dt) change.head<3>() *= acceleration_ * dt / linear;
  if (angular > angularAcceleration_ * dt) change.tail<3>() *= angularAcceleration_ * dt / angular;
  current_ += change;
  qd_ = kinematics_.jointVelocity(q_, current_);
  const double fastest = qd_.cwiseAbs().maxCoeff();
  if (fastest > options_.jointSpeedLimit) qd_ *= options_.jointSpeedLimit / fastest;
  const Joints next = q_ + qd_ * dt;
  for (int i = 0; i < 6; ++i) {
    if (std::abs(next(i)) > options_.jointPositionLimit) {
      protectiveStopLocked("joint " + std::to_string(i) + " position limit");
      return;
    }
  }
  q_ = next;
  const Pose bMe = kinematics_.forward(q_);
  if (collisions_) {
    collisions_->setCameraPose(options_.bMo.inverse() * bMe * options_.eMc);
    if (collisions_->cameraInCollision()) {
      protectiveStopLocked("the camera hit the table or the object");
      stopWasCollision_ = true;
    }
  } else if ((bMe * options_.eMc).translation().z() < 0.0 || bMe.translation().z() < 0.0) {
    protectiveStopLocked("the tool went below the table");
  }
}

RobotState SimulatedUr5::state() const {
  std::lock_guard<std::mutex> lock(mutex_);
  RobotState current;
  current.timestamp = time_;
  current.q = q_;
  current.bMe = kinematics_.forward(q_);
  current.tcpSpeed = kinematics_.jacobian(q_) * qd_;
  current.robotMode = robotMode_;
  current.safetyMode = safetyMode_;
  const bool moving = remaining_ > 0 || current_.norm() > 1e-9;
  current.runtimeState = static_cast<int>(moving ? RuntimeState::Playing : RuntimeState::Stopped);
  return current;
}

bool SimulatedUr5::moveFlangeTo(const Pose& bMe) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::optional<Joints> solution = kinematics_.inverse(bMe, q_);
  if (!solution) return false;
  q_ = *solution;
  current_.setZero();
  target_.setZero();
  qd_.setZero();
  return true;
}

void SimulatedUr5::setJoints(const Joints& joints) {
  std::lock_guard<std::mutex> lock(mutex_);
  q_ = joints;
}

bool SimulatedUr5::movableLocked() const {
  return safetyMode_ == static_cast<int>(SafetyMode::Normal) && robotMode_ == static_cast<int>(RobotMode::Running);
}

void SimulatedUr5::haltLocked() {
  current_.setZero();
  target_.setZero();
  qd_.setZero();
  remaining_ = 0.0;
}

void SimulatedUr5::protectiveStopLocked(const std::string& why) {
  safetyMode_ = static_cast<int>(SafetyMode::ProtectiveStop);
  lastEvent_ = "protective stop: " + why;
  safetyEventTime_ = time_;
  safetyPopup_ = true;
  stopWasCollision_ = false;
  haltLocked();
}

void SimulatedUr5::protectiveStop(const std::string& why) {
  std::lock_guard<std::mutex> lock(mutex_);
  protectiveStopLocked(why);
}

void SimulatedUr5::emergencyStop() {
  std::lock_guard<std::mutex> lock(mutex_);
  protectiveStopLocked("emergency stop");
  safetyMode_ = static_cast<int>(SafetyMode::RobotEmergencyStop);
  lastEvent_ = "emergency stop";
}

void SimulatedUr5::unlockProtectiveStop() {
  std::lock_guard<std::mutex> lock(mutex_);
  safetyMode_ = static_cast<int>(SafetyMode::Normal);
}

void SimulatedUr5::powerOff() {
  std::lock_guard<std::mutex> lock(mutex_);
  robotMode_ = static_cast<int>(RobotMode::PowerOff);
  haltLocked();
}

void SimulatedUr5::powerOn() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (robotMode_ == static_cast<int>(RobotMode::PowerOff)) robotMode_ = static_cast<int>(RobotMode::Idle);
}

void SimulatedUr5::releaseBrakes() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (robotMode_ == static_cast<int>(RobotMode::PowerOff) || robotMode_ == static_cast<int>(RobotMode::Idle)) {
    robotMode_ = static_cast<int>(RobotMode::Running);
  }
}

int SimulatedUr5::robotMode() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return robotMode_;
}

int SimulatedUr5::safetyMode() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return safetyMode_;
}

double SimulatedUr5::secondsSinceSafetyEvent() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return safetyEventTime_ < 0 ? std::numeric_limits<double>::infinity() : time_ - safetyEventTime_;
}

bool SimulatedUr5::lastStopWasCollision() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stopWasCollision_;
}

bool SimulatedUr5::safetyPopupOpen() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return safetyPopup_;
}

void SimulatedUr5::closeSafetyPopup() {
  std::lock_guard<std::mutex> lock(mutex_);
  safetyPopup_ = false;
}

std::string SimulatedUr5::lastSafetyEvent() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return lastEvent_;
}

RealTimeStepper::RealTimeStepper(SimulatedUr5& arm, double periodSeconds) : arm_(arm) {
  thread_ = std::thread([this, periodSeconds] {
    using Clock = std::chrono::steady_clock;
    auto last = Clock::now();
    auto next = last;
    while (running_) {
      next += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(periodSeconds));
      std::this_thread::sleep_until(next);
      const auto now = Clock::now();
      // A stalled process must not make the arm jump: cap the step.
      arm_.step(std::min(0.02, std::chrono::duration<double>(now - last).count()));
      last = now;
      if (now - next > std::chrono::milliseconds(50)) next = now;
    }
  });
}

RealTimeStepper::~RealTimeStepper() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

}  // namespace hyperservo
