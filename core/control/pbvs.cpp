#include "control/pbvs.h"

namespace hyperservo {

Twist pbvsVelocity(const Pose& dMc, double lambda) {
  Twist twist;
  twist.head<3>() = -lambda * dMc.rotation().transpose() * dMc.translation();
  twist.tail<3>() = -lambda * rotationToThetaU(dMc.rotation());
  return twist;
}

Twist PbvsController::velocity(const ServoState& state) { return pbvsVelocity(dMo_ * state.oMc, lambda_); }

PbvsCentroidController::PbvsCentroidController(const ObjectModel& object, double lambda)
    : lambda_(lambda), oCentroid_(object.centroid()) {}

void PbvsCentroidController::setDesired(const DesiredObservation& desired) { dMo_ = desired.oMd.inverse(); }

Twist PbvsCentroidController::velocity(const ServoState& state) {
  const Pose cMo = state.oMc.inverse();
  const Pose dMc = dMo_ * state.oMc;
  const Eigen::Vector3d cTo = cMo * oCentroid_;
  const Eigen::Vector3d dTo = dMo_ * oCentroid_;
  const Eigen::Vector3d thetaU = rotationToThetaU(dMc.rotation());
  Twist twist;
  twist.head<3>() = -lambda_ * ((dTo - cTo) + skew(cTo) * thetaU);
  twist.tail<3>() = -lambda_ * thetaU;
  return twist;
}

}  // namespace hyperservo
