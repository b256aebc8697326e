#include "scene/procedural_object.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "util/seeded_random.h"

namespace hyperservo {

namespace {

// The distance of `point` from the line through `first` and `second`.
double offLine(const Eigen::Vector3d& point, const Eigen::Vector3d& first, const Eigen::Vector3d& second) {
  const Eigen::Vector3d along = second - first;
  return (point - first).cross(along).norm() / along.norm();
}

Eigen::Vector2d footprint(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector2d low = points[0].head<2>(), high = low;
  for (const Eigen::Vector3d& point : points) {
    low = low.cwiseMin(point.head<2>());
    high = high.cwiseMax(point.head<2>());
  }
  return high - low;
}

bool spacedAndOffLine(const std::vector<Eigen::Vector3d>& points, const ProceduralObjectOptions& options,
                      std::string* why) {
  const std::size_t count = points.size();
  for (std::size_t i = 0; i < count; ++i)
    for (std::size_t j = i + 1; j < count; ++j) {
      if ((points[i] - points[j]).norm() < options.minSpacing) {
        if (why) *why = "keypoints " + std::to_string(i + 1) + " and " + std::to_string(j + 1) + " are too close";
        return false;
      }
      for (std::size_t k = 0; k < count; ++k) {
        if (k == i || k == j || offLine(points[k], points[i], points[j]) >= options.minOffLine) continue;
        if (why) *why = "keypoint " + std::to_string(k + 1) + " lies on the line through two others";
        return false;
      }
    }
  return true;
}

void checkOptions(const ProceduralObjectOptions& options) {
  if (options.minKeypoints < 3 || options.maxKeypoints < options.minKeypoints)
    throw std::invalid_argument("procedural object: keypoints must be 3 or more, min <= max");
  if (options.minExtent <= 0 || options.maxExtent < options.minExtent)
    throw std::invalid_argument("procedural object: extents must be positive, min <= max");
  if (options.maxHeight < 0 || options.minSpacing < 0 || options.minOffLine < 0)
    throw std::invalid_argument("procedural object: height, spacing and off-line distance must not be negative");
}

}  // namespace

nlohmann::json proceduralOptionsJson(const ProceduralObjectOptions& options) {
  return {{"min_keypoints", options.minKeypoints}, {"max_keypoints", options.maxKeypoints},
          {"min_extent_m", options.minExtent},     {"max_extent_m", options.maxExtent},
          {"max_height_m", options.maxHeight},     {"planar_share", options.planarShare},
          {"min_spacing_m", options.minSpacing},   {"min_off_line_m", options.minOffLine}};
}

bool meetsProceduralRules(const ObjectModel& object, const ProceduralObjectOptions& options, std::string* why) {
  const int count = static_cast<int>(object.size());
  if (count < options.minKeypoints || count > options.maxKeypoints) {
    if (why) *why = std::to_string(count) + " keypoints";
    return false;
  }
  const std::vector<Eigen::Vector3d> points = object.points();
  const double extent = footprint(points).maxCoeff();
  if (extent < options.minExtent - 1e-9 || extent > options.maxExtent + 1e-9) {
    if (why) *why = "an extent of " + std::to_string(extent) + " m";
    return false;
  }
  for (const Eigen::Vector3d& point : points) {
    if (point.z() < -1e-12 || point.z() > options.maxHeight + 1e-12) {
      if (why) *why = "a keypoint at height " + std::to_string(point.z()) + " m";
      return false;
    }
  }
  return spacedAndOffLine(points, options, why);
}

ObjectModel proceduralObject(std::uint64_t seed, const ProceduralObjectOptions& options) {
  checkOptions(options);
  SeededRandom random(streamSeed(seed, 0, 71));
  const int count =
      options.minKeypoints + static_cast<int>(random.uniform(0, 1) * (options.maxKeypoints - options.minKeypoints + 1));
  const bool planar = random.uniform(0, 1) < options.planarShare;
  for (int attempt = 0; attempt < 2000; ++attempt) {
    // A footprint of the drawn extent and aspect, then heights for a 3D part.
    const double extent = random.uniform(options.minExtent, options.maxExtent);
    const double aspect = random.uniform(0.35, 1.0);
    const double height = planar ? 0.0 : random.uniform(std::min(0.01, options.maxHeight), options.maxHeight);
    std::vector<Eigen::Vector3d> points;
    for (int k = 0; k < count; ++k)
      points.emplace_back(random.uniform(0, 1), random.uniform(0, aspect), planar ? 0.0 : random.uniform(0, height));
    const Eigen::Vector2d size = footprint(points);
    if (size.maxCoeff() < 1e-6) continue;
    const double scale = extent / size.maxCoeff();
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (Eigen::Vector3d& point : points) point.head<2>() *= scale;
    for (const Eigen::Vector3d& point : points) centre += point.head<2>() / count;
    for (Eigen::Vector3d& point : points) point.head<2>() -= centre;
    if (!spacedAndOffLine(points, options, nullptr)) continue;
    nlohmann::json keypoints = nlohmann::json::array();
    for (int k = 0; k < count; ++k) {
      const Eigen::Vector3d& point = points[static_cast<std::size_t>(k)];
      keypoints.push_back({{"name", "k" + std::to_string(k + 1)}, {"position", {point.x(), point.y(), point.z()}}});
    }
    const std::string name = "procedural_" + std::to_string(seed);
    return ObjectModel::parse({{"name", name}, {"keypoints", keypoints}, {"appearance", {{"type", "procedural"}}}},
                              name);
  }
  throw std::invalid_argument("procedural object: no " + std::to_string(count) +
                              "-keypoint object meets the spacing and collinearity rules in 2000 draws");
}

}  // namespace hyperservo
