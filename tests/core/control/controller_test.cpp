#include "control/controller.h"

#include "control/ibvs.h"
#include "control/pbvs.h"
#include "control/pbvs_pnp.h"
#include "util/errors.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

struct Fixture {
  CameraModel camera = CameraModel::defaultCamera();
  ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  Pose oMd = lookAt({0.02, -0.01, 0.15}, {0, 0, 0}, 0.3);
  Pose oMc = lookAt({-0.06, 0.04, 0.3}, {0, 0, 0}, -1.2);

  DesiredObservation desired() const {
    const Projection p = projectPoints(camera, oMd, object.points());
    return {p.pixels, p.depths, oMd};
  }
  ServoState state() const {
    const Projection p = projectPoints(camera, oMc, object.points());
    return {p.pixels, p.depths, oMc};
  }
};

TEST(Pbvs, HandComputedCase) {
  // dMc: 10 cm along x of the desired camera and 0.2 rad about its z.
  Pose dMc = Pose::Identity();
  dMc.linear() = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  dMc.translation() = Eigen::Vector3d(0.1, 0.0, 0.0);
  const Twist v = pbvsVelocity(dMc, 0.4);
  // v = -λ R^T t = -0.4 (0.1 cos 0.2, -0.1 sin 0.2, 0); w = -0.4 (0, 0, 0.2).
  EXPECT_NEAR(v(0), -0.4 * 0.1 * std::cos(0.2), 1e-15);
  EXPECT_NEAR(v(1), 0.4 * 0.1 * std::sin(0.2), 1e-15);
  EXPECT_NEAR(v(2), 0.0, 1e-15);
  EXPECT_NEAR(v(3), 0.0, 1e-15);
  EXPECT_NEAR(v(4), 0.0, 1e-15);
  EXPECT_NEAR(v(5), -0.08, 1e-15);
}

TEST(Pbvs, ControllerUsesTheDesiredFrame) {
  Fixture f;
  PbvsController pbvs(0.4);
  pbvs.setDesired(f.desired());
  const Twist v = pbvs.velocity(f.state());
  EXPECT_NEAR((v - pbvsVelocity(f.oMd.inverse() * f.oMc, 0.4)).norm(), 0.0, 1e-15);
  // At the desired pose the command is zero.
  ServoState atGoal = f.state();
  atGoal.oMc = f.oMd;
  EXPECT_NEAR(pbvs.velocity(atGoal).norm(), 0.0, 1e-15);
}

TEST(PbvsCentroid, KeepsTheCentroidOnItsImageLine) {
  Fixture f;
  PbvsCentroidController controller(f.object, 0.4);
  controller.setDesired(f.desired());
  // Without clipping the centroid moves in the camera frame as
  // d(c t_o)/dt = -λ (c t_o - d t_o): a straight line to its goal.
  Pose oMc = f.oMc;
  const Eigen::Vector3d dTo = f.oMd.inverse() * f.object.centroid();
  const Eigen::Vector3d start = oMc.inverse() * f.object.centroid();
  for (int i = 0; i < 50; ++i) {
    ServoState s = f.state();
    s.oMc = oMc;
    oMc = oMc * se3Exp(controller.velocity(s), 0.01);
    const Eigen::Vector3d cTo = oMc.inverse() * f.object.centroid();
    const Eigen::Vector3d along = (dTo - start).normalized();
    const Eigen::Vector3d offset = (cTo - start) - (cTo - start).dot(along) * along;
    EXPECT_LT(offset.norm(), 1e-4) << "step " << i;
  }
}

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

TEST(PbvsPnp, EqualsPbvsOnExactKeypoints) {
  Fixture f;
  PbvsPnpController pnp(f.camera, f.object, 0.4);
  PbvsController truth(0.4);
  pnp.setDesired(f.desired());
  truth.setDesired(f.desired());
  EXPECT_NEAR((pnp.velocity(f.state()) - truth.velocity(f.state())).norm(), 0.0, 1e-8);
  const auto cMo = estimateObjectPose(f.camera, f.object, f.state().s);
  ASSERT_TRUE(cMo);
  EXPECT_NEAR((cMo->matrix() - f.oMc.inverse().matrix()).norm(), 0.0, 1e-8);
}

TEST(PbvsPnp, ThreeKeypointsGiveEveryP3PSolutionAndTheTrueOneAmongThem) {
  Fixture f;
  ObjectModel three = f.object;
  three.keypoints.pop_back();
  const Eigen::VectorXd pixels = f.state().s.head(6);
  const std::vector<Pose> poses = estimateObjectPoses(f.camera, three, pixels);
  ASSERT_FALSE(poses.empty());
  EXPECT_LE(poses.size(), 4u);
  double nearest = std::numeric_limits<double>::infinity();
  for (const Pose& cMo : poses) nearest = std::min(nearest, (cMo.matrix() - f.oMc.inverse().matrix()).norm());
  EXPECT_LT(nearest, 5e-3);  // OpenCV's P3P, unrefined: about a millimetre
  // Four keypoints: the one PnP pose; a missing pixel: none.
  EXPECT_EQ(estimateObjectPoses(f.camera, f.object, f.state().s).size(), 1u);
  Eigen::VectorXd missing = pixels;
  missing(1) = std::nan("");
  EXPECT_TRUE(estimateObjectPoses(f.camera, three, missing).empty());
}

TEST(PbvsPnp, HoldsStillWhenKeypointsAreMissing) {
  Fixture f;
  PbvsPnpController pnp(f.camera, f.object, 0.4);
  pnp.setDesired(f.desired());
  ServoState s = f.state();
  s.s(0) = std::nan("");
  EXPECT_EQ(pnp.velocity(s), Twist::Zero());
}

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
