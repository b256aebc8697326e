// controller.cpp: the factory of classical laws by name, their scaled variants,
// scaling and clipping.
#include "control/controller.h"

#include "control/ibvs.h"
#include "control/pbvs.h"
#include "util/errors.h"

#include "control_fixture.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hyperservo {
namespace {

using test_support::Fixture;

TEST(Controllers, FactoryKnowsEveryClassicalNameAndRejectsOthers) {
  Fixture f;
  for (const std::string& name : classicalControllerNames()) {
    EXPECT_EQ(makeController(name, {f.camera, f.object, 0.4})->name(), name);
    EXPECT_EQ(makeController(name + kScaledSuffix, {f.camera, f.object, 0.4})->name(), name + kScaledSuffix);
  }
  EXPECT_THROW(makeController("ibvs", {f.camera, f.object, 0.4}), InputError);
  EXPECT_THROW(makeController("ibvs-scaled", {f.camera, f.object, 0.4}), InputError);
  EXPECT_THROW(makeController("-scaled", {f.camera, f.object, 0.4}), InputError);
}

TEST(Controllers, ScaledVariantKeepsTheDirectionOfTheLaw) {
  Fixture f;
  const ControllerContext context{f.camera, f.object, 0.4, 0.15};
  for (const std::string& name : {std::string("pbvs"), std::string("pbvs-centroid")}) {
    auto law = makeController(name, context);
    auto scaled = makeController(name + kScaledSuffix, context);
    law->setDesired(f.desired());
    scaled->setDesired(f.desired());
    const Twist raw = law->velocity(f.state());
    const Twist v = scaled->velocity(f.state());
    ASSERT_GT(raw.cwiseAbs().maxCoeff(), 0.15) << name << ": the fixture should saturate the law";
    EXPECT_NEAR(v.cwiseAbs().maxCoeff(), 0.15, 1e-12) << name;
    EXPECT_NEAR((v.normalized() - raw.normalized()).norm(), 0.0, 1e-12) << name;
  }
}

TEST(Controllers, ScaleLeavesATwistInsideTheLimitAlone) {
  Twist v;
  v << 0.05, -0.1, 0.0, 0.02, -0.15, 0.1;
  EXPECT_EQ(scaleTwist(v, 0.15), v);
  Twist fast;
  fast << 0.6, -0.3, 0.0, 0.0, 0.15, 0.0;
  Twist expected;
  expected << 0.15, -0.075, 0.0, 0.0, 0.0375, 0.0;
  EXPECT_TRUE(scaleTwist(fast, 0.15).isApprox(expected, 1e-12));
}

TEST(Controllers, ClipKeepsEachComponentInTheLimit) {
  Twist v;
  v << 0.5, -0.2, 0.1, -0.15, 0.16, -3;
  Twist expected;
  expected << 0.15, -0.15, 0.1, -0.15, 0.15, -0.15;
  EXPECT_EQ(clipTwist(v, 0.15), expected);
}

}  // namespace
}  // namespace hyperservo
