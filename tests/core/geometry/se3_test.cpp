// se3.cpp: theta-u near 0 and pi, Rodrigues, the SE(3) exponential and log,
// row-major poses, look-at, skew.
#include "geometry/se3.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace hyperservo {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d rotationAbout(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

TEST(Se3, ThetaUOfKnownRotations) {
  const Eigen::Vector3d x = rotationToThetaU(rotationAbout(Eigen::Vector3d::UnitX(), kPi / 2));
  EXPECT_NEAR((x - Eigen::Vector3d(kPi / 2, 0, 0)).norm(), 0.0, 1e-12);
  const Eigen::Vector3d z = rotationToThetaU(rotationAbout(Eigen::Vector3d::UnitZ(), -0.3));
  EXPECT_NEAR((z - Eigen::Vector3d(0, 0, -0.3)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(rotationToThetaU(Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-15);
}

TEST(Se3, ThetaUNearZeroKeepsFullPrecision) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 0.5).normalized();
  for (double angle : {1e-12, 1e-9, 1e-6, 1e-4}) {
    const Eigen::Vector3d tu = rotationToThetaU(rotationAbout(axis, angle));
    EXPECT_NEAR(tu.norm(), angle, angle * 1e-6) << angle;
    EXPECT_NEAR((tu.normalized() - axis).norm(), 0.0, 1e-6) << angle;
  }
}

TEST(Se3, ThetaUNearPi) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.4, 0.866).normalized();
  for (double angle : {kPi - 1e-3, kPi - 1e-7, kPi - 1e-10, kPi}) {
    const Eigen::Matrix3d R = rotationAbout(axis, angle);
    const Eigen::Vector3d tu = rotationToThetaU(R);
    EXPECT_NEAR(tu.norm(), angle, 1e-7) << angle;
    // At exactly π, θu and -θu describe the same rotation.
    EXPECT_NEAR(std::abs(tu.normalized().dot(axis)), 1.0, 1e-9) << angle;
    EXPECT_NEAR((thetaUToRotation(tu) - R).norm(), 0.0, 1e-9) << angle;
  }
  // A rotation of π about a coordinate axis, given exactly.
  Eigen::Matrix3d flipX = Eigen::Vector3d(1, -1, -1).asDiagonal();
  const Eigen::Vector3d tu = rotationToThetaU(flipX);
  EXPECT_NEAR(std::abs(tu.x()), kPi, 1e-12);
  EXPECT_NEAR(tu.y(), 0.0, 1e-12);
  EXPECT_NEAR(tu.z(), 0.0, 1e-12);
}

TEST(Se3, RodriguesInvertsThetaU) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 1000; ++i) {
    Eigen::Vector3d axis(u(rng), u(rng), u(rng));
    const double angle = kPi * std::abs(u(rng));
    const Eigen::Vector3d tu = axis.normalized() * angle;
    const Eigen::Matrix3d R = thetaUToRotation(tu);
    EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
    EXPECT_NEAR((rotationToThetaU(R) - tu).norm(), 0.0, 1e-9);
  }
}

TEST(Se3, ExpLogRoundTrip) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 1000; ++i) {
    Twist xi;
    for (int k = 0; k < 6; ++k) xi(k) = u(rng);
    xi.tail<3>() *= 2.5 / std::max(1.0, xi.tail<3>().norm());  // θ < π
    const Pose M = se3Exp(xi);
    EXPECT_NEAR((se3Log(M) - xi).norm(), 0.0, 1e-9);
    EXPECT_NEAR((se3Exp(se3Log(M)).matrix() - M.matrix()).norm(), 0.0, 1e-9);
  }
  // Tiny twists go through the series branches.
  Twist tiny;
  tiny << 1e-9, -2e-9, 3e-9, 1e-10, 2e-10, -1e-10;
  EXPECT_NEAR((se3Log(se3Exp(tiny)) - tiny).norm(), 0.0, 1e-18);
}

TEST(Se3, ExpOfPureTranslationAndRotation) {
  Twist v = Twist::Zero();
  v.head<3>() << 0.1, -0.2, 0.3;
  const Pose M = se3Exp(v, 0.1);
  EXPECT_NEAR((M.translation() - Eigen::Vector3d(0.01, -0.02, 0.03)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((M.rotation() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-15);

  // A constant twist (v along x, w about z) moves the frame on a circle of
  // radius |v| / |w|: after half a turn it is 2 r away along y.
  Twist circle = Twist::Zero();
  circle(0) = 1.0;
  circle(5) = 1.0;
  const Pose half = se3Exp(circle, kPi);
  EXPECT_NEAR((half.translation() - Eigen::Vector3d(0, 2, 0)).norm(), 0.0, 1e-12);
}

TEST(Se3, ExpMatchesFineEulerIntegration) {
  Twist xi;
  xi << 0.12, -0.05, 0.08, 0.3, -0.2, 0.9;
  Pose M = Pose::Identity();
  const int steps = 100000;
  for (int i = 0; i < steps; ++i) {
    Pose d = Pose::Identity();
    d.linear() = thetaUToRotation(xi.tail<3>() / steps);
    d.translation() = xi.head<3>() / steps;
    M = M * d;
  }
  EXPECT_NEAR((M.matrix() - se3Exp(xi).matrix()).norm(), 0.0, 1e-5);
}

TEST(Se3, RowMajorRoundTripAndValidation) {
  Twist xi;
  xi << 0.1, 0.2, 0.3, 0.4, 0.5, 0.6;
  const Pose M = se3Exp(xi);
  const auto values = poseToRowMajor(M);
  EXPECT_DOUBLE_EQ(values[3], M.translation().x());
  EXPECT_DOUBLE_EQ(values[15], 1.0);
  EXPECT_NEAR((poseFromRowMajor(values).matrix() - M.matrix()).norm(), 0.0, 1e-15);
  auto bad = values;
  bad[0] *= 2.0;
  EXPECT_THROW(poseFromRowMajor(bad), std::invalid_argument);
  bad = values;
  bad[14] = 1.0;
  EXPECT_THROW(poseFromRowMajor(bad), std::invalid_argument);
  bad = values;
  bad[5] = std::nan("");
  EXPECT_THROW(poseFromRowMajor(bad), std::invalid_argument);
}

TEST(Se3, LookAtPointsTheOpticalAxisAtTheTarget) {
  const Eigen::Vector3d eye(0.05, -0.03, 0.3), target(0.01, 0.0, 0.0);
  for (double roll : {-3.0, 0.0, 1.0, 2.5}) {
    const Pose oMc = lookAt(eye, target, roll);
    const Eigen::Vector3d axis = oMc.rotation().col(2);
    EXPECT_NEAR((axis - (target - eye).normalized()).norm(), 0.0, 1e-12);
    EXPECT_NEAR(oMc.rotation().determinant(), 1.0, 1e-12);
    const Eigen::Vector3d cTarget = oMc.inverse() * target;
    EXPECT_NEAR(cTarget.x(), 0.0, 1e-12);
    EXPECT_NEAR(cTarget.y(), 0.0, 1e-12);
  }
  // The roll turns the image about the optical axis by exactly that angle.
  const Pose a = lookAt(eye, target, 0.0), b = lookAt(eye, target, 0.7);
  EXPECT_NEAR(rotationAngle(Pose(a.inverse() * b)), 0.7, 1e-12);
}

TEST(Se3, SkewIsTheCrossProduct) {
  const Eigen::Vector3d a(1, 2, 3), b(-4, 0.5, 2);
  EXPECT_NEAR((skew(a) * b - a.cross(b)).norm(), 0.0, 1e-15);
}

}  // namespace
}  // namespace hyperservo
