#pragma once
// A simulated UR5 controller: joints integrated from speedl/stopl commands
// through the damped Jacobian inverse, with the UR5's joint speed and
// position limits, tool acceleration ramps, a command duration after which
// the arm stops itself (URScript speedl's t), protective stops on joint
// limits and on collisions of the camera with the table or object (Bullet),
// and the robot/safety/runtime modes RTDE reports. Thread-safe.
//
//   SimulatedUr5 arm(options);
//   arm.speedl(flangeTwist, 0.5, 1.0, 0.2);   // base frame, acc, rot acc, t
//   arm.step(0.002);
//   RobotState s = arm.state();
//
// RealTimeStepper steps it against the wall clock (the emulator and the
// in-process "sim" robot both run one).

#include "robot/robot.h"
#include "robot/ur5_kinematics.h"
#include "robot/workcell.h"
#include "scene/object_model.h"

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

namespace hyperservo {

class CollisionScene;

struct SimulatedUr5Options {
  Joints q0 = Ur5Kinematics::lookingDown();
  double jointSpeedLimit = M_PI;         // rad/s, the UR5's 180 deg/s
  double jointPositionLimit = 2 * M_PI;  // rad, +-360 deg
  // Collisions: the object (and its table, z = 0 of the object frame) at bMo,
  // the camera at eMc on the flange. Without an object, only the base table
  // (z = 0 of the base frame) is checked.
  std::optional<ObjectModel> object;
  Pose bMo = Pose::Identity();
  Pose eMc = Pose::Identity();

  // The arm of a work cell with `object` on its table.
  static SimulatedUr5Options inWorkcell(const Workcell& cell, const ObjectModel& object) {
    SimulatedUr5Options options;
    options.object = object;
    options.bMo = cell.bMo;
    options.eMc = cell.eMc;
    return options;
  }
};

class SimulatedUr5 {
 public:
  explicit SimulatedUr5(const SimulatedUr5Options& options = {});
  ~SimulatedUr5();

  void speedl(const Twist& flangeTwist, double acceleration, double angularAcceleration, double duration);
  void stopl(double deceleration);
  void step(double dt);
  RobotState state() const;

  // Teleport (set-up only): the joints that put the flange at bMe.
  bool moveFlangeTo(const Pose& bMe);
  void setJoints(const Joints& joints);
  void protectiveStop(const std::string& why);
  void emergencyStop();
  void unlockProtectiveStop();
  std::string lastSafetyEvent() const;
  // Whether the last protective stop was the camera hitting the table or the object.
  bool lastStopWasCollision() const;
  // Power and brakes, as the Dashboard server drives them. Motion commands are
  // ignored unless the robot mode is RUNNING (powered on, brakes released).
  void powerOff();
  void powerOn();        // POWER_OFF -> IDLE: powered, brakes still engaged
  void releaseBrakes();  // IDLE (or POWER_OFF, powering on first) -> RUNNING
  int robotMode() const;
  int safetyMode() const;
  // Controller seconds since the last protective or emergency stop (infinity if none).
  double secondsSinceSafetyEvent() const;
  // A protective or emergency stop opens a popup on the teach pendant.
  bool safetyPopupOpen() const;
  void closeSafetyPopup();
  const SimulatedUr5Options& options() const { return options_; }

 private:
  void protectiveStopLocked(const std::string& why);
  void haltLocked();
  bool movableLocked() const;

  SimulatedUr5Options options_;
  Ur5Kinematics kinematics_;
  std::unique_ptr<CollisionScene> collisions_;
  mutable std::mutex mutex_;
  double time_ = 0.0;
  Joints q_;
  Joints qd_ = Joints::Zero();
  Twist current_ = Twist::Zero(), target_ = Twist::Zero();
  double acceleration_ = 0.5, angularAcceleration_ = 1.0, remaining_ = 0.0;
  int safetyMode_ = static_cast<int>(SafetyMode::Normal);
  int robotMode_ = static_cast<int>(RobotMode::Running);
  double safetyEventTime_ = -1.0;  // controller time of the last stop, -1 if none
  bool safetyPopup_ = false;
  bool stopWasCollision_ = false;
  std::string lastEvent_;
};

class RealTimeStepper {
 public:
  RealTimeStepper(SimulatedUr5& arm, double periodSeconds = 0.002);
  ~RealTimeStepper();

 private:
  SimulatedUr5& arm_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

}  // namespace hyperservo
