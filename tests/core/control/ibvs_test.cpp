// ibvs.cpp: IBVS is zero at the goal and decreases the keypoint error.
#include "control/ibvs.h"

#include "control_fixture.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hyperservo {
namespace {

using test_support::Fixture;

TEST(Ibvs, ZeroAtTheGoalAndDecreasesTheError) {
  Fixture f;
  for (const char* name : {"ibvs-current", "ibvs-desired", "ibvs-mean"}) {
    auto c = makeController(name, {f.camera, f.object, 0.4});
    EXPECT_EQ(c->name(), name);
    c->setDesired(f.desired());
    ServoState goal = f.state();
    const DesiredObservation d = f.desired();
    goal.s = d.sStar;
    goal.Z = d.ZStar;
    goal.oMc = f.oMd;
    EXPECT_NEAR(c->velocity(goal).norm(), 0.0, 1e-12) << name;
    // A small step along the command lowers the keypoint error.
    const ServoState s = f.state();
    const Twist v = c->velocity(s);
    const Pose next = f.oMc * se3Exp(v, 0.05);
    const Projection p = projectPoints(f.camera, next, f.object.points());
    EXPECT_LT((p.pixels - d.sStar).norm(), (s.s - d.sStar).norm()) << name;
  }
}

}  // namespace
}  // namespace hyperservo
