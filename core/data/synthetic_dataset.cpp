#include "data/synthetic_dataset.h"

#include "data/annotations.h"
#include "render/renderer.h"
#include "scene/episode_sampler.h"
#include "util/errors.h"
#include "util/json_io.h"
#include "util/stage_clock.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

namespace hyperservo {

namespace fs = std::filesystem;

namespace {

// A camera anywhere over the table: its line of sight to a point near the
// centroid `anglesDeg` off the table's normal `up`, from any side, at any
// roll and distance in [nearest, farthest], every keypoint in the image.
Pose sampleViewFromAround(SeededRandom& random, const ObjectModel& object, const CameraModel& camera,
                          const Eigen::Vector3d& up, const std::pair<double, double>& anglesDeg, double nearest,
                          double farthest) {
  const Eigen::Quaterniond toWorld = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), up.normalized());
  const std::vector<Eigen::Vector3d> points = object.points();
  for (int attempt = 0; attempt < 10000; ++attempt) {
    const double tilt = random.uniform(anglesDeg.first, anglesDeg.second) * M_PI / 180.0;
    const double azimuth = random.uniform(-M_PI, M_PI);
    const Eigen::Vector3d towardsEye = toWorld * Eigen::Vector3d(std::sin(tilt) * std::cos(azimuth),
                                                                 std::sin(tilt) * std::sin(azimuth), std::cos(tilt));
    const Eigen::Vector3d target =
        object.centroid() + toWorld * Eigen::Vector3d(random.uniform(-0.02, 0.02), random.uniform(-0.02, 0.02), 0.0);
    const double distance = random.uniform(nearest, farthest);
    const Pose oMc = lookAt(target + distance * towardsEye, target, random.uniform(-M_PI, M_PI));
    if (projectPoints(camera, oMc, points).allInImage) return oMc;
  }
  throw InputError("object '" + object.name + "': no camera pose " + std::to_string(anglesDeg.first) + " to " +
                   std::to_string(anglesDeg.second) + " degrees off the table's normal sees every keypoint");
}

}  // namespace

bool needsViewAngles(const std::vector<Eigen::Vector3d>& restingFaces) {
  return !(restingFaces.size() == 1 && restingFaces[0].normalized().isApprox(-Eigen::Vector3d::UnitZ()));
}

DatasetSummary renderDataset(const DatasetConfig& config, const std::function<bool(int, int)>& progress) {
  const Stopwatch wall;
  if (config.outDir.empty()) throw InputError::ofField("out", ": a folder is required");
  if (config.restingFaces.empty()) throw InputError("resting faces: none given");
  for (const Eigen::Vector3d& face : config.restingFaces)
    if (face.norm() < 1e-9) throw InputError("resting faces: the zero vector is no direction");
  if (needsViewAngles(config.restingFaces) && !config.viewAnglesDeg)
    throw InputError(
        "resting faces other than -z need view angles: the protocol's poses look down the object's z axis");
  if (config.viewAnglesDeg) {
    const auto [low, high] = *config.viewAnglesDeg;
    if (!(low >= 0.0 && low <= high && high < 90.0))
      throw InputError("view angles: expected 0 <= MIN <= MAX < 90 degrees, got " + std::to_string(low) + " to " +
                       std::to_string(high));
  }
  std::error_code error;
  fs::create_directories(fs::path(config.outDir) / "images", error);
  if (error) throw InputError(config.outDir + ": cannot create folder: " + error.message());

  const ProtocolConfig protocol = ProtocolConfig::simulation();
  const EpisodeSampler sampler(config.object, config.camera, protocol, config.seed);
  Renderer renderer(config.camera, config.supersampling);
  AnnotationSet annotations(config.object);
  std::string poses;
  DatasetSummary summary;
  const std::vector<Eigen::Vector3d> points = config.object.points();

  const auto [first, last] = config.shard.range(config.count);
  for (int i = first; i < last; ++i) {
    // Half near the desired poses, half over the initial poses' wider range.
    SeededRandom random(streamSeed(config.seed, static_cast<std::uint64_t>(i), 53));
    const bool nearGoal = random.uniform(0, 1) < 0.5;
    // Its own stream, so that one face keeps the images of the sets before faces existed.
    SeededRandom faceRandom(streamSeed(config.seed, static_cast<std::uint64_t>(i), 61));
    const std::size_t face = config.restingFaces.size() == 1
                                 ? 0
                                 : static_cast<std::size_t>(faceRandom.uniform(0, 1) * config.restingFaces.size()) %
                                       config.restingFaces.size();
    const Eigen::Vector3d up = -config.restingFaces[face].normalized();
    const Pose oMc =
        config.viewAnglesDeg ? sampleViewFromAround(random, config.object, config.camera, up, *config.viewAnglesDeg,
                                                    protocol.desiredZ, 2.0 * protocol.desiredZ)
        : nearGoal ? sampler.samplePose(random, protocol.desiredXY, protocol.desiredZ, protocol.desiredZSpread)
                   : sampler.samplePose(random, protocol.initialXY, protocol.initialZ, protocol.initialZSpread);
    const RenderScene scene = buildScene(
        config.object,
        {config.scene, streamSeed(config.seed, static_cast<std::uint64_t>(i), 59), config.backgroundImages, up});
    renderer.setScene(scene);
    const Stopwatch renderTime;
    const RgbImage image = renderer.render(oMc);
    summary.renderSeconds += renderTime.seconds();

    char name[32];
    std::snprintf(name, sizeof name, "%05d.png", i);
    saveImage(image, (fs::path(config.outDir) / "images" / name).string());
    const int index = annotations.addImage(name, config.camera.width, config.camera.height);
    const Projection projection = projectPoints(config.camera, oMc, points);
    for (std::size_t k = 0; k < points.size(); ++k) {
      const Eigen::Vector2d uv(projection.pixels(2 * k), projection.pixels(2 * k + 1));
      KeypointLabel label{uv.x(), uv.y(), Visibility::Unlabeled};
      if (projection.depths(k) > 0 && config.camera.inImage(uv)) {
        // Hidden when a surface lies clearly in front of the keypoint.
        const bool hidden = renderer.surfaceDepth(uv.x(), uv.y()) < projection.depths(k) - 0.002;
        label.visibility = hidden ? Visibility::Occluded : Visibility::Visible;
        (hidden ? summary.keypointsOccluded : summary.keypointsVisible)++;
      } else {
        ++summary.keypointsOutside;
      }
      annotations.setLabel(index, static_cast<int>(k), label);
    }
    const auto rowMajor = poseToRowMajor(oMc);
    const Eigen::Vector3d sight = (oMc.translation() - config.object.centroid()).normalized();
    const double offNormalDeg = std::acos(std::clamp(sight.dot(up), -1.0, 1.0)) * 180.0 / M_PI;
    const Eigen::Vector3d& restingFace = config.restingFaces[face];
    poses += nlohmann::json{{"file", name},
                            {"oMc", rowMajor},
                            {"scene", scene.description},
                            {"resting_face", {restingFace.x(), restingFace.y(), restingFace.z()}},
                            {"off_table_normal_deg", offNormalDeg}}
                 .dump() +
             "\n";
    ++summary.images;
    if (progress && !progress(i + 1 - first, last - first)) {
      summary.cancelled = true;
      break;
    }
  }
  annotations.saveCoco((fs::path(config.outDir) / "annotations.json").string());
  writeFileAtomically((fs::path(config.outDir) / "poses.jsonl").string(), poses);
  writeFileAtomically((fs::path(config.outDir) / "camera.json").string(), config.camera.toJson());
  if (!config.shard.whole()) {
    nlohmann::json facesJson = nlohmann::json::array();
    for (const Eigen::Vector3d& f : config.restingFaces) facesJson.push_back({f.x(), f.y(), f.z()});
    const nlohmann::json shard = {
        {"shard", config.shard.text()},
        {"images", {first, first + summary.images}},
        {"count", config.count},
        {"seed", config.seed},
        {"scene", sceneKindName(config.scene)},
        {"supersampling", config.supersampling},
        {"resting_faces", facesJson},
        {"view_angles_deg", config.viewAnglesDeg
                                ? nlohmann::json{config.viewAnglesDeg->first, config.viewAnglesDeg->second}
                                : nlohmann::json()},
        {"object", config.object.toJson()}};
    writeFileAtomically((fs::path(config.outDir) / "shard.json").string(), shard.dump(2) + "\n");
  }
  summary.wallSeconds = wall.seconds();
  return summary;
}

bool isDatasetShardFolder(const std::string& dir) { return fs::exists(fs::path(dir) / "shard.json"); }

int mergeDatasetShards(const std::vector<std::string>& shardDirs, const std::string& outDir) {
  struct ShardSet {
    std::string dir;
    nlohmann::json info;
    Shard shard;
  };
  std::vector<ShardSet> read;
  std::vector<std::pair<Shard, std::string>> which;
  for (const std::string& dir : shardDirs) {
    const std::string file = (fs::path(dir) / "shard.json").string();
    if (!fs::exists(file)) throw InputError(dir + ": no shard.json (not a shard of a render run)");
    const JsonDocument doc = JsonDocument::load(file);
    read.push_back({dir, doc.root().raw(), Shard::parse(doc.root().string("shard"), file + ": shard")});
    which.emplace_back(read.back().shard, dir);
  }
  std::vector<ShardSet> shards;
  for (std::size_t i : completeShardOrder(which)) shards.push_back(std::move(read[i]));
  const ShardSet& front = shards.front();
  for (const ShardSet& s : shards) {
    for (const char* field :
         {"count", "seed", "scene", "supersampling", "resting_faces", "view_angles_deg", "object"}) {
      if (s.info.value(field, nlohmann::json()) != front.info.value(field, nlohmann::json()))
        throw InputError(s.dir + ": shard.json: " + field + " differs from " + front.dir +
                         "'s: not a shard of the same run");
    }
    const auto [expectedFirst, expectedLast] = s.shard.range(front.info.value("count", 0));
    if (s.info.value("images", nlohmann::json()) != nlohmann::json{expectedFirst, expectedLast})
      throw InputError(s.dir + ": shard.json: images " + s.info.value("images", nlohmann::json()).dump() +
                       " is not the whole block [" + std::to_string(expectedFirst) + ", " +
                       std::to_string(expectedLast) + ") (stopped early?)");
    if (readFileBytes((fs::path(s.dir) / "camera.json").string()) !=
        readFileBytes((fs::path(front.dir) / "camera.json").string()))
      throw InputError(s.dir + ": camera.json differs from " + front.dir + "'s");
  }
  const ObjectModel object = ObjectModel::parse(front.info.at("object"), (fs::path(front.dir) / "shard.json").string());
  AnnotationSet annotations(object);
  std::string poses;
  std::error_code error;
  fs::create_directories(fs::path(outDir) / "images", error);
  if (error) throw InputError(outDir + ": cannot create folder: " + error.message());
  for (const ShardSet& s : shards) {
    const AnnotationSet part = AnnotationSet::loadCoco((fs::path(s.dir) / "annotations.json").string(), object);
    for (int i = 0; i < part.size(); ++i) {
      const std::string& name = part.image(i).file;
      const fs::path from = fs::path(s.dir) / "images" / name, to = fs::path(outDir) / "images" / name;
      fs::remove(to, error);
      fs::create_hard_link(from, to, error);
      if (error) fs::copy_file(from, to, fs::copy_options::overwrite_existing);
    }
    annotations.merge(part);
    poses += readFileBytes((fs::path(s.dir) / "poses.jsonl").string(), "poses.jsonl");
  }
  annotations.saveCoco((fs::path(outDir) / "annotations.json").string());
  writeFileAtomically((fs::path(outDir) / "poses.jsonl").string(), poses);
  writeFileAtomically((fs::path(outDir) / "camera.json").string(),
                      readFileBytes((fs::path(front.dir) / "camera.json").string()));
  return annotations.size();
}

}  // namespace hyperservo
