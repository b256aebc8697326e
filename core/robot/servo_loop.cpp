#include "robot/servo_loop.h"

#include "observe/desired_registration.h"
#include "observe/observer.h"
#include "robot/camera_source.h"
#include "robot/robot.h"
#include "scene/object_pose.h"
#include "util/errors.h"
#include "util/stage_clock.h"

#include <chrono>
#include <cmath>
#include <thread>

namespace hyperservo {

using Clock = std::chrono::steady_clock;

namespace {

// Pixels and depths of the object's keypoints seen from oMc.
void project(const ObjectModel& object, const CameraModel& camera, const Pose& oMc, Eigen::VectorXd& keypoints,
             Eigen::VectorXd& depths) {
  const std::size_t count = object.size();
  keypoints.resize(2 * static_cast<Eigen::Index>(count));
  depths.resize(static_cast<Eigen::Index>(count));
  const Pose cMo = oMc.inverse();
  for (std::size_t k = 0; k < count; ++k) {
    const Eigen::Vector3d cP = cMo * object.keypoints[k].position;
    const auto uv = camera.project(cP);
    keypoints(2 * k) = uv ? uv->x() : std::nan("");
    keypoints(2 * k + 1) = uv ? uv->y() : std::nan("");
    depths(static_cast<Eigen::Index>(k)) = cP.z();
  }
}

}  // namespace

DesiredObservation desiredFromPose(const ObjectModel& object, const CameraModel& camera, const Pose& oMd) {
  DesiredObservation desired;
  desired.oMd = oMd;
  project(object, camera, oMd, desired.sStar, desired.ZStar);
  return desired;
}

DesiredObservation desiredFromImage(const ObjectModel& object, const CameraModel& camera, Observer& observer,
                                    const RgbImage& image, const std::string& source) {
  const Observation seen = observer.observe({&image, std::nullopt});
  if (!seen.found) throw InputError(source + ": the object is not found in the desired image (" + seen.message + ")");
  const std::optional<Pose> oMd = estimateObjectPose(camera, object, seen.pixels);
  if (!oMd) throw InputError(source + ": PnP found no pose for the desired keypoints");
  DesiredObservation desired = desiredFromPose(object, camera, *oMd);
  desired.sStar = seen.pixels;
  return desired;
}

ServoLoop::ServoLoop(Robot& robot, CameraSource& camera, Observer& observer, Controller& controller, ObjectModel object,
                     CameraModel cameraModel)
    : robot_(robot),
      camera_(camera),
      observer_(observer),
      controller_(controller),
      object_(std::move(object)),
      cameraModel_(std::move(cameraModel)) {}

ServoLoopResult ServoLoop::run(const DesiredObservation& desired, const ServoLoopOptions& options,
                               const std::function<bool(const StepRecord&)>& onStep,
                               const std::atomic<bool>* interrupt) {
  ServoLoopResult result;
  controller_.setDesired(desired);
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / options.rateHz));
  const Stopwatch wall;
  auto next = Clock::now();
  double latencySum = 0.0;
  int lost = 0;
  std::optional<Eigen::VectorXd> lastFound;  // a tracking observer's prior
  auto finish = [&](const std::string& reason, const std::string& message) {
    result.endReason = reason;
    result.message = message;
  };
  for (int step = 0;; ++step) {
    if (interrupt && interrupt->load()) {
      robot_.stop();
      finish("interrupted", "stopped by the user");
      break;
    }
    if (step >= options.maxSteps) {
      finish("max_steps", std::to_string(options.maxSteps) + " steps without converging");
      break;
    }
    std::optional<RgbImage> image = camera_.grab();
    const auto imageIn = Clock::now();
    if (!image) {
      finish("camera_ended", camera_.name() + ": no more frames");
      break;
    }
    if (onFrame_) onFrame_(*image);
    const std::optional<Pose> truth = camera_.lastTruePose();
    Observation seen = observer_.observe({&*image, truth, lastFound});
    if (registration_) {
      // A frame the observer missed can be registered from the last frame's keypoints.
      if (const auto keypoints = registration_->frameKeypoints(*image, seen, lastFound)) {
        seen.found = true;
        seen.pixels = keypoints->pixels;
      }
    }
    StepRecord record;
    record.step = step;
    record.sStar = desired.sStar;
    record.ZStar = desired.ZStar;
    record.sStarObserved = desired.sStar;
    if (!seen.found) {
      robot_.halt();
      if (++lost > options.lostFramesAllowed) {
        finish("observation_lost", observer_.name() + ": " + seen.message);
        break;
      }
      std::this_thread::sleep_until(next += period);
      continue;
    }
    lost = 0;
    lastFound = seen.pixels;
    ServoState state;
    state.s = seen.pixels;
    std::optional<Pose> oMc = truth;
    if (!oMc) oMc = estimateObjectPose(cameraModel_, object_, seen.pixels);
    if (oMc) {
      Eigen::VectorXd projected;
      project(object_, cameraModel_, *oMc, projected, state.Z);
      state.oMc = *oMc;
      record.oMc = *oMc;
      record.s = truth ? projected : seen.pixels;
      record.Z = state.Z;
    } else {
      record.s = seen.pixels;
    }
    record.sObserved = seen.pixels;
    const bool converged = keypointErrorPx(seen.pixels, desired.sStar) <= options.keypointTolerancePx;
    if (converged) {
      robot_.halt();
      result.trajectory.push_back(record);
      if (onStep) onStep(record);
      result.converged = true;
      finish("converged", "");
      break;
    }
    const Twist twist = clipTwist(controller_.velocity(state), options.velocityLimit);
    const CommandOutcome sent = robot_.sendCameraTwist(twist);
    const double latencyMs = std::chrono::duration<double, std::milli>(Clock::now() - imageIn).count();
    latencySum += latencyMs;
    result.latencyMaxMs = std::max(result.latencyMaxMs, latencyMs);
    record.v = twist;
    record.hasCommand = sent.sent;
    result.trajectory.push_back(record);
    result.steps = step + 1;
    if (onStep && !onStep(record)) {
      robot_.halt();
      finish("interrupted", "stopped by the caller");
      break;
    }
    if (!sent.sent) {
      finish("robot", robot_.name() + ": " + sent.reason);
      break;
    }
    next += period;
    if (Clock::now() > next + period) next = Clock::now();  // an overrun: do not try to catch up
    std::this_thread::sleep_until(next);
  }
  robot_.halt();
  result.wallSeconds = wall.seconds();
  const int commanded = std::max(1, result.steps);
  result.latencyMeanMs = latencySum / commanded;
  result.periodMeanMs = 1000.0 * result.wallSeconds / std::max<std::size_t>(1, result.trajectory.size());
  return result;
}

}  // namespace hyperservo
