#include "scene/object_pose.h"

namespace hyperservo {

std::optional<Pose> estimateObjectPose(const CameraModel& camera, const ObjectModel& object,
                                       const Eigen::VectorXd& pixels) {
  return estimatePose(camera, object.points(), pixels);
}

std::vector<Pose> estimateObjectPoses(const CameraModel& camera, const ObjectModel& object,
                                      const Eigen::VectorXd& pixels) {
  return estimatePoses(camera, object.points(), pixels);
}

}  // namespace hyperservo
