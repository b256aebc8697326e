#pragma once
// The object's pose in a camera from its keypoints' pixels (geometry/pnp.h on
// the object's keypoints), for every layer that reads poses from images.
//
//   std::optional<Pose> cMo = estimateObjectPose(camera, object, observation.pixels);

#include "geometry/pnp.h"
#include "scene/object_model.h"

namespace hyperservo {

// nullopt when a pixel is not finite or OpenCV finds no pose.
std::optional<Pose> estimateObjectPose(const CameraModel& camera, const ObjectModel& object,
                                       const Eigen::VectorXd& pixels);
// Every pose PnP allows: with 3 keypoints P3P's solutions (up to 4), else
// estimateObjectPose's one (none where it fails).
std::vector<Pose> estimateObjectPoses(const CameraModel& camera, const ObjectModel& object,
                                      const Eigen::VectorXd& pixels);

}  // namespace hyperservo
