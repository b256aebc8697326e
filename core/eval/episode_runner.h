#pragma once
// Runs one servo episode under the paper's protocol:
//
//   EpisodeRunner runner(object, camera, ProtocolConfig::simulation());
//   EpisodeResult r = runner.run(sampler.episode(3), *controller, {/*noisePx=*/0.0});
//   if (r.success) ...  // r.reason is Converged or PoseTolerance

#include "control/controller.h"
#include "control/step_record.h"
#include "robot/camera_carrier.h"
#include "scene/episode_sampler.h"
#include "scene/protocol.h"

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace hyperservo {

class CollisionScene;

// ObservationLost: an image observer found no object (images in the loop).
enum class EpisodeReason { Converged, PoseTolerance, MaxSteps, OutOfFov, OutOfWorkspace, Collision, ObservationLost };
const char* reasonName(EpisodeReason reason);
std::vector<EpisodeReason> allReasons();

struct EpisodeResult {
  int index = 0;
  bool success = false;
  EpisodeReason reason = EpisodeReason::MaxSteps;
  int steps = 0;       // control steps executed
  double reRad = 0.0;  // θ of dRc at the end
  double teCm = 0.0;   // |dtc| at the end
  Pose oMd, oMc0, oMcFinal;
  double controllerSeconds = 0.0;  // time spent inside Controller::velocity
  int controllerCalls = 0;
  std::vector<StepRecord> trajectory;  // filled when recording
};

// What the controller sees at a camera pose: observed pixels (2n), or
// nullopt when the observer finds nothing. Replaces the projection (and
// noisePx) when set, e.g. render -> observer. `previous`: the last pixels
// found in this episode's current images (none for the desired image and
// the first frame), for an observer that tracks.
using KeypointSource =
    std::function<std::optional<Eigen::VectorXd>(const Pose& oMc, const std::optional<Eigen::VectorXd>& previous)>;

struct EpisodeOptions {
  double noisePx = 0.0;  // σ of Gaussian pixel noise on observed keypoints
  bool recordTrajectory = false;
  KeypointSource observe;
  // The desired image's keypoints, where they are found differently from a
  // frame's (e.g. the desired image is kept to register frames against);
  // `observe` when not set.
  KeypointSource observeDesired;
  // Consecutive frames without the object on which the controller acts on the
  // last observation before the episode fails as observation_lost.
  int lostFramesAllowed = 5;
  // Unset: the free camera. A robot's stop ends the episode as collision when
  // it hit the table or object, else as out_of_workspace (out of its reach).
  std::optional<CameraCarrier> carrier;
  // With recordTrajectory: each step as it is recorded, on the running
  // thread (a live view of the episode).
  std::function<void(const StepRecord&)> onStep;
};

// Rotation (θ of dRc, rad) and translation (|dtc|, cm) error of a camera pose
// to the desired one: the protocol's RE and TE.
struct PoseError {
  double reRad = 0.0;
  double teCm = 0.0;
};
PoseError poseError(const Pose& oMd, const Pose& oMc);

class EpisodeRunner {
 public:
  EpisodeRunner(ObjectModel object, CameraModel camera, ProtocolConfig protocol);
  EpisodeResult run(const EpisodeSpec& spec, Controller& controller, const EpisodeOptions& options) const;

  // Sum over keypoints of |u - u*| + |v - v*| (the paper's δf test).
  static double keypointError(const Eigen::VectorXd& keypoints, const Eigen::VectorXd& sStar);

 private:
  // Why the episode ends at this pose before acting, by the protocol's rules (nullopt: it goes on).
  std::optional<EpisodeReason> stopAt(const EpisodeSpec& spec, const Pose& oMc, const Projection& current,
                                      const Eigen::VectorXd& sStar, int step) const;
  // One step's move of the camera (free, or by the carrier), and why that ends the episode.
  std::optional<EpisodeReason> move(CollisionScene& scene, const Twist& twist, Eigen::VectorXd& joints,
                                    const EpisodeOptions& options) const;

  ObjectModel object_;
  CameraModel camera_;
  ProtocolConfig protocol_;
  std::vector<Eigen::Vector3d> points_;
};

}  // namespace hyperservo
