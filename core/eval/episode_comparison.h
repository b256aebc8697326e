#pragma once
// Several controllers on one episode (the paper's Fig. 16): the same initial
// and desired poses, each run recorded step by step. The Servo page and its
// playback use this; so can any front end.
//
//   std::vector<ComparedRun> runs = runSideBySide(object, camera, protocol, spec,
//                                                 {{"pbvs", ""}, {"hpn", "apriltag_hpn.hsm"}});
//   runs[1].result.trajectory[k].s   // HPN's keypoints at step k

#include "eval/episode_runner.h"
#include "observe/observer.h"
#include "render/scene_kind.h"

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace hyperservo {

struct ControllerChoice {
  std::string name;       // pbvs, ..., hpn, fcn, densenet, ae
  std::string modelFile;  // for the neural controllers
};

struct ComparedRun {
  ControllerChoice controller;
  EpisodeResult result;  // with the trajectory recorded
  std::string error;     // non-empty when the controller could not be made (bad model file...)
};

// Images in the loop when `observer` is not "gt": each step is rendered in a
// scene of `sceneStyle` seeded by `sceneSeed`, and the
// controllers see what the observer finds.
struct SideBySideOptions {
  double noisePx = 0.0;
  double lambda = 0.4;
  std::string observer = "gt";
  std::string observerModel;
  SceneKind sceneStyle = SceneKind::Lab;
  std::uint64_t sceneSeed = 0;
  bool registerToDesired = false;  // frames registered against the desired image (DesiredImageRegistration)
  // A robot carrying the camera, one made for each run (a carrier serves one
  // episode at a time); unset: the protocol's free camera.
  std::function<CameraCarrier()> makeCarrier;
  // Builds each run's observer of `observer`'s name; unset: makeObserver.
  ObserverFactory makeObserver;
  // Each run's steps as they are recorded (the run's index in `controllers`),
  // for a live view; called from the runs' threads.
  std::function<void(std::size_t run, const StepRecord& step)> onStep;
};

// The controllers run at once, each on its own thread with its own renderer
// and observer: a live view sees every run advance together.
std::vector<ComparedRun> runSideBySide(const ObjectModel& object, const CameraModel& camera,
                                       const ProtocolConfig& protocol, const EpisodeSpec& spec,
                                       const std::vector<ControllerChoice>& controllers,
                                       const SideBySideOptions& options = {});

// Per-step curves of a recorded run: keypoint error (px), TE (cm), RE (rad).
struct StepCurves {
  std::vector<double> keypointErrorPx, teCm, reRad;
};
StepCurves stepCurves(const EpisodeResult& run);

// Whether every keypoint projects inside the image, in front of the camera,
// from a camera pose (a valid desired pose under the protocol).
bool seesAllKeypoints(const ObjectModel& object, const CameraModel& camera, const Pose& oMc);

}  // namespace hyperservo
