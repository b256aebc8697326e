#pragma once
// Pinhole camera with optional OpenCV radial-tangential distortion.
//
//   CameraModel camera = CameraModel::load("resources/cameras/default.json");
//   std::optional<Eigen::Vector2d> uv = camera.project(cP);  // nullopt behind the camera

#include "geometry/se3.h"
#include "util/json_io.h"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace hyperservo {

struct CameraModel {
  int width = 640;
  int height = 480;
  double fx = 415.7;
  double fy = 415.7;
  double cx = 320.0;
  double cy = 240.0;
  // k1, k2, p1, p2, k3 (OpenCV order); all zero for the simulated camera.
  std::array<double, 5> distortion{0, 0, 0, 0, 0};

  // The DESIGN default: a PyBullet camera with a 60° vertical field of view.
  static CameraModel defaultCamera() { return CameraModel{}; }
  // Our JSON, or OpenCV, ROS or ViSP files (geometry/camera_files.h).
  // Throws InputError naming the file and field.
  static CameraModel load(const std::string& file);
  // The same fields inside a larger document (a project file).
  static CameraModel parse(const JsonField& field);
  nlohmann::json toJsonObject() const;
  std::string toJson() const { return toJsonObject().dump(2) + "\n"; }

  bool hasDistortion() const;
  Eigen::Matrix3d intrinsicMatrix() const;

  // Pixel of a point given in the camera frame; nullopt when Z <= 0.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& cP) const;
  // Normalized (undistorted) image coordinates of a pixel: x = X/Z, y = Y/Z.
  Eigen::Vector2d pixelToNormalized(const Eigen::Vector2d& uv) const;
  bool inImage(const Eigen::Vector2d& uv) const;
};

// Interaction matrix of a normalized image point (xNorm, yNorm) at depth Z
// (Chaumette & Hutchinson 2006, eq. 11): d(x, y)/dt = L [v; w].
Eigen::Matrix<double, 2, 6> pointInteractionMatrix(double xNorm, double yNorm, double depth);

// Projections of object points into a camera at pose oMc.
struct Projection {
  Eigen::VectorXd pixels;  // (u1, v1, u2, v2, ...), 2n
  Eigen::VectorXd depths;  // Z of each point in the camera frame, n
  bool allInFront = true;  // every Z > 0
  bool allInImage = true;  // every point in front and inside the image
};
Projection projectPoints(const CameraModel& camera, const Pose& oMc, const std::vector<Eigen::Vector3d>& oPoints);

}  // namespace hyperservo
