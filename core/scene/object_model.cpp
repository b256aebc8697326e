#include "scene/object_model.h"

#include "util/json_io.h"
#include "util/resources.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <cmath>

#include <filesystem>
#include <regex>
#include <set>

namespace hyperservo {

std::string defaultKeypointColor(std::size_t index) {
  // Sasha Trubetskoy's 20 distinct colours, first ten: what labelers show.
  static const char* const palette[] = {"#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4",
                                        "#42d4f4", "#f032e6", "#bfef45", "#fabed4", "#469990"};
  return palette[index % (sizeof palette / sizeof palette[0])];
}

namespace {
// Padding of the collision box around the keypoints when the file gives none.
constexpr double kCollisionPadding = 0.01;
}  // namespace

ObjectModel ObjectModel::load(const std::string& file) {
  const JsonDocument doc = JsonDocument::load(file);
  return parse(doc.root().raw(), file);
}

ObjectModel ObjectModel::parse(const nlohmann::json& document, const std::string& file) {
  const JsonField root(document, file, "");
  root.requireObject();
  ObjectModel model;
  model.sourceFile = file;
  model.name = root.string("name");
  if (model.name.empty()) root.member("name").fail("must not be empty");

  const JsonField list = root.member("keypoints");
  const std::size_t count = list.arraySize();
  if (count < 3) list.fail("needs at least 3 keypoints, got " + std::to_string(count));
  std::set<std::string> names;
  static const std::regex colorPattern("^#[0-9a-fA-F]{6}$");
  for (std::size_t i = 0; i < count; ++i) {
    const JsonField entry = list.element(i);
    entry.requireObject();
    Keypoint keypoint;
    keypoint.name = entry.string("name");
    if (keypoint.name.empty()) entry.member("name").fail("must not be empty");
    if (!names.insert(keypoint.name).second) {
      entry.member("name").fail("duplicate keypoint name \"" + keypoint.name + "\"");
    }
    const std::vector<double> position = entry.numbers("position", 3);
    keypoint.position = Eigen::Vector3d(position[0], position[1], position[2]);
    if (entry.has("color")) {
      keypoint.color = entry.string("color");
      if (!std::regex_match(keypoint.color, colorPattern)) {
        entry.member("color").fail("expected \"#rrggbb\", got \"" + keypoint.color + "\"");
      }
    } else {
      keypoint.color = defaultKeypointColor(i);
    }
    model.keypoints.push_back(keypoint);
  }

  // Points on one line leave the rotation about that line unobservable.
  const Eigen::Vector3d first = model.keypoints[0].position;
  double largestArea = 0.0;
  for (std::size_t i = 1; i < count; ++i)
    for (std::size_t k = i + 1; k < count; ++k)
      largestArea = std::max(largestArea,
                             (model.keypoints[i].position - first).cross(model.keypoints[k].position - first).norm());
  if (largestArea < 1e-8) list.fail("keypoints all lie on one line; a pose cannot be recovered");

  if (root.has("appearance")) {
    root.member("appearance").requireObject();
    model.appearance = document.at("appearance");
  }

  Eigen::Vector3d lo = model.keypoints[0].position, hi = lo;
  for (const auto& k : model.keypoints) {
    lo = lo.cwiseMin(k.position);
    hi = hi.cwiseMax(k.position);
  }
  model.collisionMin = lo.array() - kCollisionPadding;
  model.collisionMax = hi.array() + kCollisionPadding;
  model.collisionMin.z() = std::min(0.0, lo.z());  // the object rests on the table (z = 0)
  model.collisionMax.z() = std::max(hi.z(), model.collisionMin.z() + 0.002);
  if (root.has("collision_box")) {
    const JsonField box = root.member("collision_box");
    box.requireObject();
    const std::vector<double> mn = box.numbers("min", 3);
    const std::vector<double> mx = box.numbers("max", 3);
    model.collisionMin = Eigen::Vector3d(mn[0], mn[1], mn[2]);
    model.collisionMax = Eigen::Vector3d(mx[0], mx[1], mx[2]);
    if ((model.collisionMax - model.collisionMin).minCoeff() <= 0.0) {
      box.fail("max must exceed min on every axis");
    }
  }
  return model;
}

std::vector<std::string> ObjectModel::builtInNames() { return {"apriltag", "charging_port", "toy_horse", "water_cup"}; }

ObjectModel ObjectModel::loadByNameOrPath(const std::string& nameOrPath) {
  for (const std::string& builtIn : builtInNames()) {
    if (nameOrPath == builtIn) return load(resourcePath("objects/" + builtIn + ".json"));
  }
  if (!std::filesystem::exists(nameOrPath)) {
    std::string known;
    for (const std::string& b : builtInNames()) known += (known.empty() ? "" : ", ") + b;
    throw InputError(nameOrPath + ": no such object file, and not a built-in object (" + known + ")");
  }
  return load(nameOrPath);
}

nlohmann::json ObjectModel::toJson() const {
  nlohmann::json document;
  document["name"] = name;
  document["keypoints"] = nlohmann::json::array();
  for (const Keypoint& k : keypoints) {
    document["keypoints"].push_back(
        {{"name", k.name}, {"position", {k.position.x(), k.position.y(), k.position.z()}}, {"color", k.color}});
  }
  document["appearance"] = appearance;
  document["collision_box"] = {{"min", {collisionMin.x(), collisionMin.y(), collisionMin.z()}},
                               {"max", {collisionMax.x(), collisionMax.y(), collisionMax.z()}}};
  return document;
}

std::vector<Eigen::Vector3d> ObjectModel::points() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(keypoints.size());
  for (const auto& k : keypoints) out.push_back(k.position);
  return out;
}

Eigen::Vector3d ObjectModel::centroid() const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& k : keypoints) sum += k.position;
  return sum / static_cast<double>(keypoints.size());
}

std::optional<Eigen::Vector3d> ObjectModel::planeNormal(double toleranceM) const {
  const Eigen::Vector3d centre = centroid();
  Eigen::Matrix3Xd centred(3, keypoints.size());
  for (std::size_t k = 0; k < keypoints.size(); ++k)
    centred.col(static_cast<Eigen::Index>(k)) = keypoints[k].position - centre;
  const Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(centred, Eigen::ComputeFullU);
  // The smallest singular value over sqrt(n): the RMS distance off the best plane.
  const double offPlane = svd.singularValues()(2) / std::sqrt(static_cast<double>(keypoints.size()));
  if (offPlane > toleranceM) return std::nullopt;
  return Eigen::Vector3d(svd.matrixU().col(2));
}

}  // namespace hyperservo
