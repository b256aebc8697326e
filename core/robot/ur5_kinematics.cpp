#include "robot/ur5_kinematics.h"

#include <Eigen/Dense>

#include <cmath>

namespace hyperservo {

DhParameters DhParameters::ur5() {
  // Universal Robots' published DH table for the UR5 (metres, radians).
  DhParameters params;
  params.a << 0, -0.425, -0.39225, 0, 0, 0;
  params.d << 0.089159, 0, 0, 0.10915, 0.09465, 0.0823;
  params.alpha << M_PI / 2, 0, 0, M_PI / 2, -M_PI / 2, 0;
  return params;
}

namespace {

Pose dhTransform(double theta, double linkOffset, double linkLength, double alpha) {
  Pose transform = Pose::Identity();
  const double ct = std::cos(theta), st = std::sin(theta), ca = std::cos(alpha), sa = std::sin(alpha);
  transform.matrix() << ct, -st * ca, st * sa, linkLength * ct,  //
      st, ct * ca, -ct * sa, linkLength * st,                    //
      0, sa, ca, linkOffset,                                     //
      0, 0, 0, 1;
  return transform;
}

}  // namespace

Pose Ur5Kinematics::forward(const Joints& joints) const {
  Pose transform = Pose::Identity();
  for (int i = 0; i < 6; ++i) transform = transform * dhTransform(joints(i), dh_.d(i), dh_.a(i), dh_.alpha(i));
  return transform;
}

std::array<Pose, 7> Ur5Kinematics::jointFrames(const Joints& joints) const {
  std::array<Pose, 7> frames;
  frames[0] = Pose::Identity();
  for (int i = 0; i < 6; ++i) frames[i + 1] = frames[i] * dhTransform(joints(i), dh_.d(i), dh_.a(i), dh_.alpha(i));
  return frames;
}

Matrix6d Ur5Kinematics::jacobian(const Joints& joints) const {
  const std::array<Pose, 7> frames = jointFrames(joints);
  const Eigen::Vector3d pe = frames[6].translation();
  Matrix6d jacobianMatrix;
  for (int i = 0; i < 6; ++i) {
    // Joint i turns about z of frame i (frame i-1 in the textbook's 1-based count).
    const Eigen::Vector3d axis = frames[i].linear().col(2), origin = frames[i].translation();
    jacobianMatrix.block<3, 1>(0, i) = axis.cross(pe - origin);
    jacobianMatrix.block<3, 1>(3, i) = axis;
  }
  return jacobianMatrix;
}

Joints Ur5Kinematics::jointVelocity(const Joints& joints, const Twist& flangeTwist, double damping) const {
  const Matrix6d jacobianMatrix = jacobian(joints);
  const Matrix6d JJt = jacobianMatrix * jacobianMatrix.transpose() + damping * damping * Matrix6d::Identity();
  return jacobianMatrix.transpose() * JJt.ldlt().solve(flangeTwist);
}

std::optional<Joints> Ur5Kinematics::inverse(const Pose& bMe, const Joints& seed) const {
  Joints joints = seed;
  for (int iteration = 0; iteration < 500; ++iteration) {
    const Pose current = forward(joints);
    Twist error;
    error.head<3>() = bMe.translation() - current.translation();
    error.tail<3>() = current.linear() * rotationToThetaU(current.linear().transpose() * bMe.linear());
    if (error.head<3>().norm() < 1e-6 && error.tail<3>().norm() < 1e-6) return joints;
    joints += jointVelocity(joints, error, 1e-3);
    // The same joint angle nearest the seed, so the arm does not wind up.
    for (int i = 0; i < 6; ++i) joints(i) = seed(i) + std::remainder(joints(i) - seed(i), 2 * M_PI);
  }
  return std::nullopt;
}

Joints Ur5Kinematics::lookingDown() {
  Joints joints;
  joints << 0, -M_PI / 2, M_PI / 2, -M_PI / 2, -M_PI / 2, 0;
  return joints;
}

}  // namespace hyperservo
