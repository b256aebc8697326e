#include "geometry/camera.h"

#include "geometry/camera_files.h"

#include "util/json_io.h"

#include <cmath>

namespace hyperservo {

CameraModel CameraModel::load(const std::string& file) { return loadCameraFile(file); }

CameraModel CameraModel::parse(const JsonField& root) {
  root.requireObject();
  CameraModel camera;
  camera.width = root.positiveInteger("width");
  camera.height = root.positiveInteger("height");
  camera.fx = root.positiveNumber("fx");
  camera.fy = root.positiveNumber("fy");
  camera.cx = root.number("cx");
  camera.cy = root.number("cy");
  if (root.has("distortion")) {
    const std::vector<double> coefficients = root.numbers("distortion", 5);
    std::copy(coefficients.begin(), coefficients.end(), camera.distortion.begin());
  }
  return camera;
}

nlohmann::json CameraModel::toJsonObject() const {
  nlohmann::json document = {{"width", width}, {"height", height}, {"fx", fx}, {"fy", fy}, {"cx", cx}, {"cy", cy}};
  if (hasDistortion()) document["distortion"] = distortion;
  return document;
}

bool CameraModel::hasDistortion() const {
  for (double d : distortion)
    if (d != 0.0) return true;
  return false;
}

Eigen::Matrix3d CameraModel::intrinsicMatrix() const {
  Eigen::Matrix3d intrinsics;
  intrinsics << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return intrinsics;
}

std::optional<Eigen::Vector2d> CameraModel::project(const Eigen::Vector3d& cP) const {
  if (!(cP.z() > 0.0)) return std::nullopt;
  double xNorm = cP.x() / cP.z();
  double yNorm = cP.y() / cP.z();
  if (hasDistortion()) {
    const auto& [k1, k2, p1, p2, k3] = distortion;
    const double r2 = xNorm * xNorm + yNorm * yNorm;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double xd = xNorm * radial + 2.0 * p1 * xNorm * yNorm + p2 * (r2 + 2.0 * xNorm * xNorm);
    const double yd = yNorm * radial + p1 * (r2 + 2.0 * yNorm * yNorm) + 2.0 * p2 * xNorm * yNorm;
    xNorm = xd;
    yNorm = yd;
  }
  return Eigen::Vector2d(fx * xNorm + cx, fy * yNorm + cy);
}

Eigen::Vector2d CameraModel::pixelToNormalized(const Eigen::Vector2d& uv) const {
  const double xd = (uv.x() - cx) / fx;
  const double yd = (uv.y() - cy) / fy;
  if (!hasDistortion()) return {xd, yd};
  // Fixed-point inversion of the distortion model, as cv::undistortPoints.
  const auto& [k1, k2, p1, p2, k3] = distortion;
  double xNorm = xd, yNorm = yd;
  for (int i = 0; i < 20; ++i) {
    const double r2 = xNorm * xNorm + yNorm * yNorm;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dx = 2.0 * p1 * xNorm * yNorm + p2 * (r2 + 2.0 * xNorm * xNorm);
    const double dy = p1 * (r2 + 2.0 * yNorm * yNorm) + 2.0 * p2 * xNorm * yNorm;
    xNorm = (xd - dx) / radial;
    yNorm = (yd - dy) / radial;
  }
  return {xNorm, yNorm};
}

bool CameraModel::inImage(const Eigen::Vector2d& uv) const {
  return uv.x() >= 0.0 && uv.y() >= 0.0 && uv.x() <= width - 1.0 && uv.y() <= height - 1.0;
}

Eigen::Matrix<double, 2, 6> pointInteractionMatrix(double xNorm, double yNorm, double depth) {
  Eigen::Matrix<double, 2, 6> interaction;
  interaction << -1.0 / depth, 0.0, xNorm / depth, xNorm * yNorm, -(1.0 + xNorm * xNorm), yNorm, 0.0, -1.0 / depth,
      yNorm / depth, 1.0 + yNorm * yNorm, -xNorm * yNorm, -xNorm;
  return interaction;
}

Projection projectPoints(const CameraModel& camera, const Pose& oMc, const std::vector<Eigen::Vector3d>& oPoints) {
  const Pose cMo = oMc.inverse();
  const Eigen::Index count = static_cast<Eigen::Index>(oPoints.size());
  Projection projection;
  projection.pixels.resize(2 * count);
  projection.depths.resize(count);
  for (Eigen::Index i = 0; i < count; ++i) {
    const Eigen::Vector3d cP = cMo * oPoints[i];
    projection.depths(i) = cP.z();
    const auto uv = camera.project(cP);
    if (!uv) {
      projection.allInFront = false;
      projection.allInImage = false;
      // A point behind the camera has no pixel.
      projection.pixels.segment<2>(2 * i) = Eigen::Vector2d(std::nan(""), std::nan(""));
      continue;
    }
    projection.pixels.segment<2>(2 * i) = *uv;
    if (!camera.inImage(*uv)) projection.allInImage = false;
  }
  return projection;
}

}  // namespace hyperservo
