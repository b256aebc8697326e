#pragma once
// The trained heatmap observer (stage 2) behind the Observer interface; the
// LibTorch network stays inside the .cpp.
//
//   NeuralObserver o("runs/observer/best.hsm", object, camera);
//   Observation seen = o.observe({&image, std::nullopt});

#include "observe/observer.h"
#include "observe/observer_rules.h"

namespace cv {
class Mat;
}

namespace hyperservo {

class NeuralObserver : public Observer {
 public:
  // Throws InputError: not an observer model, or one for another object or camera size.
  NeuralObserver(const std::string& modelFile, const ObjectModel& object, const CameraModel& camera);
  ~NeuralObserver() override;
  std::string name() const override { return "neural"; }
  Observation observe(const ObserverInput& input) override;
  // What the observer believes (thresholds, search and tracking radii): see
  // ObserverRules. The steepest training view stays the model file's.
  void setRules(const ObserverRules& rules);
  const ObserverRules& rules() const { return rules_; }
  // A model file that does not record its training views learnt from
  // `render`'s sets, whose camera is never more than atan(sqrt(2) / 2) =
  // 35.3 degrees off the object's z axis.
  static constexpr double kUnrecordedTrainingViewAngleDeg = 35.3;

  // A way of looking at the camera image: scaled by `scale` about its centre,
  // then moved by `shift` camera pixels (a camera with the matching intrinsics).
  struct View {
    double scale = 1.0;
    Eigen::Vector2d shift = Eigen::Vector2d::Zero();
  };
  // Without a prior (a desired image, a first frame, `detect`) the observer
  // looks through each of these views in turn. The first that finds the
  // object anchors the others, which track from it; combineViews of their
  // detections is the observation, where it still fits a rigid view. The
  // default views: the image itself, zoomed out and in, and moved by half a
  // heatmap cell (the README's stage-2 section has the figures).
  static std::vector<View> defaultViewsWithoutPrior();
  // Throws InputError when `views` is empty.
  void setViewsWithoutPrior(std::vector<View> views);
  // The anchor's (the first) detection, except that with 3 or more views a
  // keypoint farther than disagreementPx from the views' medoid (the
  // detection nearest to all the others) takes the medoid. The anchor's
  // keypoints stay where the views agree because a tracked frame is one
  // pass of the image itself, and servoing converges where its keypoints
  // meet the desired image's: both should carry that pass's small bias.
  static Eigen::VectorXd combineViews(const std::vector<Eigen::VectorXd>& detections,
                                      double disagreementPx = ObserverRules().viewDisagreementPx);

 private:
  struct Network;
  std::unique_ptr<Network> network_;
  ObjectModel object_;
  CameraModel camera_;
  std::vector<View> viewsWithoutPrior_ = defaultViewsWithoutPrior();
  ObserverRules rules_;
};

}  // namespace hyperservo
