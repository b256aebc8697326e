#include "robot/sim_robot.h"

namespace hyperservo {

SimRobot::SimRobot(const SimRobotOptions& options) : Robot(options.limits, options.arm.eMc), arm_(options.arm) {}

SimRobot::~SimRobot() { disconnect(); }

void SimRobot::connect() {
  if (!stepper_) stepper_ = std::make_unique<RealTimeStepper>(arm_);
}

void SimRobot::disconnect() {
  arm_.stopl(2.0);
  stepper_.reset();
}

void SimRobot::commandFlangeTwist(const Twist& twist, double linearAcceleration, double angularAcceleration,
                                  double duration) {
  arm_.speedl(twist, linearAcceleration, angularAcceleration, duration);
}

void SimRobot::commandStop(double deceleration) noexcept { arm_.stopl(deceleration); }

}  // namespace hyperservo
