#include "control/pbvs_pnp.h"

namespace hyperservo {

PbvsPnpController::PbvsPnpController(const CameraModel& camera, const ObjectModel& object, double lambda)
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
