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
    const std::vector<double> d = root.numbers("distortion", 5);
    std::copy(d.begin(), d.end(), camera.distortion.begin());
  }
  return camera;
}

nlohmann::json CameraModel::toJsonObject() const {
  nlohmann::json j = {{"width", width}, {"height", height}, {"fx", fx}, {"fy", fy}, {"cx", cx}, {"cy", cy}};
  if (hasDistortion()) j["distortion"] = distortion;
  return j;
}

bool CameraModel::hasDistortion() const {
  for (double d : distortion)
    if (d != 0.0) return true;
  return false;
}

Eigen::Matrix3d CameraModel::intrinsicMatrix() const {
  Eigen::Matrix3d K;
  K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return K;
}

std::optional<Eigen::Vector2d> CameraModel::project(const Eigen::Vector3d& cP) const {
  if (!(cP.z() > 0.0)) return std::nullopt;
  double x = cP.x() / cP.z();
  double y = cP.y() / cP.z();
  if (hasDistortion()) {
    const auto& [k1, k2, p1, p2, k3] = distortion;
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    x = xd;
    y = yd;
  }
  return Eigen::Vector2d(fx * x + cx, fy * y + cy);
}

Eigen::Vector2d CameraModel::pixelToNormalized(const Eigen::Vector2d& uv) const {
  const double xd = (uv.x() - cx) / fx;
  const double yd = (uv.y() - cy) / fy;
  if (!hasDistortion()) return {xd, yd};
  // Fixed-point inversion of the distortion model, as cv::undistortPoints.
  const auto& [k1, k2, p1, p2, k3] = distortion;
  double x = xd, y = yd;
  for (int i = 0; i < 20; ++i) {
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    const double dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    x = (xd - dx) / radial;
    y = (yd - dy) / radial;
  }
  return {x, y};
}

bool CameraModel::inImage(const Eigen::Vector2d& uv) const {
  return uv.x() >= 0.0 && uv.y() >= 0.0 && uv.x() <= width - 1.0 && uv.y() <= height - 1.0;
}

Eigen::Matrix<double, 2, 6> pointInteractionMatrix(double x, double y, double Z) {
  Eigen::Matrix<double, 2, 6> L;
  L << -1.0 / Z, 0.0, x / Z, x * y, -(1.0 + x * x), y, 0.0, -1.0 / Z, y / Z, 1.0 + y * y, -x * y, -x;
  return L;
}

Projection projectPoints(const CameraModel& camera, const Pose& oMc, const std::vector<Eigen::Vector3d>& oPoints) {
  const Pose cMo = oMc.inverse();
  const Eigen::Index n = static_cast<Eigen::Index>(oPoints.size());
  Projection p;
  p.pixels.resize(2 * n);
  p.depths.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d cP = cMo * oPoints[i];
    p.depths(i) = cP.z();
    const auto uv = camera.project(cP);
    if (!uv) {
      p.allInFront = false;
      p.allInImage = false;
      // A point behind the camera has no pixel.
      p.pixels.segment<2>(2 * i) = Eigen::Vector2d(std::nan(""), std::nan(""));
      continue;
    }
    p.pixels.segment<2>(2 * i) = *uv;
    if (!camera.inImage(*uv)) p.allInImage = false;
  }
  return p;
}

}  // namespace hyperservo
