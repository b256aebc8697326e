#include "train/observer_augmentation.h"

#include <opencv2/imgproc.hpp>

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

ObserverSample squareSample() {
  ObserverSample s;
  s.image = cv::Mat(240, 320, CV_8UC3, cv::Scalar(40, 40, 40));
  cv::rectangle(s.image, cv::Rect(140, 100, 40, 40), cv::Scalar(255, 255, 255), cv::FILLED);
  s.keypoints = {{140, 100}, {179, 100}, {179, 139}, {140, 139}};
  s.labeled = {true, true, true, true};
  return s;
}

TEST(ObserverAugmentation, LeavesTheTrainingSampleUntouched) {
  // Regression: a shallow cv::Mat copy let the warp write into the training set,
  // which degraded epoch after epoch until the network gave up.
  const ObserverSample original = squareSample();
  const cv::Mat pristine = original.image.clone();
  SeededRandom random(3);
  for (int i = 0; i < 20; ++i) augmentSample(original, random);
  EXPECT_EQ(cv::norm(original.image, pristine, cv::NORM_INF), 0.0);
}

TEST(ObserverAugmentation, KeypointsMoveWithTheImage) {
  const ObserverSample original = squareSample();
  SeededRandom random(5);
  for (int i = 0; i < 20; ++i) {
    const ObserverSample a = augmentSample(original, random);
    for (std::size_t k = 0; k < a.keypoints.size(); ++k) {
      if (!a.labeled[k]) continue;
      // Each corner of the white square stays on a bright pixel next to the darker outside.
      const cv::Point p(cvRound(a.keypoints[k].x), cvRound(a.keypoints[k].y));
      cv::Mat gray;
      cv::cvtColor(a.image, gray, cv::COLOR_RGB2GRAY);
      const cv::Rect window(p.x - 3, p.y - 3, 7, 7);
      if ((window & cv::Rect(0, 0, gray.cols, gray.rows)) != window) continue;
      double lo, hi;
      cv::minMaxLoc(gray(window), &lo, &hi);
      EXPECT_GT(hi - lo, 60) << "sample " << i << " keypoint " << k;
    }
  }
}

}  // namespace
}  // namespace hyperservo
