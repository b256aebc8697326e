#pragma once
// The in-process simulated UR5 behind the Robot interface: SimulatedUr5
// stepped in real time, commands through the same safety layer as the UR
// driver.
//
//   SimRobot robot(options);
//   robot.connect();
//   robot.sendCameraTwist(v);

#include "robot/robot.h"
#include "robot/simulated_ur5.h"

#include <memory>

namespace hyperservo {

struct SimRobotOptions {
  SimulatedUr5Options arm;
  SafetyLimits limits;
};

class SimRobot : public Robot {
 public:
  explicit SimRobot(const SimRobotOptions& options);
  ~SimRobot() override;
  std::string name() const override { return "sim"; }
  void connect() override;
  void disconnect() override;
  bool connected() const override { return stepper_ != nullptr; }
  RobotState state() const override { return arm_.state(); }
  double stateAgeSeconds() const override { return connected() ? 0.0 : 1e9; }
  SimulatedUr5& arm() { return arm_; }

 protected:
  void commandFlangeTwist(const Twist& flangeTwist, double linearAcceleration, double angularAcceleration,
                          double duration) override;
  void commandStop(double deceleration) noexcept override;

 private:
  SimulatedUr5 arm_;
  std::unique_ptr<RealTimeStepper> stepper_;
};

}  // namespace hyperservo
