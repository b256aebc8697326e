#pragma once
#include "control/controller.h"
#include "scene/object_pose.h"

#include <optional>
#include <vector>

namespace hyperservo {

// PBVS on poses estimated by PnP from the observed keypoints, at the desired
// pose (once) and at each step: the paper's strongest classical baseline.
// When PnP fails at a step the camera holds still.
class PbvsPnpController : public Controller {
 public:
  PbvsPnpController(const CameraModel& camera, const ObjectModel& object, double lambda);
  std::string name() const override { return "pbvs-pnp"; }
  void setDesired(const DesiredObservation& desired) override;
  Twist velocity(const ServoState& state) override;

 private:
  CameraModel camera_;
  ObjectModel object_;
  double lambda_;
  std::optional<Pose> dMo_;
};

}  // namespace hyperservo
