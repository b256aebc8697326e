#pragma once
// The pose of a set of 3D points in a camera from their pixels: OpenCV's
// solvePnP (SQPnP, EPnP and for four points AP3P, the best fit kept; where
// that fits poorly, the iterative solver and IPPE too; then Levenberg-Marquardt),
// and P3P's solutions for three.
//
//   std::optional<Pose> cMo = estimatePose(camera, object.points(), pixels);

#include "geometry/camera.h"
#include "geometry/se3.h"

#include <Eigen/Core>

#include <optional>
#include <vector>

namespace hyperservo {

// nullopt when a pixel is not finite or OpenCV finds no pose.
std::optional<Pose> estimatePose(const CameraModel& camera, const std::vector<Eigen::Vector3d>& points,
                                 const Eigen::VectorXd& pixels);
// Every pose PnP allows: with 3 points P3P's solutions (up to 4), else
// estimatePose's one (none where it fails).
std::vector<Pose> estimatePoses(const CameraModel& camera, const std::vector<Eigen::Vector3d>& points,
                                const Eigen::VectorXd& pixels);

}  // namespace hyperservo
