#pragma once
// An observer against labelled images: per-keypoint pixel error (mean and
// median over the visible labels), how often it found the object, and its
// time per frame. `hyperservo detect --dataset` prints this.
//
//   ObserverScore s = scoreObserver(*observer, set, "data/images", camera);

#include "data/annotations.h"
#include "observe/observer.h"

#include <string>
#include <vector>

namespace hyperservo {

struct ObserverScore {
  int images = 0, found = 0;
  std::vector<std::string> keypointNames;
  std::vector<double> meanErrorPx, medianErrorPx;  // per keypoint, over its visible labels
  std::vector<int> scoredPx;                       // per keypoint: how many visible labels were scored
  // Labels occluded in images where the object was found, and how many of
  // them the observer also called occluded (not seen, placed by the others).
  int occludedLabels = 0, occludedAgreed = 0;
  // Their mean distance (px) to where the observer placed them.
  double occludedMeanErrorPx = 0.0;
  // Labels visible in images where the object was found, and how many of
  // them the observer called occluded: the other half of its visibility.
  int visibleLabels = 0, visibleCalledOccluded = 0;
  double meanErrorAllPx = 0.0;
  double msPerFrame = 0.0;
  // Each scored image: found or why not, and its mean keypoint error.
  struct ImageResult {
    std::string file;
    bool found = false;
    double meanErrorPx = 0.0;  // over its visible keypoints, when found
    std::string message;       // the observer's reason, when not found
  };
  std::vector<ImageResult> perImage;
  nlohmann::json toJson() const;
};

ObserverScore scoreObserver(Observer& observer, const AnnotationSet& set, const std::string& imagesDir,
                            const CameraModel& camera);

}  // namespace hyperservo
