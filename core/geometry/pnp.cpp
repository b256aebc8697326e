#include "geometry/pnp.h"

#include "util/stage_clock.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <cmath>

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

}  // namespace

std::optional<Pose> estimatePose(const CameraModel& camera, const std::vector<Eigen::Vector3d>& points,
                                 const Eigen::VectorXd& pixels) {
  const StageTimer timer("pnp");
  std::vector<cv::Point3d> objectPoints;
  std::vector<cv::Point2d> imagePoints;
  if (!correspondences(points, pixels, objectPoints, imagePoints)) return std::nullopt;
  const OpenCvCamera intrinsics(camera);
  cv::Mat rvec, tvec;
  try {
    if (!cv::solvePnP(objectPoints, imagePoints, intrinsics.K, intrinsics.distortion, rvec, tvec, false,
                      cv::SOLVEPNP_SQPNP)) {
      return std::nullopt;
    }
    cv::solvePnPRefineLM(objectPoints, imagePoints, intrinsics.K, intrinsics.distortion, rvec, tvec);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  return poseFromRodrigues(rvec, tvec);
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
    if (const std::optional<Pose> cMo = poseFromRodrigues(rvecs[i], tvecs[i])) poses.push_back(*cMo);
  }
  return poses;
}

}  // namespace hyperservo
