#pragma once
// Rigid-body geometry on SE(3), after ViSP's frame-explicit naming: `aMb` is
// the pose of frame b expressed in frame a, so `cMo = cMw * wMo` reads by eye.
//
//   Pose oMd = lookAt(eye, target, roll);
//   Pose dMc = oMd.inverse() * oMc;
//   Eigen::Vector3d thetaU = rotationToThetaU(dMc.rotation());

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>

namespace hyperservo {

using Pose = Eigen::Isometry3d;
// Camera twist [v; w]: linear velocity (m/s) then angular velocity (rad/s).
using Twist = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Skew-symmetric matrix [a]x with [a]x b = a x b, for a = `vector`.
Eigen::Matrix3d skew(const Eigen::Vector3d& vector);

// Axis-angle vector θu of a rotation matrix, θ in [0, π]. Stable near 0 and π.
Eigen::Vector3d rotationToThetaU(const Eigen::Matrix3d& rotation);
// Rodrigues: rotation matrix of the axis-angle vector θu.
Eigen::Matrix3d thetaUToRotation(const Eigen::Vector3d& thetaU);

// SE(3) exponential of a twist [v; w] applied for `dt` seconds: the
// displacement of a frame moving with constant body twist (ViSP's
// vpExponentialMap::direct). Integration step: oMc <- oMc * exp(twist, dt).
Pose se3Exp(const Twist& twist, double dt = 1.0);
// Inverse of se3Exp with dt = 1: the constant twist that produces `pose` in 1 s.
Twist se3Log(const Pose& pose);

// Rotation angle of `pose` (θ of its θu), in radians.
double rotationAngle(const Pose& pose);

// Pose from 16 numbers, row-major 4x4 (the JSON pose format). Throws
// std::invalid_argument when the last row is not (0 0 0 1) or the rotation
// is not orthonormal within `tolerance`.
Pose poseFromRowMajor(const std::array<double, 16>& values, double tolerance = 1e-6);
std::array<double, 16> poseToRowMajor(const Pose& pose);

// Camera pose whose optical axis (+z) looks from `eye` at `target`, turned by
// `roll` radians about that axis. Both points are in the same frame.
Pose lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll);

}  // namespace hyperservo
