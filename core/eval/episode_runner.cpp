#include "eval/episode_runner.h"

#include "scene/collision_scene.h"
#include "util/stage_clock.h"

#include <optional>

namespace hyperservo {

const char* reasonName(EpisodeReason reason) {
  switch (reason) {
    case EpisodeReason::Converged:
      return "converged";
    case EpisodeReason::PoseTolerance:
      return "pose_tolerance";
    case EpisodeReason::MaxSteps:
      return "max_steps";
    case EpisodeReason::OutOfFov:
      return "out_of_fov";
    case EpisodeReason::OutOfWorkspace:
      return "out_of_workspace";
    case EpisodeReason::Collision:
      return "collision";
    case EpisodeReason::ObservationLost:
      return "observation_lost";
  }
  return "unknown";
}

std::vector<EpisodeReason> allReasons() {
  return {EpisodeReason::Converged,      EpisodeReason::PoseTolerance,  EpisodeReason::MaxSteps,
          EpisodeReason::OutOfFov,       EpisodeReason::OutOfWorkspace, EpisodeReason::Collision,
          EpisodeReason::ObservationLost};
}

EpisodeRunner::EpisodeRunner(ObjectModel object, CameraModel camera, ProtocolConfig protocol)
    : object_(std::move(object)), camera_(camera), protocol_(protocol), points_(object_.points()) {}

PoseError poseError(const Pose& oMd, const Pose& oMc) {
  const Pose dMc = oMd.inverse() * oMc;
  return {rotationAngle(dMc), dMc.translation().norm() * 100.0};
}

double EpisodeRunner::keypointError(const Eigen::VectorXd& keypoints, const Eigen::VectorXd& sStar) {
  return keypointErrorPx(keypoints, sStar);
}

namespace {

// The protocol's pixel noise on the true projections (none at noisePx 0).
struct NoisyPixels {
  double noisePx;
  SeededRandom noise;
  Eigen::VectorXd operator()(const Eigen::VectorXd& pixels) {
    Eigen::VectorXd observed = pixels;
    if (noisePx > 0.0) {
      for (Eigen::Index i = 0; i < observed.size(); ++i) observed(i) += noisePx * noise.gaussian();
    }
    return observed;
  }
};

void finishEpisode(EpisodeResult& result, EpisodeReason reason, int steps, const Pose& oMcFinal) {
  result.reason = reason;
  result.success = reason == EpisodeReason::Converged || reason == EpisodeReason::PoseTolerance;
  result.steps = steps;
  result.oMcFinal = oMcFinal;
  const PoseError error = poseError(result.oMd, oMcFinal);
  result.reRad = error.reRad;
  result.teCm = error.teCm;
}

}  // namespace

std::optional<EpisodeReason> EpisodeRunner::stopAt(const EpisodeSpec& spec, const Pose& oMc, const Projection& current,
                                                   const Eigen::VectorXd& sStar, int step) const {
  if (!current.allInImage) return EpisodeReason::OutOfFov;
  if (!protocol_.convergeOnObserved && keypointError(current.pixels, sStar) <= protocol_.keypointTolerancePx) {
    return EpisodeReason::Converged;
  }
  if (step < protocol_.maxSteps) return std::nullopt;
  const Pose dMc = spec.oMd.inverse() * oMc;
  const bool withinPose = rotationAngle(dMc) < protocol_.rotationToleranceRad &&
                          dMc.translation().norm() * 100.0 < protocol_.translationToleranceCm;
  return withinPose ? EpisodeReason::PoseTolerance : EpisodeReason::MaxSteps;
}

std::optional<EpisodeReason> EpisodeRunner::move(CollisionScene& scene, const Twist& twist, Eigen::VectorXd& joints,
                                                 const EpisodeOptions& options) const {
  if (options.carrier) {
    bool collided = false;
    const std::optional<Pose> moved = options.carrier->move(twist, protocol_.stepSeconds, joints, collided);
    // The robot stopped where it was.
    if (!moved) return collided ? EpisodeReason::Collision : EpisodeReason::OutOfWorkspace;
    scene.setCameraPose(*moved);
  } else {
    scene.integrate(twist, protocol_.stepSeconds);
  }
  if (!protocol_.insideWorkspace(scene.cameraPose().translation())) return EpisodeReason::OutOfWorkspace;
  if (scene.cameraInCollision()) return EpisodeReason::Collision;
  return std::nullopt;
}

EpisodeResult EpisodeRunner::run(const EpisodeSpec& spec, Controller& controller, const EpisodeOptions& options) const {
  EpisodeResult result;
  result.index = spec.index;
  result.oMd = spec.oMd;
  result.oMc0 = spec.oMc0;
  NoisyPixels observeTruth{options.noisePx, SeededRandom(spec.noiseSeed)};

  const Projection desired = projectPoints(camera_, spec.oMd, points_);
  DesiredObservation desiredObservation{desired.pixels, desired.depths, spec.oMd};
  if (options.observe) {
    const KeypointSource& observeDesired = options.observeDesired ? options.observeDesired : options.observe;
    const std::optional<Eigen::VectorXd> seen = observeDesired(spec.oMd, std::nullopt);
    if (!seen) {
      // The desired image shows no object: nothing to servo to.
      finishEpisode(result, EpisodeReason::ObservationLost, 0, spec.oMc0);
      return result;
    }
    desiredObservation.sStar = *seen;
  } else {
    desiredObservation.sStar = observeTruth(desired.pixels);
  }
  controller.setDesired(desiredObservation);

  CollisionScene scene(object_, protocol_.cameraRadius);
  scene.setCameraPose(spec.oMc0);
  std::optional<Eigen::VectorXd> lastSeen;
  int lost = 0;
  int step = 0;
  std::optional<EpisodeReason> stopReason;  // set by the physical checks after a move
  Eigen::VectorXd joints;
  if (options.carrier) {
    const std::optional<Pose> reached = options.carrier->start(spec.oMc0, joints);
    if (reached)
      scene.setCameraPose(*reached);
    else
      stopReason = EpisodeReason::OutOfWorkspace;
  }
  for (;;) {
    const Pose& oMc = scene.cameraPose();
    const Projection current = projectPoints(camera_, oMc, points_);
    if (!stopReason) stopReason = stopAt(spec, oMc, current, desired.pixels, step);

    StepRecord record;
    if (options.recordTrajectory) {
      record.step = step;
      record.oMc = oMc;
      record.s = current.pixels;
      record.sStar = desired.pixels;
      record.sObserved = current.pixels;
      record.sStarObserved = desiredObservation.sStar;
      record.Z = current.depths;
      record.ZStar = desired.depths;
      record.robotJoints = joints;
    }
    // A recorded step, also to whoever watches the episode live.
    auto keep = [&] {
      if (!options.recordTrajectory) return;
      result.trajectory.push_back(record);
      if (options.onStep) options.onStep(record);
    };
    if (stopReason) {
      keep();
      break;
    }

    std::optional<Eigen::VectorXd> seen =
        options.observe ? options.observe(oMc, lastSeen) : observeTruth(current.pixels);
    if (seen) {
      lastSeen = seen;
      lost = 0;
      if (protocol_.convergeOnObserved &&
          keypointError(*seen, desiredObservation.sStar) <= protocol_.keypointTolerancePx) {
        stopReason = EpisodeReason::Converged;
        record.sObserved = *seen;
        keep();
        break;
      }
    } else if (lastSeen && ++lost <= options.lostFramesAllowed) {
      seen = lastSeen;  // a missed frame: act on the last observation, as a tracker would
    } else {
      stopReason = EpisodeReason::ObservationLost;
      keep();
      break;
    }
    const ServoState state{*seen, current.depths, oMc};
    const Stopwatch controllerTime;
    const Twist raw = [&] {
      const StageTimer timer("controller");
      return controller.velocity(state);
    }();
    result.controllerSeconds += controllerTime.seconds();
    ++result.controllerCalls;
    // A non-finite command (a diverging network) stops the camera.
    const Twist twist = raw.allFinite() ? clipTwist(raw, protocol_.velocityLimit) : Twist::Zero();
    record.sObserved = state.s;
    record.v = twist;
    record.hasCommand = true;
    keep();
    ++step;
    stopReason = move(scene, twist, joints, options);
  }
  finishEpisode(result, *stopReason, step, scene.cameraPose());
  return result;
}

}  // namespace hyperservo
