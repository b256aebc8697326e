#include "robot/ur5_carrier.h"

#include "robot/robot.h"
#include "robot/simulated_ur5.h"

#include <cmath>
#include <memory>

namespace hyperservo {

namespace {
constexpr double kArmStepSeconds = 0.002;  // the controller's 500 Hz
}  // namespace

CameraCarrier simulatedUr5Carrier(const ObjectModel& object, const Workcell& cell) {
  auto arm = std::make_shared<SimulatedUr5>(SimulatedUr5Options::inWorkcell(cell, object));
  const SafetyLimits limits;
  CameraCarrier carrier;
  carrier.start = [arm, cell](const Pose& oMc0, Eigen::VectorXd& joints) -> std::optional<Pose> {
    arm->unlockProtectiveStop();                   // a new episode
    arm->setJoints(Ur5Kinematics::lookingDown());  // the same inverse-kinematics seed for every episode
    const bool reached = arm->moveFlangeTo(cell.flangeFor(oMc0));
    const RobotState armState = arm->state();
    joints = armState.q;
    if (!reached) return std::nullopt;
    return cell.cameraInObject(armState.bMe);
  };
  carrier.move = [arm, cell, limits](const Twist& cameraTwist, double dt, Eigen::VectorXd& joints,
                                     bool& collided) -> std::optional<Pose> {
    const RobotState before = arm->state();
    // Commanded for longer than the step, as a streaming driver does: the arm does not stop between commands.
    arm->speedl(cameraTwistToFlange(before.bMe, cell.eMc, cameraTwist), limits.maxLinearAcceleration,
                limits.maxAngularAcceleration, 2.0 * dt);
    const int substeps = std::max(1, static_cast<int>(std::lround(dt / kArmStepSeconds)));
    for (int i = 0; i < substeps; ++i) arm->step(dt / substeps);
    const RobotState after = arm->state();
    joints = after.q;
    if (after.safetyMode != static_cast<int>(SafetyMode::Normal)) {
      collided = arm->lastStopWasCollision();
      return std::nullopt;
    }
    return cell.cameraInObject(after.bMe);
  };
  return carrier;
}

}  // namespace hyperservo
