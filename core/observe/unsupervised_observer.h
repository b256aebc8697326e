#pragma once
// The unsupervised keypoint observer (KOVIS's, nn/keypoint_autoencoder.h)
// behind the Observer interface: K keypoints that no one labelled, in the
// order of its maps. They are not the object file's keypoints, so only a
// controller trained on this observer's keypoints can read them. LibTorch
// stays inside the .cpp.
//
//   UnsupervisedObserver o("runs/cup_observer/best.hsm", camera);
//   Observation seen = o.observe({&image, std::nullopt});  // seen.pixels: 2K camera pixels

#include "observe/observer.h"

#include <memory>
#include <string>

namespace hyperservo {

class UnsupervisedObserver : public Observer {
 public:
  // Throws InputError naming the file: not an unsupervised observer model, or
  // one trained for a camera of another aspect ratio.
  UnsupervisedObserver(const std::string& modelFile, const CameraModel& camera);
  ~UnsupervisedObserver() override;
  std::string name() const override { return "unsupervised"; }
  // Always finds K keypoints in an image (a spatial softmax has no "none").
  Observation observe(const ObserverInput& input) override;
  int keypoints() const;

 private:
  struct Network;
  std::unique_ptr<Network> network_;
  CameraModel camera_;
};

// The keypoint count an unsupervised observer model file records; throws
// InputError when it is not one.
int unsupervisedObserverKeypoints(const std::string& modelFile);

}  // namespace hyperservo
