#include "geometry/se3.h"

#include <cmath>
#include <stdexcept>

namespace hyperservo {

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d S;
  S << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return S;
}

Eigen::Vector3d rotationToThetaU(const Eigen::Matrix3d& R) {
  // Through the unit quaternion (Shepperd's method inside Eigen): its vector
  // part is sin(θ/2) u and its scalar part cos(θ/2), so atan2 gives θ with full
  // precision everywhere, unlike acos((tr R - 1) / 2) near 0 and π.
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() *= -1.0;  // θ in [0, π]
  const double sinHalf = q.vec().norm();
  const double theta = 2.0 * std::atan2(sinHalf, q.w());
  if (sinHalf < 1e-12) {
    // θ / sin(θ/2) -> 2 as θ -> 0.
    return 2.0 * q.vec();
  }
  return q.vec() * (theta / sinHalf);
}

Eigen::Matrix3d thetaUToRotation(const Eigen::Vector3d& thetaU) {
  const double theta = thetaU.norm();
  const Eigen::Matrix3d W = skew(thetaU);
  double a;  // sin θ / θ
  double b;  // (1 - cos θ) / θ²
  if (theta < 1e-6) {
    const double t2 = theta * theta;
    a = 1.0 - t2 / 6.0;
    b = 0.5 - t2 / 24.0;
  } else {
    a = std::sin(theta) / theta;
    b = (1.0 - std::cos(theta)) / (theta * theta);
  }
  return Eigen::Matrix3d::Identity() + a * W + b * W * W;
}

Pose se3Exp(const Twist& twist, double dt) {
  const Eigen::Vector3d v = twist.head<3>() * dt;
  const Eigen::Vector3d w = twist.tail<3>() * dt;
  const double theta = w.norm();
  const Eigen::Matrix3d W = skew(w);
  double b;  // (1 - cos θ) / θ²
  double c;  // (θ - sin θ) / θ³
  if (theta < 1e-6) {
    const double t2 = theta * theta;
    b = 0.5 - t2 / 24.0;
    c = 1.0 / 6.0 - t2 / 120.0;
  } else {
    b = (1.0 - std::cos(theta)) / (theta * theta);
    c = (theta - std::sin(theta)) / (theta * theta * theta);
  }
  const Eigen::Matrix3d V = Eigen::Matrix3d::Identity() + b * W + c * W * W;
  Pose M = Pose::Identity();
  M.linear() = thetaUToRotation(w);
  M.translation() = V * v;
  return M;
}

Twist se3Log(const Pose& M) {
  const Eigen::Vector3d w = rotationToThetaU(M.rotation());
  const double theta = w.norm();
  const Eigen::Matrix3d W = skew(w);
  // V^-1 = I - W/2 + k W², k = (1 - (θ/2) cot(θ/2)) / θ².
  double k;
  if (theta < 1e-4) {
    k = 1.0 / 12.0 + theta * theta / 720.0;
  } else {
    const double half = 0.5 * theta;
    k = (1.0 - half * std::cos(half) / std::sin(half)) / (theta * theta);
  }
  const Eigen::Matrix3d Vinv = Eigen::Matrix3d::Identity() - 0.5 * W + k * W * W;
  Twist xi;
  xi.head<3>() = Vinv * M.translation();
  xi.tail<3>() = w;
  return xi;
}

double rotationAngle(const Pose& M) { return rotationToThetaU(M.rotation()).norm(); }

Pose poseFromRowMajor(const std::array<double, 16>& values, double tolerance) {
  for (double x : values) {
    if (!std::isfinite(x)) throw std::invalid_argument("pose has a non-finite entry");
  }
  if (std::abs(values[12]) > tolerance || std::abs(values[13]) > tolerance || std::abs(values[14]) > tolerance ||
      std::abs(values[15] - 1.0) > tolerance) {
    throw std::invalid_argument("pose's last row must be 0 0 0 1");
  }
  Pose M = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) M.linear()(r, c) = values[r * 4 + c];
    M.translation()(r) = values[r * 4 + 3];
  }
  const Eigen::Matrix3d R = M.linear();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > tolerance || R.determinant() < 0.0) {
    throw std::invalid_argument("pose's rotation is not a proper orthonormal matrix");
  }
  return M;
}

std::array<double, 16> poseToRowMajor(const Pose& M) {
  std::array<double, 16> out{};
  const Eigen::Matrix4d H = M.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[r * 4 + c] = H(r, c);
  return out;
}

Pose lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll) {
  const Eigen::Vector3d z = (target - eye).normalized();
  // Any reference not parallel to z gives a valid x axis; the roll that
  // follows makes the choice irrelevant for uniformly sampled rolls.
  Eigen::Vector3d reference = Eigen::Vector3d::UnitX();
  if (std::abs(z.dot(reference)) > 0.9) reference = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = (reference - reference.dot(z) * z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Pose M = Pose::Identity();
  M.linear().col(0) = x;
  M.linear().col(1) = y;
  M.linear().col(2) = z;
  M.linear() = M.linear() * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  M.translation() = eye;
  return M;
}

}  // namespace hyperservo
