#pragma once
// UR5 kinematics from its public (standard) Denavit-Hartenberg parameters:
// the flange pose bMe and the geometric Jacobian (flange twist in the base
// frame: linear velocity of the flange origin, then angular velocity).
//
//   Ur5Kinematics ur5;
//   Pose bMe = ur5.forward(q);
//   Eigen::Matrix<double, 6, 6> J = ur5.jacobian(q);   // [v; w]_b = J qdot
//   std::optional<Joints> q1 = ur5.inverse(bMeTarget, q);  // numeric, from q

#include "geometry/se3.h"

#include <array>
#include <optional>

namespace hyperservo {

using Joints = Eigen::Matrix<double, 6, 1>;

struct DhParameters {
  Joints a, d, alpha;
  static DhParameters ur5();
};

class Ur5Kinematics {
 public:
  explicit Ur5Kinematics(DhParameters dh = DhParameters::ur5()) : dh_(dh) {}
  Pose forward(const Joints& joints) const;
  // The base frame, then the frame after each joint; frames[6] is the flange
  // (forward(joints)). Where the links are, for drawing the arm.
  std::array<Pose, 7> jointFrames(const Joints& joints) const;
  Matrix6d jacobian(const Joints& joints) const;
  // Damped least-squares joint velocity for a base-frame flange twist.
  Joints jointVelocity(const Joints& joints, const Twist& flangeTwist, double damping = 0.01) const;
  // Iterative inverse kinematics from `seed`; nullopt when it does not reach
  // bMe within 1e-6 m / 1e-6 rad.
  std::optional<Joints> inverse(const Pose& bMe, const Joints& seed) const;
  // The UR5's "home looking down" joint configuration used by the simulator.
  static Joints lookingDown();

 private:
  DhParameters dh_;
};

}  // namespace hyperservo
