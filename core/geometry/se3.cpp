#include "geometry/se3.h"

#include <cmath>
#include <stdexcept>

namespace hyperservo {

Eigen::Matrix3d skew(const Eigen::Vector3d& vector) {
  Eigen::Matrix3d matrix;
  matrix << 0.0, -vector.z(), vector.y(), vector.z(), 0.0, -vector.x(), -vector.y(), vector.x(), 0.0;
  return matrix;
}

Eigen::Vector3d rotationToThetaU(const Eigen::Matrix3d& rotation) {
  // Through the unit quaternion (Shepperd's method inside Eigen): its vector
  // part is sin(θ/2) u and its scalar part cos(θ/2), so atan2 gives θ with full
  // precision everywhere, unlike acos((tr R - 1) / 2) near 0 and π.
  Eigen::Quaterniond quaternion(rotation);
  quaternion.normalize();
  if (quaternion.w() < 0.0) quaternion.coeffs() *= -1.0;  // θ in [0, π]
  const double sinHalf = quaternion.vec().norm();
  const double theta = 2.0 * std::atan2(sinHalf, quaternion.w());
  if (sinHalf < 1e-12) {
    // θ / sin(θ/2) -> 2 as θ -> 0.
    return 2.0 * quaternion.vec();
  }
  return quaternion.vec() * (theta / sinHalf);
}

Eigen::Matrix3d thetaUToRotation(const Eigen::Vector3d& thetaU) {
  const double theta = thetaU.norm();
  const Eigen::Matrix3d skewThetaU = skew(thetaU);
  double sinOverTheta;       // sin θ / θ
  double cosTermOverTheta2;  // (1 - cos θ) / θ²
  if (theta < 1e-6) {
    const double t2 = theta * theta;
    sinOverTheta = 1.0 - t2 / 6.0;
    cosTermOverTheta2 = 0.5 - t2 / 24.0;
  } else {
    sinOverTheta = std::sin(theta) / theta;
    cosTermOverTheta2 = (1.0 - std::cos(theta)) / (theta * theta);
  }
  return Eigen::Matrix3d::Identity() + sinOverTheta * skewThetaU + cosTermOverTheta2 * skewThetaU * skewThetaU;
}

Pose se3Exp(const Twist& twist, double dt) {
  const Eigen::Vector3d linear = twist.head<3>() * dt;
  const Eigen::Vector3d angular = twist.tail<3>() * dt;
  const double theta = angular.norm();
  const Eigen::Matrix3d skewAngular = skew(angular);
  double cosTermOverTheta2;  // (1 - cos θ) / θ²
  double sinTermOverTheta3;  // (θ - sin θ) / θ³
  if (theta < 1e-6) {
    const double t2 = theta * theta;
    cosTermOverTheta2 = 0.5 - t2 / 24.0;
    sinTermOverTheta3 = 1.0 / 6.0 - t2 / 120.0;
  } else {
    cosTermOverTheta2 = (1.0 - std::cos(theta)) / (theta * theta);
    sinTermOverTheta3 = (theta - std::sin(theta)) / (theta * theta * theta);
  }
  const Eigen::Matrix3d leftJacobian =
      Eigen::Matrix3d::Identity() + cosTermOverTheta2 * skewAngular + sinTermOverTheta3 * skewAngular * skewAngular;
  Pose pose = Pose::Identity();
  pose.linear() = thetaUToRotation(angular);
  pose.translation() = leftJacobian * linear;
  return pose;
}

Twist se3Log(const Pose& pose) {
  const Eigen::Vector3d angular = rotationToThetaU(pose.rotation());
  const double theta = angular.norm();
  const Eigen::Matrix3d skewAngular = skew(angular);
  // V^-1 = I - W/2 + k W², k = (1 - (θ/2) cot(θ/2)) / θ².
  double squareTermFactor;
  if (theta < 1e-4) {
    squareTermFactor = 1.0 / 12.0 + theta * theta / 720.0;
  } else {
    const double half = 0.5 * theta;
    squareTermFactor = (1.0 - half * std::cos(half) / std::sin(half)) / (theta * theta);
  }
  const Eigen::Matrix3d Vinv =
      Eigen::Matrix3d::Identity() - 0.5 * skewAngular + squareTermFactor * skewAngular * skewAngular;
  Twist xi;
  xi.head<3>() = Vinv * pose.translation();
  xi.tail<3>() = angular;
  return xi;
}

double rotationAngle(const Pose& pose) { return rotationToThetaU(pose.rotation()).norm(); }

Pose poseFromRowMajor(const std::array<double, 16>& values, double tolerance) {
  for (double x : values) {
    if (!std::isfinite(x)) throw std::invalid_argument("pose has a non-finite entry");
  }
  if (std::abs(values[12]) > tolerance || std::abs(values[13]) > tolerance || std::abs(values[14]) > tolerance ||
      std::abs(values[15] - 1.0) > tolerance) {
    throw std::invalid_argument("pose's last row must be 0 0 0 1");
  }
  Pose pose = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pose.linear()(r, c) = values[r * 4 + c];
    pose.translation()(r) = values[r * 4 + 3];
  }
  const Eigen::Matrix3d rotation = pose.linear();
  if ((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > tolerance ||
      rotation.determinant() < 0.0) {
    throw std::invalid_argument("pose's rotation is not a proper orthonormal matrix");
  }
  return pose;
}

std::array<double, 16> poseToRowMajor(const Pose& pose) {
  std::array<double, 16> out{};
  const Eigen::Matrix4d matrix = pose.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[r * 4 + c] = matrix(r, c);
  return out;
}

Pose lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll) {
  const Eigen::Vector3d zAxis = (target - eye).normalized();
  // Any reference not parallel to z gives a valid x axis; the roll that
  // follows makes the choice irrelevant for uniformly sampled rolls.
  Eigen::Vector3d reference = Eigen::Vector3d::UnitX();
  if (std::abs(zAxis.dot(reference)) > 0.9) reference = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d xAxis = (reference - reference.dot(zAxis) * zAxis).normalized();
  const Eigen::Vector3d yAxis = zAxis.cross(xAxis);
  Pose pose = Pose::Identity();
  pose.linear().col(0) = xAxis;
  pose.linear().col(1) = yAxis;
  pose.linear().col(2) = zAxis;
  pose.linear() = pose.linear() * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = eye;
  return pose;
}

}  // namespace hyperservo
