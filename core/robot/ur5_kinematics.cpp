#include "robot/ur5_kinematics.h"

#include <Eigen/Dense>

#include <cmath>

namespace hyperservo {

DhParameters DhParameters::ur5() {
  // Universal Robots' published DH table for the UR5 (metres, radians).
  DhParameters p;
  p.a << 0, -0.425, -0.39225, 0, 0, 0;
  p.d << 0.089159, 0, 0, 0.10915, 0.09465, 0.0823;
  p.alpha << M_PI / 2, 0, 0, M_PI / 2, -M_PI / 2, 0;
  return p;
}

namespace {

Pose dhTransform(double theta, double d, double a, double alpha) {
  Pose T = Pose::Identity();
  const double ct = std::cos(theta), st = std::sin(theta), ca = std::cos(alpha), sa = std::sin(alpha);
  T.matrix() << ct, -st * ca, st * sa, a * ct,  //
      st, ct * ca, -ct * sa, a * st,            //
      0, sa, ca, d,                             //
      0, 0, 0, 1;
  return T;
}

}  // namespace

Pose Ur5Kinematics::forward(const Joints& q) const {
  Pose T = Pose::Identity();
  for (int i = 0; i < 6; ++i) T = T * dhTransform(q(i), dh_.d(i), dh_.a(i), dh_.alpha(i));
  return T;
}

std::array<Pose, 7> Ur5Kinematics::jointFrames(const Joints& q) const {
  std::array<Pose, 7> frames;
  frames[0] = Pose::Identity();
  for (int i = 0; i < 6; ++i) frames[i + 1] = frames[i] * dhTransform(q(i), dh_.d(i), dh_.a(i), dh_.alpha(i));
  return frames;
}

Matrix6d Ur5Kinematics::jacobian(const Joints& q) const {
  const std::array<Pose, 7> frames = jointFrames(q);
  const Eigen::Vector3d pe = frames[6].translation();
  Matrix6d J;
  for (int i = 0; i < 6; ++i) {
    // Joint i turns about z of frame i (frame i-1 in the textbook's 1-based count).
    const Eigen::Vector3d z = frames[i].linear().col(2), p = frames[i].translation();
    J.block<3, 1>(0, i) = z.cross(pe - p);
    J.block<3, 1>(3, i) = z;
  }
  return J;
}

Joints Ur5Kinematics::jointVelocity(const Joints& q, const Twist& flangeTwist, double damping) const {
  const Matrix6d J = jacobian(q);
  const Matrix6d JJt = J * J.transpose() + damping * damping * Matrix6d::Identity();
  return J.transpose() * JJt.ldlt().solve(flangeTwist);
}

std::optional<Joints> Ur5Kinematics::inverse(const Pose& bMe, const Joints& seed) const {
  Joints q = seed;
  for (int iteration = 0; iteration < 500; ++iteration) {
    const Pose current = forward(q);
    Twist error;
    error.head<3>() = bMe.translation() - current.translation();
    error.tail<3>() = current.linear() * rotationToThetaU(current.linear().transpose() * bMe.linear());
    if (error.head<3>().norm() < 1e-6 && error.tail<3>().norm() < 1e-6) return q;
    q += jointVelocity(q, error, 1e-3);
    // The same joint angle nearest the seed, so the arm does not wind up.
    for (int i = 0; i < 6; ++i) q(i) = seed(i) + std::remainder(q(i) - seed(i), 2 * M_PI);
  }
  return std::nullopt;
}

Joints Ur5Kinematics::lookingDown() {
  Joints q;
  q << 0, -M_PI / 2, M_PI / 2, -M_PI / 2, -M_PI / 2, 0;
  return q;
}

}  // namespace hyperservo
