#include "robot/robot_factory.h"

#include "robot/sim_robot.h"
#include "robot/ur_driver.h"
#include "util/errors.h"

namespace hyperservo {

RobotConnection makeRobot(const RobotRequest& request) {
  RobotConnection connection;
  if (request.spec == "sim" || request.spec == "ur5-sim") {
    SimRobotOptions options;
    options.limits = request.limits;
    options.arm = SimulatedUr5Options::inWorkcell(request.cell, request.object);
    auto sim = std::make_shared<SimRobot>(options);
    connection.simulated = sim.get();
    connection.dashboard = std::make_unique<SimulatedDashboard>(sim->arm());
    connection.robot = std::move(sim);
    return connection;
  }
  if (request.spec.rfind("ur://", 0) == 0) {
    UrDriverOptions options;
    parseUrAddress(request.spec, options);
    options.scriptPort = request.scriptPort;
    options.limits = request.limits;
    options.eMc = request.cell.eMc;
    connection.dashboard = std::make_unique<DashboardClient>(options.host, request.dashboardPort);
    connection.robot = std::make_shared<UrDriver>(options);
    return connection;
  }
  throw InputError::ofField(
      "robot", ": expected sim or ur://HOST[:PORT] (ur5-sim is the simulated UR5 too), got \"" + request.spec + "\"");
}

}  // namespace hyperservo
