#pragma once
// Observers turn what the camera sees into keypoints (the paper's NO):
//
//   std::unique_ptr<Observer> o = makeObserver("apriltag", object, camera);
//   Observation seen = o->observe({&image, std::nullopt});
//   if (seen.found) controller.velocity({seen.pixels, ...});
//
// "gt" projects the object at the true camera pose (no image needed),
// "apriltag" detects the tag with libapriltag, "neural" (stage 2) reads a
// trained heatmap network.

#include "geometry/camera.h"
#include "geometry/se3.h"
#include "observe/observer_rules.h"
#include "render/image.h"
#include "scene/keypoint_visibility.h"
#include "scene/object_model.h"

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace hyperservo {

struct ObserverInput {
  const RgbImage* image = nullptr;  // the camera image, when there is one
  std::optional<Pose> oMc;          // the true camera pose, in simulation
  // The last keypoints found of this object in this camera's stream (a servo
  // loop's previous frames), a prior an observer may track from.
  std::optional<Eigen::VectorXd> previousPixels;
};

struct Observation {
  bool found = false;
  Eigen::VectorXd pixels;  // 2n, model keypoint order
  // n: Visible, or Occluded for a keypoint not seen in this frame that a
  // tracking observer placed where the others' view of the object puts it.
  std::vector<Visibility> states;
  std::string message;  // why nothing was found
};

class Observer {
 public:
  virtual ~Observer() = default;
  virtual std::string name() const = 0;
  virtual Observation observe(const ObserverInput& input) = 0;
};

// name: gt | apriltag | neural | unsupervised (both with modelFile). Throws InputError for an
// unknown name, or an object the observer cannot see (apriltag needs an
// apriltag appearance, neural a model for the object).
// `rules`: the neural observer's (ObserverRules); the others have none.
std::unique_ptr<Observer> makeObserver(const std::string& name, const ObjectModel& object, const CameraModel& camera,
                                       const std::string& modelFile = "", const ObserverRules& rules = ObserverRules());
std::vector<std::string> observerNames();
// Builds an observer by name, as makeObserver does (a page takes one, so a test can hand it a fake).
using ObserverFactory = std::function<std::unique_ptr<Observer>(
    const std::string& name, const ObjectModel& object, const CameraModel& camera, const std::string& modelFile)>;
ObserverFactory standardObserverFactory();

// Angle (degrees) between the line of sight to the object and its plane's
// normal (a planar object) or its z axis (any other): how steep a view is.
double viewAngleDeg(const ObjectModel& object, const Pose& cMo);

// Root-mean-square distance (px) between `pixels` and the object's keypoints
// reprojected at the pose PnP estimates from them: how far the detection is
// from any rigid view of the object. 0 for fewer than 4 keypoints (PnP has
// no redundancy to check), infinity where PnP fails.
double rigidReprojectionRmsPx(const CameraModel& camera, const ObjectModel& object, const Eigen::VectorXd& pixels);
// The same at a pose already estimated from `pixels` (object in camera),
// for callers that need the pose too; infinity where a keypoint is behind it.
double rigidReprojectionRmsPx(const CameraModel& camera, const ObjectModel& object, const Eigen::VectorXd& pixels,
                              const Pose& cMo);

}  // namespace hyperservo
