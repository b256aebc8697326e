#pragma once
// What the neural observer believes: its thresholds as settings with
// defaults, loadable from a JSON file (`--observer-rules FILE`), so a user's
// camera or object needs no rebuild.
//
//   ObserverRules rules = ObserverRules::load("my_rules.json");  // fields override the defaults
//   NeuralObserver observer(model, object, camera, rules);

#include <nlohmann/json.hpp>

#include <string>

namespace hyperservo {

struct ObserverRules {
  // Heatmap peak (trained towards 1) under which a keypoint counts as not seen.
  double minimumPeak = 0.15;
  // With 4 or more keypoints, a detection farther than this (RMS, camera px)
  // from every rigid view of the object is not the object: a keypoint on the
  // wrong feature lands tens of pixels off, a right one a few.
  double maximumReprojectionPx = 6.0;
  // Where the strongest peaks fail: each keypoint's strongest local maxima
  // down to this peak are searched for a set that fits a rigid view.
  double searchPeak = 0.05;
  // With a prior (tracking), only maxima within this (camera px) of a
  // keypoint's last position count: one frame's motion, with room to spare.
  double trackingRadiusPx = 40.0;
  // A planar object seen this far from its plane's normal is squeezed
  // towards a line, where almost any set of peaks fits a rigid view. Objects
  // that are not planar have no such limit; views of them from any side count.
  double maximumPlanarViewAngleDeg = 80.0;
  // A network answers for the views it learnt from: without a prior, a view
  // more than this much steeper (from the object's normal, or its z axis if
  // it is not planar) than the steepest view of its training images is not believed.
  double beyondTrainingViewsDeg = 15.0;
  // The steepest view of the model's training images: set by the observer
  // from its model file, not from the rules file. 90: no limit.
  double trainedViewAngleDeg = 90.0;
  // Where no set fits: a keypoint placed where the others' view predicts it,
  // at a maximum of at least completionPeak within completionRadiusPx.
  double completionPeak = 0.02;
  double completionRadiusPx = 12.0;
  // Views without a prior: a keypoint farther than this from the views'
  // medoid takes the medoid.
  double viewDisagreementPx = 8.0;
  // A model that learnt hidden keypoints at a lower peak (learntOccludedPeak
  // under 1) reports a keypoint it places with a peak under this as
  // Occluded: placed where it is, not seen.
  double visiblePeak = 0.7;
  // The target peak of the model's hidden training keypoints: set by the
  // observer from its model file, not from the rules file. 1: the model
  // never learnt to tell them, and every keypoint found is reported Visible.
  double learntOccludedPeak = 1.0;

  // Fields absent from the file keep their defaults. Throws InputError naming
  // the file and the field (unknown, not a number, out of range).
  static ObserverRules load(const std::string& file);
  nlohmann::json toJson() const;
  // The steepest view (degrees) believed without a prior, for an object
  // planar or not.
  double viewLimitDeg(bool planar) const;
  // Whether a found keypoint whose heatmap peaks at `peak` is seen.
  bool seenAtPeak(double peak) const { return learntOccludedPeak >= visiblePeak || peak >= visiblePeak; }
};

}  // namespace hyperservo
