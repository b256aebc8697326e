// episode_runner.cpp: one episode under the protocol: convergence, pose
// tolerance, every way to fail, clipping, seeded noise and missed frames.
#include "eval/episode_runner.h"

#include "control/pbvs.h"
#include "control/pbvs_pnp.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

// Sends the same twist at every step: drives the camera into each failure.
class ConstantController : public Controller {
 public:
  explicit ConstantController(const Twist& v) : v_(v) {}
  std::string name() const override { return "constant"; }
  void setDesired(const DesiredObservation&) override {}
  Twist velocity(const ServoState&) override { return v_; }

 private:
  Twist v_;
};

Twist twist(double vx, double vy, double vz, double wx, double wy, double wz) {
  Twist v;
  v << vx, vy, vz, wx, wy, wz;
  return v;
}

class Runner : public ::testing::Test {
 protected:
  ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  CameraModel camera = CameraModel::defaultCamera();
  ProtocolConfig protocol = ProtocolConfig::simulation();

  EpisodeSpec easyEpisode() const {
    EpisodeSpec e;
    e.index = 7;
    e.oMd = lookAt({0.0, 0.0, 0.15}, {0, 0, 0}, 0.0);
    e.oMc0 = lookAt({0.02, 0.01, 0.25}, {0, 0, 0}, 0.3);
    e.noiseSeed = 99;
    return e;
  }
};

TEST_F(Runner, PbvsConvergesOnAnEasyEpisode) {
  EpisodeRunner runner(object, camera, protocol);
  PbvsController pbvs(0.4);
  const EpisodeResult r = runner.run(easyEpisode(), pbvs, {});
  EXPECT_TRUE(r.success);
  EXPECT_EQ(r.reason, EpisodeReason::Converged);
  EXPECT_GT(r.steps, 10);
  EXPECT_LT(r.steps, 200);
  EXPECT_LT(r.reRad, M_PI / 36);
  EXPECT_LT(r.teCm, 0.866);
  EXPECT_EQ(r.controllerCalls, r.steps);
  // Converged means the keypoint error is within δf at the final pose.
  const Projection fin = projectPoints(camera, r.oMcFinal, object.points());
  const Projection des = projectPoints(camera, r.oMd, object.points());
  EXPECT_LE(EpisodeRunner::keypointError(fin.pixels, des.pixels), 10.0);
}

TEST_F(Runner, RecordsTheTrajectoryWithClippedCommands) {
  EpisodeRunner runner(object, camera, protocol);
  PbvsController pbvs(0.4);
  EpisodeSpec e = easyEpisode();
  e.oMc0 = lookAt({0.02, 0.01, 0.25}, {0, 0, 0}, 2.0);  // a large roll saturates w
  const EpisodeResult r = runner.run(e, pbvs, {0.0, true});
  ASSERT_EQ(static_cast<int>(r.trajectory.size()), r.steps + 1);
  EXPECT_EQ(r.trajectory.front().oMc.matrix(), e.oMc0.matrix());
  EXPECT_EQ(r.trajectory.back().oMc.matrix(), r.oMcFinal.matrix());
  EXPECT_FALSE(r.trajectory.back().hasCommand);
  bool someClipped = false;
  for (std::size_t i = 0; i + 1 < r.trajectory.size(); ++i) {
    const StepRecord& s = r.trajectory[i];
    EXPECT_EQ(s.step, static_cast<int>(i));
    EXPECT_TRUE(s.hasCommand);
    EXPECT_LE(s.v.cwiseAbs().maxCoeff(), 0.15 + 1e-15);
    if (s.v.cwiseAbs().maxCoeff() == 0.15) someClipped = true;
    // The next pose is this one moved by exp(0.1 v).
    const Pose next = s.oMc * se3Exp(s.v, 0.1);
    EXPECT_NEAR((next.matrix() - r.trajectory[i + 1].oMc.matrix()).norm(), 0.0, 1e-12);
    EXPECT_EQ(s.Z.size(), 4);
  }
  EXPECT_TRUE(someClipped);
}

TEST_F(Runner, StandingStillRunsOutOfSteps) {
  EpisodeRunner runner(object, camera, protocol);
  ConstantController still(Twist::Zero());
  const EpisodeResult r = runner.run(easyEpisode(), still, {});
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.reason, EpisodeReason::MaxSteps);
  EXPECT_EQ(r.steps, 600);
}

TEST_F(Runner, WithinPoseToleranceAtTheEndIsASuccess) {
  protocol.keypointTolerancePx = 0.0;  // the 10 px rule can never fire
  protocol.maxSteps = 400;
  EpisodeRunner runner(object, camera, protocol);
  PbvsController pbvs(0.4);
  const EpisodeResult r = runner.run(easyEpisode(), pbvs, {});
  EXPECT_TRUE(r.success);
  EXPECT_EQ(r.reason, EpisodeReason::PoseTolerance);
  EXPECT_EQ(r.steps, 400);
}

TEST_F(Runner, OnARealRobotConvergenceIsJudgedOnTheObservedKeypoints) {
  // An observer that sees every current image as the desired one: the real
  // robot's protocol stops at once, the true projections never would.
  const EpisodeSpec spec = easyEpisode();
  const Eigen::VectorXd desiredPixels = projectPoints(camera, spec.oMd, object.points()).pixels;
  EpisodeOptions fooled;
  fooled.observe = [&](const Pose&, const std::optional<Eigen::VectorXd>&) -> std::optional<Eigen::VectorXd> {
    return desiredPixels;
  };
  ConstantController still(Twist::Zero());
  protocol.maxSteps = 50;
  const EpisodeResult judgedOnTruth = EpisodeRunner(object, camera, protocol).run(spec, still, fooled);
  EXPECT_EQ(judgedOnTruth.reason, EpisodeReason::MaxSteps);
  protocol.convergeOnObserved = true;
  const EpisodeResult judgedOnObserved = EpisodeRunner(object, camera, protocol).run(spec, still, fooled);
  EXPECT_TRUE(judgedOnObserved.success);
  EXPECT_EQ(judgedOnObserved.reason, EpisodeReason::Converged);
  EXPECT_EQ(judgedOnObserved.steps, 0);
  EXPECT_GT(judgedOnObserved.teCm, 5.0);  // RE and TE still tell the truth
  // PBVS on true keypoints converges the same either way.
  protocol.maxSteps = 600;
  PbvsController pbvs(0.4);
  EXPECT_TRUE(EpisodeRunner(object, camera, protocol).run(spec, pbvs, {}).success);
}

TEST_F(Runner, TurningAwayLosesTheKeypoints) {
  EpisodeRunner runner(object, camera, protocol);
  ConstantController turn(twist(0, 0, 0, 0.15, 0, 0));
  const EpisodeResult r = runner.run(easyEpisode(), turn, {});
  EXPECT_EQ(r.reason, EpisodeReason::OutOfFov);
  EXPECT_FALSE(r.success);
  EXPECT_GT(r.steps, 0);
}

TEST_F(Runner, BackingAwayLeavesTheWorkspace) {
  EpisodeRunner runner(object, camera, protocol);
  ConstantController back(twist(0, 0, -0.15, 0, 0, 0));
  const EpisodeResult r = runner.run(easyEpisode(), back, {});
  EXPECT_EQ(r.reason, EpisodeReason::OutOfWorkspace);
  EXPECT_GT(r.oMcFinal.translation().z(), 0.60);
}

TEST_F(Runner, DivingInCollidesWithTheObject) {
  protocol.cameraRadius = 0.12;  // a large housing touches the tag before the view is lost
  EpisodeRunner runner(object, camera, protocol);
  ConstantController dive(twist(0, 0, 0.15, 0, 0, 0));
  EpisodeSpec e = easyEpisode();
  e.oMc0 = lookAt({0.0, 0.0, 0.25}, {0, 0, 0}, 0.0);
  const EpisodeResult r = runner.run(e, dive, {});
  EXPECT_EQ(r.reason, EpisodeReason::Collision);
  EXPECT_LT(r.oMcFinal.translation().z(), 0.122 + 0.015);
}

TEST_F(Runner, OutputsAreClippedToTheVelocityLimit) {
  EpisodeRunner runner(object, camera, protocol);
  ConstantController fast(twist(0, 0, -5.0, 0, 0, 0));
  const EpisodeResult r = runner.run(easyEpisode(), fast, {0.0, true});
  EXPECT_NEAR(r.trajectory[0].v(2), -0.15, 1e-15);
}

TEST_F(Runner, NoiseIsSeededPerEpisode) {
  EpisodeRunner runner(object, camera, protocol);
  auto ibvs = makeController("ibvs-current", {camera, object, 0.4});
  const EpisodeResult a = runner.run(easyEpisode(), *ibvs, {2.0, true});
  const EpisodeResult b = runner.run(easyEpisode(), *ibvs, {2.0, true});
  const EpisodeResult clean = runner.run(easyEpisode(), *ibvs, {0.0, true});
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  EXPECT_EQ(a.oMcFinal.matrix(), b.oMcFinal.matrix());
  EXPECT_NE(a.trajectory[0].sObserved, a.trajectory[0].s);
  EXPECT_EQ(clean.trajectory[0].sObserved, clean.trajectory[0].s);
  const double noise = (a.trajectory[0].sObserved - a.trajectory[0].s).cwiseAbs().maxCoeff();
  EXPECT_GT(noise, 0.01);
  EXPECT_LT(noise, 10.0);
}

TEST_F(Runner, TheObserverIsGivenTheLastKeypointsFoundOfTheCurrentImages) {
  EpisodeRunner runner(object, camera, protocol);
  PbvsPnpController pbvs(camera, object, 0.4);  // acts on what the observer reports
  // Records each call's prior; misses the frame of step 3.
  std::vector<std::optional<Eigen::VectorXd>> priors, answers;
  EpisodeOptions options;
  options.observe = [&](const Pose& oMc,
                        const std::optional<Eigen::VectorXd>& previous) -> std::optional<Eigen::VectorXd> {
    priors.push_back(previous);
    std::optional<Eigen::VectorXd> seen = projectPoints(camera, oMc, object.points()).pixels;
    if (answers.size() == 4) seen.reset();  // call 0 is the desired image, call k + 1 step k
    answers.push_back(seen);
    return seen;
  };
  ASSERT_TRUE(runner.run(easyEpisode(), pbvs, options).success);
  ASSERT_GT(priors.size(), 6u);
  EXPECT_FALSE(priors[0]);  // the desired image
  EXPECT_FALSE(priors[1]);  // the first frame: the desired keypoints are no prior for it
  EXPECT_TRUE(priors[2] && answers[1] && priors[2]->isApprox(*answers[1]));
  EXPECT_TRUE(priors[4] && priors[4]->isApprox(*answers[3]));
  EXPECT_TRUE(priors[5] && priors[5]->isApprox(*answers[3]));  // over the missed frame, the last one found
}

}  // namespace
}  // namespace hyperservo

namespace hyperservo {
namespace {

TEST_F(Runner, AFewMissedFramesActOnTheLastObservationMoreFail) {
  EpisodeRunner runner(object, camera, protocol);
  PbvsPnpController pbvs(camera, object, 0.4);  // acts on what the observer reports
  // An observer that misses every frame from step 5 on, or only frames 5-7.
  auto observerMissing = [&](int from, int to) {
    auto step = std::make_shared<int>(-1);  // the first call observes the desired pose
    return [this, step, from, to](const Pose& oMc,
                                  const std::optional<Eigen::VectorXd>&) -> std::optional<Eigen::VectorXd> {
      const int k = (*step)++;
      if (k >= from && k <= to) return std::nullopt;
      return projectPoints(camera, oMc, object.points()).pixels;
    };
  };
  EpisodeOptions brief;
  brief.observe = observerMissing(5, 7);
  EXPECT_TRUE(runner.run(easyEpisode(), pbvs, brief).success);
  EpisodeOptions gone;
  gone.observe = observerMissing(5, 100000);
  const EpisodeResult r = runner.run(easyEpisode(), pbvs, gone);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.reason, EpisodeReason::ObservationLost);
  EXPECT_EQ(r.steps, 5 + gone.lostFramesAllowed);
}

}  // namespace
}  // namespace hyperservo
