#pragma once
// Visual servo controllers behind one interface (ViSP's vpServo idea, with
// the per-episode set-up split from the per-step law so that a neural
// controller can prepare its low-level network once per desired pose).
//
//   auto controller = makeController("pbvs", {camera, object, /*lambda=*/0.4});
//   controller->setDesired(desiredObservation);
//   Twist v = clipTwist(controller->velocity(state), 0.15);

#include "geometry/camera.h"
#include "geometry/se3.h"
#include "scene/object_model.h"

#include <memory>
#include <string>
#include <vector>

namespace hyperservo {

// What a controller may read at the desired pose. Pixels are observations
// (possibly noisy); depths and poses come from the simulator or the robot.
struct DesiredObservation {
  Eigen::VectorXd sStar;  // desired keypoints, pixels (u1, v1, ...)
  Eigen::VectorXd ZStar;  // keypoint depths in the desired camera
  Pose oMd;               // desired camera pose in the object frame
};

// What a controller may read at each step.
struct ServoState {
  Eigen::VectorXd s;  // current keypoints, pixels
  Eigen::VectorXd Z;  // keypoint depths in the current camera
  Pose oMc;           // current camera pose in the object frame
};

struct ControllerContext {
  CameraModel camera;
  ObjectModel object;
  double lambda = 0.4;
  double velocityLimit = 0.15;  // used by the "-scaled" variants
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string name() const = 0;
  // Called once per episode, before the first velocity().
  virtual void setDesired(const DesiredObservation& desired) = 0;
  // Camera twist [v; w] in the current camera frame, before clipping.
  virtual Twist velocity(const ServoState& state) = 0;
};

// Names understood by makeController (the classical ones of this file).
// Each also exists with the suffix "-scaled" (kScaledSuffix): the same law
// with its whole twist scaled into the velocity limit (scaleTwist).
std::vector<std::string> classicalControllerNames();
inline constexpr const char* kScaledSuffix = "-scaled";
// True for a classical name, with or without the suffix.
bool isClassicalControllerName(const std::string& name);
// Throws InputError naming `field` unless `name` is a classical controller,
// the only kind that can label states as a teacher.
void checkTeacherName(const std::string& name, const std::string& field);
// Throws InputError for an unknown name.
std::unique_ptr<Controller> makeController(const std::string& name, const ControllerContext& context);

// Each component clipped to [-limit, limit] (the paper's velocity limit).
Twist clipTwist(const Twist& twist, double limit);
// The whole twist multiplied by min(1, limit / max |component|). Unlike
// per-component clipping this keeps the direction of the motion: when a
// large roll saturates w, the translation slows with it, so a law that
// compensates the rotation in v (pbvs-centroid) keeps the object in view.
Twist scaleTwist(const Twist& twist, double limit);

// The PBVS law on dMc (current camera in the desired camera frame):
// v = -λ dRc^T dtc, w = -λ θu(dRc). The paper's teacher.
Twist pbvsVelocity(const Pose& dMc, double lambda);

}  // namespace hyperservo
