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

ObjectModel ObjectModel::parse(const nlohmann::json& j, const std::string& file) {
  const JsonField root(j, file, "");
  root.requireObject();
  ObjectModel model;
  model.sourceFile = file;
  model.name = root.string("name");
  if (model.name.empty()) root.member("name").fail("must not be empty");

  const JsonField list = root.member("keypoints");
  const std::size_t n = list.arraySize();
  if (n < 3) list.fail("needs at least 3 keypoints, got " + std::to_string(n));
  std::set<std::string> names;
  static const std::regex colorPattern("^#[0-9a-fA-F]{6}$");
  for (std::size_t i = 0; i < n; ++i) {
    const JsonField entry = list.element(i);
    entry.requireObject();
    Keypoint k;
    k.name = entry.string("name");
    if (k.name.empty()) entry.member("name").fail("must not be empty");
    if (!names.insert(k.name).second) {
      entry.member("name").fail("duplicate keypoint name \"" + k.name + "\"");
    }
    const std::vector<double> p = entry.numbers("position", 3);
    k.position = Eigen::Vector3d(p[0], p[1], p[2]);
    if (entry.has("color")) {
      k.color = entry.string("color");
      if (!std::regex_match(k.color, colorPattern)) {
        entry.member("color").fail("expected \"#rrggbb\", got \"" + k.color + "\"");
      }
    } else {
      k.color = defaultKeypointColor(i);
    }
    model.keypoints.push_back(k);
  }

  // Points on one line leave the rotation about that line unobservable.
  const Eigen::Vector3d a = model.keypoints[0].position;
  double largestArea = 0.0;
  for (std::size_t i = 1; i < n; ++i)
    for (std::size_t k = i + 1; k < n; ++k)
      largestArea =
          std::max(largestArea, (model.keypoints[i].position - a).cross(model.keypoints[k].position - a).norm());
  if (largestArea < 1e-8) list.fail("keypoints all lie on one line; a pose cannot be recovered");

  if (root.has("appearance")) {
    root.member("appearance").requireObject();
    model.appearance = j.at("appearance");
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

std::vector<std::string> ObjectModel::builtInNames() { return {"apriltag", "charging_port", "toy_horse"}; }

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
  nlohmann::json j;
  j["name"] = name;
  j["keypoints"] = nlohmann::json::array();
  for (const Keypoint& k : keypoints) {
    j["keypoints"].push_back(
        {{"name", k.name}, {"position", {k.position.x(), k.position.y(), k.position.z()}}, {"color", k.color}});
  }
  j["appearance"] = appearance;
  j["collision_box"] = {{"min", {collisionMin.x(), collisionMin.y(), collisionMin.z()}},
                        {"max", {collisionMax.x(), collisionMax.y(), collisionMax.z()}}};
  return j;
}

std::vector<Eigen::Vector3d> ObjectModel::points() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(keypoints.size());
  for (const auto& k : keypoints) out.push_back(k.position);
  return out;
}

Eigen::Vector3d ObjectModel::centroid() const {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& k : keypoints) c += k.position;
  return c / static_cast<double>(keypoints.size());
}

std::optional<Eigen::Vector3d> ObjectModel::planeNormal(double toleranceM) const {
  const Eigen::Vector3d c = centroid();
  Eigen::Matrix3Xd centred(3, keypoints.size());
  for (std::size_t k = 0; k < keypoints.size(); ++k)
    centred.col(static_cast<Eigen::Index>(k)) = keypoints[k].position - c;
  const Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(centred, Eigen::ComputeFullU);
  // The smallest singular value over sqrt(n): the RMS distance off the best plane.
  const double offPlane = svd.singularValues()(2) / std::sqrt(static_cast<double>(keypoints.size()));
  if (offPlane > toleranceM) return std::nullopt;
  return Eigen::Vector3d(svd.matrixU().col(2));
}

}  // namespace hyperservo
