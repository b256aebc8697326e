#pragma once
#include "control/controller.h"

#include <optional>
#include <vector>

namespace hyperservo {

// Pose of the object in a camera from observed pixels (cv::solvePnP, SQPnP
// then Levenberg-Marquardt refinement). nullopt when OpenCV finds none.
std::optional<Pose> estimateObjectPose(const CameraModel& camera, const ObjectModel& object,
                                       const Eigen::VectorXd& pixels);
// Every pose PnP allows: with 3 keypoints P3P's solutions (up to 4), else
// estimateObjectPose's one (none where it fails).
std::vector<Pose> estimateObjectPoses(const CameraModel& camera, const ObjectModel& object,
                                      const Eigen::VectorXd& pixels);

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
