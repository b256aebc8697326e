#pragma once
// An object's 3D feature points (the paper's "3D model") and its appearance.
//
//   ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
//   Eigen::Vector3d c = tag.centroid();

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace hyperservo {

struct Keypoint {
  std::string name;
  Eigen::Vector3d position;  // metres, object frame
  std::string color;         // "#rrggbb"; an object file may leave it out
};

// The colour of keypoint `index` when the object file gives none.
std::string defaultKeypointColor(std::size_t index);

struct ObjectModel {
  std::string name;
  std::vector<Keypoint> keypoints;
  // Free-form description for renderers (tag family and id, plate, mesh...).
  nlohmann::json appearance = nlohmann::json::object();
  // Axis-aligned box (object frame) used as the object's collision body.
  Eigen::Vector3d collisionMin = Eigen::Vector3d::Zero();
  Eigen::Vector3d collisionMax = Eigen::Vector3d::Zero();
  std::string sourceFile;

  // Throws InputError naming the file and field: not JSON, missing or
  // mistyped fields, non-finite numbers, fewer than 3 keypoints, duplicate
  // names, keypoints all on one line.
  static ObjectModel load(const std::string& file);
  static ObjectModel parse(const nlohmann::json& document, const std::string& file);
  // A built-in name ("apriltag", "charging_port", "toy_horse", "water_cup") or a file path.
  static ObjectModel loadByNameOrPath(const std::string& nameOrPath);
  static std::vector<std::string> builtInNames();

  // The object file's JSON (loadable again by parse()).
  nlohmann::json toJson() const;

  std::size_t size() const { return keypoints.size(); }
  std::vector<Eigen::Vector3d> points() const;
  Eigen::Vector3d centroid() const;
  // The unit normal (object frame) of the plane every keypoint lies on,
  // within toleranceM; none for an object whose keypoints span 3D.
  std::optional<Eigen::Vector3d> planeNormal(double toleranceM = 1e-3) const;
};

}  // namespace hyperservo
