// robot_factory.cpp: the one place a robot is built from its name: the
// simulated UR5 with its Dashboard, a UR by address, and unknown names refused.
#include "robot/robot_factory.h"

#include "robot/sim_robot.h"
#include "util/errors.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

RobotRequest requestFor(const std::string& spec) {
  RobotRequest request;
  request.spec = spec;
  request.object = ObjectModel::loadByNameOrPath("apriltag");
  return request;
}

TEST(RobotFactory, SimAndUr5SimBuildTheSimulatedArmWithItsDashboard) {
  for (const std::string spec : {"sim", "ur5-sim"}) {
    RobotRequest request = requestFor(spec);
    request.limits.maxLinearSpeed = 0.05;
    const RobotConnection c = makeRobot(request);
    ASSERT_TRUE(c.robot) << spec;
    ASSERT_NE(c.simulated, nullptr) << spec;
    EXPECT_EQ(static_cast<Robot*>(c.simulated), c.robot.get());
    ASSERT_TRUE(c.dashboard);
    EXPECT_FALSE(c.robot->connected());  // built, not connected
    EXPECT_DOUBLE_EQ(c.robot->limits().maxLinearSpeed, 0.05);
  }
}

TEST(RobotFactory, AUrAddressBuildsTheDriverWithoutConnecting) {
  const RobotConnection c = makeRobot(requestFor("ur://192.0.2.1:30014"));
  ASSERT_TRUE(c.robot);
  EXPECT_EQ(c.simulated, nullptr);
  EXPECT_EQ(c.robot->name(), "ur://192.0.2.1");
  ASSERT_TRUE(c.dashboard);
  EXPECT_FALSE(c.dashboard->connected());
}

TEST(RobotFactory, AnUnknownRobotOrABadAddressIsAnErrorOfTheRobotField) {
  for (const std::string spec : {"kuka", "ur://", "ur://host:99999"}) {
    try {
      makeRobot(requestFor(spec));
      FAIL() << spec;
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "robot") << e.what();
    }
  }
}

}  // namespace
}  // namespace hyperservo
