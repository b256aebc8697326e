#include "eval/episode_runner.h"

#include "scene/collision_scene.h"
#include "util/stage_clock.h"

#include <chrono>
#include <optional>

namespace hyperservo {

const char* reasonName(EpisodeReason reason) {
  switch (reason) {
    case EpisodeReason::Converged: return "converged";
    case EpisodeReason::PoseTolerance: return "pose_tolerance";
    case EpisodeReason::MaxSteps: return "max_steps";
    case EpisodeReason::OutOfFov: return "out_of_fov";
    case EpisodeReason::OutOfWorkspace: return "out_of_workspace";
    case EpisodeReason::Collision: return "collision";
    case EpisodeReason::ObservationLost: return "observation_lost";
  }
  return "unknown";
}

std::vector<EpisodeReason> allReasons() {
  return {EpisodeReason::Converged,  EpisodeReason::PoseTolerance,  EpisodeReason::MaxSteps,
          EpisodeReason::OutOfFov,   EpisodeReason::OutOfWorkspace, EpisodeReason::Collision,
          EpisodeReason::ObservationLost};
}

EpisodeRunner::EpisodeRunner(ObjectModel object, CameraModel camera, ProtocolConfig protocol)
    : object_(std::move(object)),
      camera_(camera),
      protocol_(protocol),
      points_(object_.points()) {}

PoseError poseError(const Pose& oMd, const Pose& oMc) {
  const Pose dMc = oMd.inverse() * oMc;
  return {rotationAngle(dMc), dMc.translation().norm() * 100.0};
}

double EpisodeRunner::keypointError(const Eigen::VectorXd& s, const Eigen::VectorXd& sStar) { return keypointErrorPx(s, sStar); }

EpisodeResult EpisodeRunner::run(const EpisodeSpec& spec, Controller& controller,
                                 const EpisodeOptions& options) const {
  EpisodeResult result;
  result.index = spec.index;
  result.oMd = spec.oMd;
  result.oMc0 = spec.oMc0;

  SeededRandom noise(spec.noiseSeed);
  auto observe = [&](const Eigen::VectorXd& pixels) {
    Eigen::VectorXd observed = pixels;
    if (options.noisePx > 0.0) {
      for (Eigen::Index i = 0; i < observed.size(); ++i) observed(i) += options.noisePx * noise.gaussian();
    }
    return observed;
  };

  const Projection desired = projectPoints(camera_, spec.oMd, points_);
  DesiredObservation desiredObservation{desired.pixels, desired.depths, spec.oMd};
  if (options.observe) {
    const KeypointSource& observeDesired = options.observeDesired ? options.observeDesired : options.observe;
    const std::optional<Eigen::VectorXd> seen = observeDesired(spec.oMd, std::nullopt);
    if (!seen) {
      // The desired image shows no object: nothing to servo to.
      result.reason = EpisodeReason::ObservationLost;
      result.oMcFinal = spec.oMc0;
      const PoseError error = poseError(spec.oMd, spec.oMc0);
      result.reRad = error.reRad, result.teCm = error.teCm;
      return result;
    }
    desiredObservation.sStar = *seen;
  } else {
    desiredObservation.sStar = observe(desired.pixels);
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
    if (reached) scene.setCameraPose(*reached);
    else stopReason = EpisodeReason::OutOfWorkspace;
  }
  for (;;) {
    const Pose& oMc = scene.cameraPose();
    const Projection current = projectPoints(camera_, oMc, points_);
    if (!stopReason) {
      if (!current.allInImage) {
        stopReason = EpisodeReason::OutOfFov;
      } else if (!protocol_.convergeOnObserved &&
                 keypointError(current.pixels, desired.pixels) <= protocol_.keypointTolerancePx) {
        stopReason = EpisodeReason::Converged;
      } else if (step >= protocol_.maxSteps) {
        const Pose dMc = spec.oMd.inverse() * oMc;
        const bool withinPose = rotationAngle(dMc) < protocol_.rotationToleranceRad &&
                                dMc.translation().norm() * 100.0 < protocol_.translationToleranceCm;
        stopReason = withinPose ? EpisodeReason::PoseTolerance : EpisodeReason::MaxSteps;
      }
    }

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
      result.trajectory.push_back(record);
      if (options.onStep) options.onStep(record);
    };
    if (stopReason) {
      if (options.recordTrajectory) keep();
      break;
    }

    std::optional<Eigen::VectorXd> seen = options.observe ? options.observe(oMc, lastSeen) : observe(current.pixels);
    if (seen) {
      lastSeen = seen;
      lost = 0;
      if (protocol_.convergeOnObserved &&
          keypointError(*seen, desiredObservation.sStar) <= protocol_.keypointTolerancePx) {
        stopReason = EpisodeReason::Converged;
        if (options.recordTrajectory) {
          record.sObserved = *seen;
          keep();
        }
        break;
      }
    } else if (lastSeen && ++lost <= options.lostFramesAllowed) {
      seen = lastSeen;  // a missed frame: act on the last observation, as a tracker would
    } else {
      stopReason = EpisodeReason::ObservationLost;
      if (options.recordTrajectory) keep();
      break;
    }
    const ServoState state{*seen, current.depths, oMc};
    const auto start = std::chrono::steady_clock::now();
    const Twist raw = [&] {
      const StageTimer timer("controller");
      return controller.velocity(state);
    }();
    result.controllerSeconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ++result.controllerCalls;
    // A non-finite command (a diverging network) stops the camera.
    const Twist v = raw.allFinite() ? clipTwist(raw, protocol_.velocityLimit) : Twist::Zero();
    if (options.recordTrajectory) {
      record.sObserved = state.s;
      record.v = v;
      record.hasCommand = true;
      keep();
    }

    ++step;
    if (options.carrier) {
      bool collided = false;
      const std::optional<Pose> moved = options.carrier->move(v, protocol_.stepSeconds, joints, collided);
      if (!moved) {
        stopReason = collided ? EpisodeReason::Collision : EpisodeReason::OutOfWorkspace;
        continue;  // the robot stopped where it was
      }
      scene.setCameraPose(*moved);
    } else {
      scene.integrate(v, protocol_.stepSeconds);
    }
    if (!protocol_.insideWorkspace(scene.cameraPose().translation())) {
      stopReason = EpisodeReason::OutOfWorkspace;
    } else if (scene.cameraInCollision()) {
      stopReason = EpisodeReason::Collision;
    }
  }

  result.reason = *stopReason;
  result.success = result.reason == EpisodeReason::Converged ||
                   result.reason == EpisodeReason::PoseTolerance;
  result.steps = step;
  result.oMcFinal = scene.cameraPose();
  const PoseError error = poseError(spec.oMd, result.oMcFinal);
  result.reRad = error.reRad;
  result.teCm = error.teCm;
  return result;
}

}  // namespace hyperservo
