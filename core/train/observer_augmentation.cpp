#include "train/observer_augmentation.h"

#include <opencv2/imgproc.hpp>

#include <cmath>

namespace hyperservo {

namespace {

// A random homography about the image centre: rotation, scale, shift and a
// little perspective.
cv::Mat randomHomography(SeededRandom& r, int w, int h) {
  const double angle = r.uniform(-0.35, 0.35), scale = r.uniform(0.8, 1.2);
  const double tx = r.uniform(-0.12, 0.12) * w, ty = r.uniform(-0.12, 0.12) * h;
  const double c = std::cos(angle) * scale, s = std::sin(angle) * scale;
  const cv::Matx33d toCentre(1, 0, -w / 2.0, 0, 1, -h / 2.0, 0, 0, 1);
  const cv::Matx33d similarity(c, -s, tx, s, c, ty, 0, 0, 1);
  const cv::Matx33d perspective(1, 0, 0, 0, 1, 0, r.uniform(-3e-4, 3e-4), r.uniform(-3e-4, 3e-4), 1);
  const cv::Matx33d back(1, 0, w / 2.0, 0, 1, h / 2.0, 0, 0, 1);
  return cv::Mat(back * perspective * similarity * toCentre);
}

// A procedural background for replacement: a colour gradient with blobs.
cv::Mat randomBackground(SeededRandom& r, int w, int h) {
  cv::Mat small(6, 8, CV_8UC3);
  for (int y = 0; y < small.rows; ++y)
    for (int x = 0; x < small.cols; ++x)
      small.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(r.uniform(0, 255)), static_cast<uchar>(r.uniform(0, 255)),
                                            static_cast<uchar>(r.uniform(0, 255)));
  cv::Mat big;
  cv::resize(small, big, cv::Size(w, h), 0, 0, cv::INTER_CUBIC);
  cv::Mat noise(h, w, CV_8UC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(r.uniform(2, 20)));
  return big + noise;
}

}  // namespace

ObserverSample augmentSample(const ObserverSample& in, SeededRandom& r) {
  // A fresh image: a copied cv::Mat shares its pixels, and the warp below
  // would then write into the training set itself.
  ObserverSample out;
  out.keypoints = in.keypoints;
  out.labeled = in.labeled;
  const int w = in.image.cols, h = in.image.rows;
  cv::Mat image = in.image;
  // Background replacement: keep the object (the keypoints' hull, widened), repaint the rest.
  std::vector<cv::Point2f> labeled;
  for (std::size_t k = 0; k < in.keypoints.size(); ++k)
    if (in.labeled[k]) labeled.push_back(in.keypoints[k]);
  if (labeled.size() >= 3 && r.uniform(0, 1) < 0.5) {
    cv::Point2f centre(0, 0);
    for (const auto& p : labeled) centre += p;
    centre *= 1.0f / labeled.size();
    std::vector<cv::Point2f> hull;
    cv::convexHull(labeled, hull);
    std::vector<cv::Point> widened;
    for (const auto& p : hull) widened.emplace_back(centre + 1.6f * (p - centre));
    cv::Mat mask = cv::Mat::zeros(h, w, CV_8U);
    cv::fillConvexPoly(mask, widened, 255);
    image = randomBackground(r, w, h);
    in.image.copyTo(image, mask);
  }
  const cv::Mat H = randomHomography(r, w, h);
  cv::warpPerspective(image, out.image, H, cv::Size(w, h), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  std::vector<cv::Point2f> moved;
  cv::perspectiveTransform(in.keypoints, moved, H);
  for (std::size_t k = 0; k < moved.size(); ++k) {
    out.keypoints[k] = moved[k];
    if (moved[k].x < 0 || moved[k].y < 0 || moved[k].x > w - 1 || moved[k].y > h - 1) out.labeled[k] = false;
  }
  // Light: gain and offset.
  out.image.convertTo(out.image, -1, r.uniform(0.7, 1.3), r.uniform(-25, 25));
  return out;
}


}  // namespace hyperservo
