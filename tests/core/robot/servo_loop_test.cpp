// A whole servo episode: simulated camera image -> observer -> controller ->
// UR driver -> emulator, at 10 Hz.
#include "robot/servo_loop.h"

#include "control/controller.h"
#include "eval/episode_runner.h"
#include "observe/desired_registration.h"
#include "observe/observer.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "robot/camera_source.h"
#include "robot/ur_driver.h"
#include "robot/ur_emulator.h"
#include "robot/workcell.h"

#include <gtest/gtest.h>

#include <iostream>
#include <memory>
#include <optional>
#include <vector>

namespace hyperservo {
namespace {

struct Rig {
  ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  CameraModel camera = CameraModel::defaultCamera();
  Workcell cell = Workcell::standard();
  Pose oMd = lookAt(Eigen::Vector3d(0.01, -0.005, 0.16), Eigen::Vector3d::Zero(), 0.2);
  Pose oMc0 = lookAt(Eigen::Vector3d(0.03, 0.01, 0.19), Eigen::Vector3d::Zero(), 0.35);

  UrEmulatorOptions emulatorOptions() const {
    UrEmulatorOptions o;
    o.rtdePort = o.scriptPort = o.dashboardPort = 0;
    o.arm = SimulatedUr5Options::inWorkcell(cell, object);
    return o;
  }
  UrDriverOptions driverFor(const UrEmulator& emulator) const {
    UrDriverOptions d;
    d.rtdePort = emulator.rtdePort();
    d.scriptPort = emulator.scriptPort();
    d.eMc = cell.eMc;
    // These tests are about the loop, not the stale-state stop (robot_test's):
    // a loaded machine can hold the emulator's stream for more than 0.1 s.
    d.limits.staleStateAfter = 2.0;
    return d;
  }
};

// An observer that records what each frame was given and what it found.
class RecordingObserver : public Observer {
 public:
  explicit RecordingObserver(std::unique_ptr<Observer> inner) : inner_(std::move(inner)) {}
  std::string name() const override { return inner_->name(); }
  Observation observe(const ObserverInput& input) override {
    priors.push_back(input.previousPixels);
    Observation seen = inner_->observe(input);
    found.push_back(seen.found ? std::optional<Eigen::VectorXd>(seen.pixels) : std::nullopt);
    return seen;
  }
  std::vector<std::optional<Eigen::VectorXd>> priors, found;

 private:
  std::unique_ptr<Observer> inner_;
};

TEST(ServoLoop, AnEpisodeThroughTheEmulatorConverges) {
  Rig rig;
  UrEmulator emulator(rig.emulatorOptions());
  ASSERT_TRUE(emulator.arm().moveFlangeTo(rig.cell.flangeFor(rig.oMc0)));
  UrDriver robot(rig.driverFor(emulator));
  robot.connect();
  auto camera = makeCameraSource("sim", rig.camera,
                                 SimulatedCameraSetup{&robot, rig.object, rig.cell, SceneStyle{SceneKind::Lab, 1, {}}});
  RecordingObserver observer(makeObserver("apriltag", rig.object, rig.camera));
  auto controller = makeController("pbvs-pnp", {rig.camera, rig.object, 1.0});  // reads the detections
  ServoLoop loop(robot, *camera, observer, *controller, rig.object, rig.camera);
  const ServoLoopResult r = loop.run(desiredFromPose(rig.object, rig.camera, rig.oMd), ServoLoopOptions{});
  EXPECT_TRUE(r.converged) << r.endReason << ": " << r.message;
  EXPECT_GT(r.steps, 5);
  // Each frame is given the keypoints last found, a tracking observer's prior.
  ASSERT_GT(observer.priors.size(), 5u);
  EXPECT_FALSE(observer.priors[0]);
  std::optional<Eigen::VectorXd> last;
  for (std::size_t i = 0; i < observer.priors.size(); ++i) {
    EXPECT_EQ(observer.priors[i].has_value(), last.has_value()) << i;
    if (observer.priors[i] && last) EXPECT_TRUE(observer.priors[i]->isApprox(*last)) << i;
    if (observer.found[i]) last = observer.found[i];
  }
  const Pose oMcFinal = rig.cell.cameraInObject(emulator.arm().state().bMe);
  const PoseError error = poseError(rig.oMd, oMcFinal);
  EXPECT_LT(error.teCm, 1.0);
  EXPECT_LT(error.reRad, 0.05);
  EXPECT_LT(r.latencyMeanMs, 100.0);
}

// An observer with a fixed error of a few pixels on some keypoints.
class BiasedObserver : public Observer {
 public:
  BiasedObserver(std::unique_ptr<Observer> inner, Eigen::VectorXd bias)
      : inner_(std::move(inner)), bias_(std::move(bias)) {}
  std::string name() const override { return inner_->name(); }
  Observation observe(const ObserverInput& input) override {
    Observation seen = inner_->observe(input);
    if (seen.found) seen.pixels += bias_;
    return seen;
  }

 private:
  std::unique_ptr<Observer> inner_;
  Eigen::VectorXd bias_;
};

// IBVS on the keypoints, converged at 2 px (L1) of observed error: where the camera ends.
struct KeypointServoRun {
  ServoLoopResult result;
  double trueKeypointErrorPx = 0.0;  // L1 over the 8 coordinates, at the final pose
};

KeypointServoRun servoOnBiasedKeypoints(const Rig& rig, bool registerToDesired, int maxSteps) {
  const SceneStyle style{SceneKind::Lab, 1, {}};
  Renderer renderer(rig.camera);
  renderer.setScene(buildScene(rig.object, style));
  const RgbImage desiredImage = renderer.render(rig.oMd);
  const Eigen::VectorXd truth = projectPoints(rig.camera, rig.oMd, rig.object.points()).pixels;
  Eigen::VectorXd desiredBias(8), frameBias(8);
  desiredBias << 3.0, -2.0, 0.0, 0.0, -1.5, 2.5, 0.0, 1.0;
  frameBias << -2.0, 0.0, 1.0, 3.0, 0.0, -2.5, 2.0, 0.0;
  DesiredObservation desired = desiredFromPose(rig.object, rig.camera, rig.oMd);
  desired.sStar = truth + desiredBias;  // what a biased observer found in the desired image
  DesiredImageRegistration registration(rig.camera, rig.object);
  registration.setDesired(desiredImage, desired.sStar);

  UrEmulator emulator(rig.emulatorOptions());
  EXPECT_TRUE(emulator.arm().moveFlangeTo(rig.cell.flangeFor(rig.oMc0)));
  UrDriver robot(rig.driverFor(emulator));
  robot.connect();
  auto camera = makeCameraSource("sim", rig.camera, SimulatedCameraSetup{&robot, rig.object, rig.cell, style});
  BiasedObserver observer(makeObserver("apriltag", rig.object, rig.camera), frameBias);
  auto controller = makeController("ibvs-mean", {rig.camera, rig.object, 1.0});
  ServoLoop loop(robot, *camera, observer, *controller, rig.object, rig.camera);
  if (registerToDesired) loop.setDesiredRegistration(&registration);
  ServoLoopOptions options;
  options.keypointTolerancePx = 2.0;
  options.maxSteps = maxSteps;
  KeypointServoRun run;
  run.result = loop.run(desired, options);
  const Pose oMcFinal = rig.cell.cameraInObject(emulator.arm().state().bMe);
  run.trueKeypointErrorPx = (projectPoints(rig.camera, oMcFinal, rig.object.points()).pixels - truth).cwiseAbs().sum();
  return run;
}

TEST(ServoLoop, FramesRegisteredAgainstTheDesiredImageEndAtTheTrueGoalDespiteTheObserversBias) {
  Rig rig;
  const KeypointServoRun registered = servoOnBiasedKeypoints(rig, true, 600);
  EXPECT_TRUE(registered.result.converged) << registered.result.endReason << ": " << registered.result.message;
  EXPECT_LT(registered.trueKeypointErrorPx, 4.0);
  // The same loop without registration settles (IBVS at λ = 1 and 10 Hz: 8
  // time constants in 80 steps) where the two biases balance, short of the
  // observed 2 px and away from the goal.
  const KeypointServoRun observed = servoOnBiasedKeypoints(rig, false, 80);
  EXPECT_FALSE(observed.result.converged);
  EXPECT_GT(observed.trueKeypointErrorPx, 12.0);
  std::cout << "true keypoint error at the end (L1): registered " << registered.trueKeypointErrorPx << " px in "
            << registered.result.steps << " steps; observer's keypoints alone " << observed.trueKeypointErrorPx
            << " px\n";
}

TEST(ServoLoop, ADroppedConnectionEndsTheLoopWithAClearError) {
  Rig rig;
  UrEmulatorOptions e = rig.emulatorOptions();
  e.dropAfterSeconds = 0.8;
  UrEmulator emulator(e);
  ASSERT_TRUE(emulator.arm().moveFlangeTo(rig.cell.flangeFor(rig.oMc0)));
  UrDriverOptions d = rig.driverFor(emulator);
  d.reconnectInterval = 5.0;  // stays down for the rest of the test
  UrDriver robot(d);
  robot.connect();
  auto camera = makeCameraSource(
      "sim", rig.camera, SimulatedCameraSetup{&robot, rig.object, rig.cell, SceneStyle{SceneKind::Plain, 0, {}}});
  auto observer = makeObserver("gt", rig.object, rig.camera);
  auto controller = makeController("pbvs", {rig.camera, rig.object, 0.2});
  ServoLoop loop(robot, *camera, *observer, *controller, rig.object, rig.camera);
  const ServoLoopResult r = loop.run(desiredFromPose(rig.object, rig.camera, rig.oMd), ServoLoopOptions{});
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.endReason, "robot");
  EXPECT_NE(r.message.find("connection lost"), std::string::npos) << r.message;
  // The controller side is gone: the last speedl runs out (0.2 s) and the arm
  // ramps down from at most 0.15 m/s at 0.5 m/s^2 (0.3 s).
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_LT(emulator.arm().state().tcpSpeed.norm(), 1e-9);
}

}  // namespace
}  // namespace hyperservo
