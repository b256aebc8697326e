#pragma once
// Stage 2's augmentation (paper Sec. V): background replacement outside the
// object (procedural smooth, striped, cluttered or grainy backgrounds: domain
// randomisation), a random rotation, scale, shift and slight perspective (one
// homography), light gain/offset and tint, blur and sensor noise; keypoints
// move with the image and those pushed out of it become unlabelled.
//
//   ObserverSample s{image, keypoints, labeled};
//   ObserverSample a = augmentSample(s, random);   // s is left untouched

#include "eval/episode_sampler.h"

#include <opencv2/core.hpp>

#include <vector>

namespace hyperservo {

struct ObserverSample {
  cv::Mat image;                           // network input size, RGB
  std::vector<cv::Point2f> keypoints;      // input pixels
  std::vector<bool> labeled;
};

ObserverSample augmentSample(const ObserverSample& in, SeededRandom& random);

}  // namespace hyperservo
