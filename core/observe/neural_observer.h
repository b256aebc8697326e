#pragma once
// The trained heatmap observer (stage 2) behind the Observer interface; the
// LibTorch network stays inside the .cpp.
//
//   NeuralObserver o("runs/observer/best.hsm", object, camera);
//   Observation seen = o.observe({&image, std::nullopt});

#include "observe/observer.h"

namespace hyperservo {

class NeuralObserver : public Observer {
 public:
  // Throws InputError: not an observer model, or one for another object or camera size.
  NeuralObserver(const std::string& modelFile, const ObjectModel& object, const CameraModel& camera);
  ~NeuralObserver() override;
  std::string name() const override { return "neural"; }
  Observation observe(const ObserverInput& input) override;
  // Heatmap peak (trained towards 1) under which a keypoint counts as not seen.
  static constexpr double kMinimumPeak = 0.15;
  // With 4 or more keypoints, a detection farther than this (RMS, px) from
  // every rigid view of the object (rigidReprojectionRmsPx) is not found:
  // one keypoint on the wrong feature cannot pass as the object.
  static constexpr double kMaximumReprojectionPx = 4.0;

 private:
  struct Network;
  std::unique_ptr<Network> network_;
  ObjectModel object_;
  CameraModel camera_;
};

}  // namespace hyperservo
