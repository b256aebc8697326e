#include "geometry/pnp.h"

#include "util/stage_clock.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <cmath>
#include <iterator>
#include <limits>

namespace hyperservo {

namespace {

// The camera's intrinsics and distortion as OpenCV takes them.
struct OpenCvCamera {
  cv::Mat K, distortion;
  explicit OpenCvCamera(const CameraModel& camera) : distortion(1, 5, CV_64F) {
    cv::eigen2cv(camera.intrinsicMatrix(), K);
    for (int i = 0; i < 5; ++i) distortion.at<double>(i) = camera.distortion[i];
  }
};

// The points and their pixels as OpenCV takes them; false where
// a pixel is not finite.
bool correspondences(const std::vector<Eigen::Vector3d>& points, const Eigen::VectorXd& pixels,
                     std::vector<cv::Point3d>& objectPoints, std::vector<cv::Point2d>& imagePoints) {
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& point = points[i];
    const double pixelU = pixels(2 * i), pixelV = pixels(2 * i + 1);
    if (!std::isfinite(pixelU) || !std::isfinite(pixelV)) return false;
    objectPoints.emplace_back(point.x(), point.y(), point.z());
    imagePoints.emplace_back(pixelU, pixelV);
  }
  return true;
}

std::optional<Pose> poseFromRodrigues(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat rotationCv;
  cv::Rodrigues(rvec, rotationCv);
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  cv::cv2eigen(rotationCv, rotation);
  cv::cv2eigen(tvec, translation);
  if (!rotation.allFinite() || !translation.allFinite()) return std::nullopt;
  Pose cMo = Pose::Identity();
  cMo.linear() = rotation;
  cMo.translation() = translation;
  return cMo;
}

// The RMS reprojection error of a pose, in pixels; infinite when a point lies
// behind the camera.
double reprojectionRms(const std::vector<cv::Point3d>& objectPoints, const std::vector<cv::Point2d>& imagePoints,
                       const OpenCvCamera& intrinsics, const cv::Mat& rvec, const cv::Mat& tvec) {
  // Fixed-size matrices: this runs for every candidate at every servo step of pbvs-pnp.
  cv::Matx33d rotation;
  cv::Rodrigues(rvec, rotation);
  const cv::Vec3d translation(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  for (const cv::Point3d& point : objectPoints) {
    const cv::Vec3d inCamera = rotation * cv::Vec3d(point.x, point.y, point.z) + translation;
    if (!(inCamera[2] > 0.0)) return std::numeric_limits<double>::infinity();
  }
  std::vector<cv::Point2d> projected;
  cv::projectPoints(objectPoints, rvec, tvec, intrinsics.K, intrinsics.distortion, projected);
  double sum = 0.0;
  for (std::size_t i = 0; i < projected.size(); ++i) {
    const cv::Point2d offset = projected[i] - imagePoints[i];
    sum += offset.dot(offset);
  }
  const double rms = std::sqrt(sum / static_cast<double>(projected.size()));
  return std::isfinite(rms) ? rms : std::numeric_limits<double>::infinity();
}

}  // namespace

std::optional<Pose> estimatePose(const CameraModel& camera, const std::vector<Eigen::Vector3d>& points,
                                 const Eigen::VectorXd& pixels) {
  const StageTimer timer("pnp");
  std::vector<cv::Point3d> objectPoints;
  std::vector<cv::Point2d> imagePoints;
  if (!correspondences(points, pixels, objectPoints, imagePoints)) return std::nullopt;
  const OpenCvCamera intrinsics(camera);
  // SQPnP can land in a poor minimum on a few non-coplanar points (from one to
  // tens of pixels off on exact pixels), where EPnP and AP3P are right: all
  // three always try, and where even their best fits poorly, the iterative
  // solver and IPPE too. Only the best fit is refined, which keeps the cost
  // near one solve.
  constexpr double kGoodFitPx = 1.0;
  constexpr std::size_t kAlwaysTried = 3;
  cv::Mat bestRvec, bestTvec;
  double bestRms = std::numeric_limits<double>::infinity();
  const int methods[] = {cv::SOLVEPNP_SQPNP, cv::SOLVEPNP_EPNP, cv::SOLVEPNP_AP3P, cv::SOLVEPNP_ITERATIVE,
                         cv::SOLVEPNP_IPPE};
  for (std::size_t m = 0; m < std::size(methods); ++m) {
    if (m >= kAlwaysTried && bestRms <= kGoodFitPx) break;
    const int method = methods[m];
    if (method == cv::SOLVEPNP_AP3P && objectPoints.size() != 4) continue;
    cv::Mat rvec, tvec;
    try {
      // IPPE refuses points off a plane, and any solver can refuse a degenerate set: the next one tries.
      if (!cv::solvePnP(objectPoints, imagePoints, intrinsics.K, intrinsics.distortion, rvec, tvec, false, method))
        continue;
    } catch (const cv::Exception&) {
      continue;
    }
    const double rms = reprojectionRms(objectPoints, imagePoints, intrinsics, rvec, tvec);
    if (rms < bestRms) {
      bestRms = rms;
      bestRvec = rvec;
      bestTvec = tvec;
    }
  }
  if (bestRvec.empty()) return std::nullopt;
  try {
    cv::solvePnPRefineLM(objectPoints, imagePoints, intrinsics.K, intrinsics.distortion, bestRvec, bestTvec);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  return poseFromRodrigues(bestRvec, bestTvec);
}

std::vector<Pose> estimatePoses(const CameraModel& camera, const std::vector<Eigen::Vector3d>& points,
                                const Eigen::VectorXd& pixels) {
  if (points.size() != 3) {
    const std::optional<Pose> cMo = estimatePose(camera, points, pixels);
    return cMo ? std::vector<Pose>{*cMo} : std::vector<Pose>{};
  }
  const StageTimer timer("pnp");
  std::vector<cv::Point3d> objectPoints;
  std::vector<cv::Point2d> imagePoints;
  if (!correspondences(points, pixels, objectPoints, imagePoints)) return {};
  const OpenCvCamera intrinsics(camera);
  std::vector<cv::Mat> rvecs, tvecs;
  try {
    cv::solveP3P(objectPoints, imagePoints, intrinsics.K, intrinsics.distortion, rvecs, tvecs, cv::SOLVEPNP_P3P);
  } catch (const cv::Exception&) {
    return {};
  }
  std::vector<Pose> poses;
  for (std::size_t i = 0; i < rvecs.size(); ++i) {
    // P3P's closed form is good to about a millimetre; refining sharpens each solution.
    try {
      cv::solvePnPRefineLM(objectPoints, imagePoints, intrinsics.K, intrinsics.distortion, rvecs[i], tvecs[i]);
    } catch (const cv::Exception&) {
      // The closed-form solution stands unrefined.
    }
    if (const std::optional<Pose> cMo = poseFromRodrigues(rvecs[i], tvecs[i])) poses.push_back(*cMo);
  }
  return poses;
}

}  // namespace hyperservo
