#pragma once
// Synthetic labelled images (`hyperservo render`): camera poses drawn like the
// protocol's desired and initial poses, each image in its own scene of the
// chosen style, labelled with the exact projections, so a data set stands in
// for the paper's manual annotations.
//
//   DatasetConfig c{object, camera};
//   c.count = 600; c.scene = SceneKind::Lab; c.outDir = "data/lab";
//   DatasetSummary s = renderDataset(c, {});
//
// The folder gets images/NNNNN.png, annotations.json (COCO keypoints, with
// v = 2 visible, 1 hidden behind a surface, 0 outside the image), poses.jsonl
// (one line per image: file, oMc, scene) and camera.json.

#include "geometry/camera.h"
#include "render/scene_kind.h"
#include "scene/object_model.h"
#include "util/shard.h"

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace hyperservo {

struct DatasetConfig {
  ObjectModel object;
  CameraModel camera;
  int count = 100;
  SceneKind scene = SceneKind::Lab;
  std::uint64_t seed = 0;
  std::vector<std::string> backgroundImages;
  int supersampling = 1;
  std::string outDir;
  // The object's faces that rest on the table, one drawn per image: each
  // an outward normal in the object frame (-z: lying as modelled; -y stands
  // a model on its y side).
  std::vector<Eigen::Vector3d> restingFaces{-Eigen::Vector3d::UnitZ()};
  // Views from all round instead of the protocol's poses: the line of sight
  // to the object between these angles (degrees, below 90) off the table's
  // normal, from any side, 1 to 2 times the protocol's desired distance.
  // Empty: the protocol's desired and initial poses.
  std::optional<std::pair<double, double>> viewAnglesDeg;
  // Only this shard's block of the `count` images (their names and poses as
  // in the whole set); shard.json then says which, for mergeDatasetShards.
  Shard shard;
};

// The protocol's camera poses look down the object's z axis: only an object
// lying on its -z face, as modelled, may be drawn without view angles.
bool needsViewAngles(const std::vector<Eigen::Vector3d>& restingFaces);

struct DatasetSummary {
  int images = 0;
  int keypointsVisible = 0, keypointsOccluded = 0, keypointsOutside = 0;
  double renderSeconds = 0.0;  // drawing the frames alone (scene set-up excluded)
  double wallSeconds = 0.0;    // with labelling and PNG writing
  bool cancelled = false;
};

// progress(done, total) returns false to stop; what is written so far stays valid.
DatasetSummary renderDataset(const DatasetConfig& config, const std::function<bool(int, int)>& progress);

// The shards of one `render` run joined into the set the unsharded run
// writes: images/ (hard links where the file system allows, else copies),
// annotations.json, poses.jsonl, camera.json. Throws InputError naming the
// folder when they are not every shard of one run. Returns the image count.
int mergeDatasetShards(const std::vector<std::string>& shardDirs, const std::string& outDir);
// Whether `dir` holds a shard of a `render` run (its shard.json).
bool isDatasetShardFolder(const std::string& dir);

}  // namespace hyperservo
