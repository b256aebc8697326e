#include "control/pbvs_pnp.h"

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

// The object's keypoints and their pixels as OpenCV takes them; false where
// a pixel is not finite.
bool correspondences(const ObjectModel& object, const Eigen::VectorXd& pixels, std::vector<cv::Point3d>& objectPoints,
                     std::vector<cv::Point2d>& imagePoints) {
  for (std::size_t i = 0; i < object.size(); ++i) {
    const Eigen::Vector3d& p = object.keypoints[i].position;
    const double u = pixels(2 * i), v = pixels(2 * i + 1);
    if (!std::isfinite(u) || !std::isfinite(v)) return false;
    objectPoints.emplace_back(p.x(), p.y(), p.z());
    imagePoints.emplace_back(u, v);
  }
  return true;
}

std::optional<Pose> poseFromRodrigues(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  cv::cv2eigen(R, rotation);
  cv::cv2eigen(tvec, translation);
  if (!rotation.allFinite() || !translation.allFinite()) return std::nullopt;
  Pose cMo = Pose::Identity();
  cMo.linear() = rotation;
  cMo.translation() = translation;
  return cMo;
}

}  // namespace

std::optional<Pose> estimateObjectPose(const CameraModel& camera, const ObjectModel& object,
                                       const Eigen::VectorXd& pixels) {
  const StageTimer timer("pnp");
  std::vector<cv::Point3d> objectPoints;
  std::vector<cv::Point2d> imagePoints;
  if (!correspondences(object, pixels, objectPoints, imagePoints)) return std::nullopt;
  const OpenCvCamera intrinsics(camera);
  cv::Mat rvec, tvec;
  try {
    if (!cv::solvePnP(objectPoints, imagePoints, intrinsics.K, intrinsics.distortion, rvec, tvec, false, cv::SOLVEPNP_SQPNP)) {
      return std::nullopt;
    }
    cv::solvePnPRefineLM(objectPoints, imagePoints, intrinsics.K, intrinsics.distortion, rvec, tvec);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  return poseFromRodrigues(rvec, tvec);
}

std::vector<Pose> estimateObjectPoses(const CameraModel& camera, const ObjectModel& object,
                                      const Eigen::VectorXd& pixels) {
  if (object.size() != 3) {
    const std::optional<Pose> cMo = estimateObjectPose(camera, object, pixels);
    return cMo ? std::vector<Pose>{*cMo} : std::vector<Pose>{};
  }
  const StageTimer timer("pnp");
  std::vector<cv::Point3d> objectPoints;
  std::vector<cv::Point2d> imagePoints;
  if (!correspondences(object, pixels, objectPoints, imagePoints)) return {};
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

PbvsPnpController::PbvsPnpController(const CameraModel& camera, const ObjectModel& object,
                                     double lambda)
    : camera_(camera), object_(object), lambda_(lambda) {}

void PbvsPnpController::setDesired(const DesiredObservation& desired) {
  dMo_ = estimateObjectPose(camera_, object_, desired.sStar);
}

Twist PbvsPnpController::velocity(const ServoState& state) {
  const std::optional<Pose> cMo = estimateObjectPose(camera_, object_, state.s);
  if (!dMo_ || !cMo) return Twist::Zero();
  return pbvsVelocity(*dMo_ * cMo->inverse(), lambda_);
}

}  // namespace hyperservo
