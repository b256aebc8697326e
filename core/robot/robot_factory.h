#pragma once
// One place that turns a robot's name into a robot: the simulated UR5 or a UR
// (or `hyperservo emulate-ur`) over RTDE, each with its Dashboard. Stage 3,
// `servo` and the Robot page all build their robot here; a page takes a
// RobotFactory from outside, so a test can hand it a fake.
//
//   RobotRequest request;
//   request.spec = "ur://192.168.1.10";
//   request.object = object;
//   RobotConnection c = makeRobot(request);
//   c.robot->connect();

#include "robot/robot.h"
#include "robot/ur_dashboard.h"
#include "robot/workcell.h"
#include "scene/object_model.h"

#include <functional>
#include <memory>
#include <string>

namespace hyperservo {

class SimRobot;

struct RobotRequest {
  std::string spec;  // "sim" or "ur5-sim": the simulated UR5; ur://HOST[:RTDE_PORT]: a UR
  Workcell cell = Workcell::standard();
  ObjectModel object;  // on the table, which the simulated arm must not hit
  SafetyLimits limits;
  int scriptPort = 30002;
  int dashboardPort = 29999;
};

struct RobotConnection {
  std::shared_ptr<Robot> robot;               // built, not yet connected
  std::unique_ptr<RobotDashboard> dashboard;  // its power, brakes and protective stops
  SimRobot* simulated = nullptr;              // the simulated UR5, when that is what was built
};

// Throws InputError naming the field "robot" for a name it does not know.
RobotConnection makeRobot(const RobotRequest& request);
using RobotFactory = std::function<RobotConnection(const RobotRequest&)>;

}  // namespace hyperservo
