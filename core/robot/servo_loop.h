#pragma once
// The live servo loop: image -> observer -> controller -> robot, at a fixed
// rate (the paper's 10 Hz), logged as `eval --trajectories` steps.
//
//   ServoLoop loop(robot, camera, observer, controller, {object, cameraModel});
//   ServoLoopResult r = loop.run(desired, options, onStep, &stopFlag);
//   if (!r.converged) std::cerr << r.endReason << ": " << r.message;
//
// The pose a controller reads (PBVS, the teacher) is the truth when the
// camera is simulated, else the PnP estimate from the observed keypoints, as
// on a real robot.

#include "control/controller.h"
#include "control/step_record.h"
#include "geometry/camera.h"
#include "render/image.h"
#include "scene/object_model.h"

#include <atomic>
#include <functional>
#include <string>
#include <vector>

namespace hyperservo {

class Robot;
class CameraSource;
class Observer;
class DesiredImageRegistration;

struct ServoLoopOptions {
  double rateHz = 10.0;
  int maxSteps = 600;
  double keypointTolerancePx = 10.0;  // δf: converged when the observed error is below
  double velocityLimit = 0.15;
  int lostFramesAllowed = 5;  // consecutive frames without the object before giving up
};

struct ServoLoopResult {
  bool converged = false;
  // converged | max_steps | observation_lost | robot | camera_ended | interrupted
  std::string endReason;
  std::string message;  // what the robot or camera said, when they ended it
  int steps = 0;
  std::vector<StepRecord> trajectory;
  double latencyMeanMs = 0.0, latencyMaxMs = 0.0;  // image in -> command out
  double periodMeanMs = 0.0;                       // achieved loop period
  double wallSeconds = 0.0;
};

// Desired keypoints from a desired camera pose (projection) or from a
// desired image (the observer, then PnP for the pose and depths).
DesiredObservation desiredFromPose(const ObjectModel& object, const CameraModel& camera, const Pose& oMd);
// The observer's keypoints in the desired image are s*; PnP on them gives the
// desired pose and depths. Throws InputError naming `source` (the image's
// file or "the captured desired view") when the object is not found there or
// PnP finds no pose.
DesiredObservation desiredFromImage(const ObjectModel& object, const CameraModel& camera, Observer& observer,
                                    const RgbImage& image, const std::string& source);

class ServoLoop {
 public:
  ServoLoop(Robot& robot, CameraSource& camera, Observer& observer, Controller& controller, ObjectModel object,
            CameraModel cameraModel);
  // onStep returns false to stop. The robot is halted when the loop ends
  // (stop() latched when interrupted).
  // Called with every camera frame, before it is observed (a live view).
  void setFrameCallback(std::function<void(const RgbImage&)> onFrame) { onFrame_ = std::move(onFrame); }
  // Each frame's keypoints registered against the desired image where they
  // can be (DesiredImageRegistration, set up with the desired image); the
  // registration must outlive the loop's runs.
  void setDesiredRegistration(const DesiredImageRegistration* registration) { registration_ = registration; }
  ServoLoopResult run(const DesiredObservation& desired, const ServoLoopOptions& options,
                      const std::function<bool(const StepRecord&)>& onStep = {},
                      const std::atomic<bool>* interrupt = nullptr);

 private:
  Robot& robot_;
  CameraSource& camera_;
  Observer& observer_;
  Controller& controller_;
  ObjectModel object_;
  CameraModel cameraModel_;
  std::function<void(const RgbImage&)> onFrame_;
  const DesiredImageRegistration* registration_ = nullptr;
};

}  // namespace hyperservo
