#pragma once
// The trained heatmap observer (stage 2) behind the Observer interface; the
// LibTorch network stays inside the .cpp.
//
//   NeuralObserver o("runs/observer/best.hsm", object, camera);
//   Observation seen = o.observe({&image, std::nullopt});

#include "observe/observer.h"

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
  // Heatmap peak (trained towards 1) under which a keypoint counts as not seen.
  static constexpr double kMinimumPeak = 0.15;
  // With 4 or more keypoints, a detection farther than this (RMS, px) from
  // every rigid view of the object (rigidReprojectionRmsPx) is not found:
  // one keypoint on the wrong feature cannot pass as the object (30 px off
  // on any shipped object). 4 px turned away imprecise but right detections:
  // a close-up's corner 15 to 20 px off, every corner of a distant tag 3 to
  // 9 px off (the README's stage-2 section has the measurements).
  static constexpr double kMaximumReprojectionPx = 6.0;
  // With 4 or more keypoints, where the strongest peaks fail: a search among
  // each keypoint's strongest local maxima (3, or fewer for objects of more
  // than 5 keypoints) down to kSearchPeak; the strongest
  // set that fits a rigid view is the detection. With a prior
  // (ObserverInput::previousPixels: tracking) only maxima within
  // kTrackingRadiusPx (camera pixels) of each keypoint's last position count;
  // without one, only views within kMaximumSearchViewAngleRad of the
  // object's z axis (the camera above its table), and so must the strongest
  // peaks. Every data set `render` draws and every episode the protocol
  // samples looks from within 35.3 degrees (the renders: 31); on 300 unseen
  // renders every false set was a grazing view of 58 degrees or more, but one
  // desired image of seed 1's unseen episodes (episode 89) had a false set at
  // 45 degrees whose corner sat 98 px off.
  // The radius covers a step at the protocol's velocity limit (1.5 cm at
  // 30 cm, about 30 px at f = 600) with room to spare.
  static constexpr double kSearchPeak = 0.05;
  static constexpr double kTrackingRadiusPx = 40.0;
  static constexpr double kMaximumSearchViewAngleRad = 40.0 * 3.14159265358979323846 / 180.0;
  // Where the search finds no believable set: each keypoint in turn is
  // placed where the others' view (PnP; P3P's solutions for 4 keypoints)
  // predicts it, at its strongest local maximum of at least kCompletionPeak
  // within kCompletionRadiusPx (camera pixels) of that prediction. A weak
  // corner beside stronger look-alikes (a tag on printed text) is found so.
  static constexpr double kCompletionPeak = 0.02;
  static constexpr double kCompletionRadiusPx = 12.0;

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
  // keypoint farther than kViewDisagreementPx from the views' medoid (the
  // detection nearest to all the others) takes the medoid. The anchor's
  // keypoints stay where the views agree because a tracked frame is one
  // pass of the image itself, and servoing converges where its keypoints
  // meet the desired image's: both should carry that pass's small bias.
  static Eigen::VectorXd combineViews(const std::vector<Eigen::VectorXd>& detections);
  static constexpr double kViewDisagreementPx = 8.0;

 private:
  struct Network;
  std::unique_ptr<Network> network_;
  ObjectModel object_;
  CameraModel camera_;
  std::vector<View> viewsWithoutPrior_ = defaultViewsWithoutPrior();
};

}  // namespace hyperservo
