// ur5_carrier.cpp: episodes with the simulated UR5 carrying the camera, in
// simulated time: the camera is where the arm's joints put it, the arm's
// ramps shape the motion, and its stops end the episode.
#include "robot/ur5_carrier.h"

#include "control/pbvs.h"
#include "eval/episode_runner.h"
#include "robot/ur5_kinematics.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

struct Rig {
  ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  CameraModel camera = CameraModel::defaultCamera();
  ProtocolConfig protocol = ProtocolConfig::simulation();
  Workcell cell = Workcell::standard();
  EpisodeRunner runner{object, camera, protocol};
  EpisodeOptions options() const {
    EpisodeOptions o;
    o.recordTrajectory = true;
    o.carrier = simulatedUr5Carrier(object, cell);
    return o;
  }
};

TEST(Ur5Carrier, PbvsConvergesWithTheCameraWhereTheJointsPutIt) {
  Rig rig;
  PbvsController pbvs(0.4);
  const EpisodeSpec spec = EpisodeSampler(rig.object, rig.camera, rig.protocol, 1).episode(0);
  const EpisodeResult r = rig.runner.run(spec, pbvs, rig.options());
  ASSERT_TRUE(r.success) << reasonName(r.reason);
  const Ur5Kinematics ur5;
  for (const StepRecord& step : r.trajectory) {
    ASSERT_EQ(step.robotJoints.size(), 6);
    EXPECT_TRUE(rig.cell.cameraInObject(ur5.forward(step.robotJoints)).isApprox(step.oMc, 1e-9))
        << "step " << step.step;
  }
  // The ramps: the arm takes longer than the free camera on the same episode.
  PbvsController free(0.4);
  EpisodeOptions o;
  const EpisodeResult freeRun = rig.runner.run(spec, free, o);
  ASSERT_TRUE(freeRun.success);
  EXPECT_GT(r.steps, freeRun.steps);
}

TEST(Ur5Carrier, DrivingTheCameraIntoTheTagIsAProtectiveStopForCollision) {
  Rig rig;
  CameraCarrier carrier = simulatedUr5Carrier(rig.object, rig.cell);
  const EpisodeSpec spec = EpisodeSampler(rig.object, rig.camera, rig.protocol, 1).episode(2);
  Eigen::VectorXd joints;
  const std::optional<Pose> started = carrier.start(spec.oMc0, joints);
  ASSERT_TRUE(started);
  EXPECT_TRUE(started->isApprox(spec.oMc0, 1e-5));
  Twist forward = Twist::Zero();
  forward(2) = 0.15;  // along the optical axis, which looks at the tag
  bool collided = false;
  int steps = 0;
  while (carrier.move(forward, 0.1, joints, collided) && ++steps < 100) {
  }
  EXPECT_LT(steps, 100) << "never stopped";
  EXPECT_TRUE(collided);
  // A new episode starts from a cleared stop.
  EXPECT_TRUE(carrier.start(spec.oMc0, joints).has_value());
  EXPECT_TRUE(carrier.move(Twist::Zero(), 0.1, joints, collided).has_value());
}

TEST(Ur5Carrier, AStartOutOfReachEndsTheEpisodeAtOnce) {
  Rig rig;
  PbvsController pbvs(0.4);
  EpisodeSpec spec = EpisodeSampler(rig.object, rig.camera, rig.protocol, 1).episode(0);
  spec.oMc0.translation() += Eigen::Vector3d(0, 2.0, 0);  // 2 m beyond the object: the UR5 reaches 0.85 m
  const EpisodeResult r = rig.runner.run(spec, pbvs, rig.options());
  EXPECT_EQ(r.reason, EpisodeReason::OutOfWorkspace);
  EXPECT_EQ(r.steps, 0);
}

}  // namespace
}  // namespace hyperservo
