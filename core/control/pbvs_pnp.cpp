#include "control/pbvs_pnp.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace hyperservo {

std::optional<Pose> estimateObjectPose(const CameraModel& camera, const ObjectModel& object,
                                       const Eigen::VectorXd& pixels) {
  std::vector<cv::Point3d> objectPoints;
  std::vector<cv::Point2d> imagePoints;
  for (std::size_t i = 0; i < object.size(); ++i) {
    const Eigen::Vector3d& p = object.keypoints[i].position;
    const double u = pixels(2 * i), v = pixels(2 * i + 1);
    if (!std::isfinite(u) || !std::isfinite(v)) return std::nullopt;
    objectPoints.emplace_back(p.x(), p.y(), p.z());
    imagePoints.emplace_back(u, v);
  }
  cv::Mat K;
  cv::eigen2cv(camera.intrinsicMatrix(), K);
  cv::Mat distortion(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) distortion.at<double>(i) = camera.distortion[i];
  cv::Mat rvec, tvec;
  try {
    if (!cv::solvePnP(objectPoints, imagePoints, K, distortion, rvec, tvec, false,
                      cv::SOLVEPNP_SQPNP)) {
      return std::nullopt;
    }
    cv::solvePnPRefineLM(objectPoints, imagePoints, K, distortion, rvec, tvec);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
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
