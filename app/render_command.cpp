// `hyperservo render`: a synthetic labelled data set (images, COCO keypoints, poses).

#include "cli_args.h"
#include "commands.h"
#include "progress.h"

#include "data/synthetic_dataset.h"
#include "render/image.h"
#include "util/errors.h"
#include "util/resources.h"

#include <algorithm>
#include <iostream>
#include <stdexcept>
#include <utility>
#include <vector>

namespace hyperservo::cli {

namespace {

// --rest-on: the object's faces on the table (one drawn per image), as axes of its frame.
std::vector<Eigen::Vector3d> parseRestingFaces(const std::string& list) {
  static const std::vector<std::pair<std::string, Eigen::Vector3d>> faces = {
      {"-z", -Eigen::Vector3d::UnitZ()}, {"+z", Eigen::Vector3d::UnitZ()}, {"-y", -Eigen::Vector3d::UnitY()},
      {"+y", Eigen::Vector3d::UnitY()},  {"-x", -Eigen::Vector3d::UnitX()}, {"+x", Eigen::Vector3d::UnitX()}};
  std::vector<Eigen::Vector3d> chosen;
  std::size_t from = 0;
  while (from <= list.size()) {
    const std::size_t comma = std::min(list.find(',', from), list.size());
    const std::string text = list.substr(from, comma - from);
    const auto it = std::find_if(faces.begin(), faces.end(), [&](const auto& f) { return f.first == text; });
    if (it == faces.end())
      throw InputError("--rest-on: expected a list of -z, +z, -y, +y, -x, +x (the object's faces on the table), got \"" +
                       text + "\" in \"" + list + "\"");
    chosen.push_back(it->second);
    from = comma + 1;
  }
  return chosen;
}

// --view-angles MIN:MAX, degrees off the table's normal.
std::pair<double, double> parseViewAngles(const std::string& text) {
  const std::size_t colon = text.find(':');
  std::size_t lowEnd = 0, highEnd = 0;
  double low = 0, high = 0;
  try {
    if (colon == std::string::npos) throw std::invalid_argument(text);
    low = std::stod(text.substr(0, colon), &lowEnd);
    high = std::stod(text.substr(colon + 1), &highEnd);
  } catch (const std::exception&) {
    lowEnd = std::string::npos;
  }
  if (colon == std::string::npos || lowEnd != colon || highEnd != text.size() - colon - 1 || !(low >= 0 && low <= high && high < 90))
    throw InputError("--view-angles: expected MIN:MAX degrees off the table's normal, 0 <= MIN <= MAX < 90, got \"" + text + "\"");
  return {low, high};
}

}  // namespace

int runRender(int argc, char** argv) {
  CliArgs args(argc, argv);
  DatasetConfig config;
  config.object = ObjectModel::loadByNameOrPath(args.value("--object", "apriltag"));
  config.camera = CameraModel::load(args.value("--camera", resourcePath("cameras/default.json")));
  config.count = static_cast<int>(args.integer("--count", 100, 1, 10000000));
  config.scene = args.value("--scene", "lab");
  config.seed = static_cast<std::uint64_t>(args.integer("--seed", 0, 0, 1LL << 62));
  config.supersampling = static_cast<int>(args.integer("--supersampling", 1, 1, 4));
  if (args.has("--backgrounds")) config.backgroundImages = listBackgroundImages(args.value("--backgrounds", ""));
  config.outDir = args.required("--out");
  config.restingFaces = parseRestingFaces(args.value("--rest-on", "-z"));
  if (args.has("--view-angles")) config.viewAnglesDeg = parseViewAngles(args.value("--view-angles", ""));
  if (needsViewAngles(config.restingFaces) && !config.viewAnglesDeg)
    throw InputError("--rest-on " + args.value("--rest-on", "") + " needs --view-angles MIN:MAX: the protocol's poses look down the object's z axis");
  if (args.has("--shard")) config.shard = Shard::parse(args.value("--shard", ""), "--shard");
  const ProgressMode mode = parseProgressMode(args.value("--progress", "bar"));
  args.finish();
  if (config.scene != "lab" && config.scene != "unseen" && config.scene != "plain") {
    throw InputError("--scene: expected lab, unseen or plain, got \"" + config.scene + "\"");
  }

  ProgressReporter reporter(mode, "render");
  InterruptGuard interrupts;
  const DatasetSummary s = renderDataset(config, [&](int done, int total) {
    reporter.update(done, total, done);  // one frame per image
    return !InterruptGuard::requested();
  });
  reporter.finish();
  return reporter.conclude({{"images", s.images},
                               {"keypoints_visible", s.keypointsVisible},
                               {"keypoints_occluded", s.keypointsOccluded},
                               {"keypoints_outside", s.keypointsOutside},
                               {"render_fps", s.renderSeconds > 0 ? s.images / s.renderSeconds : 0.0},
                               {"wall_seconds", s.wallSeconds},
                           {"out", config.outDir}},
                          s.cancelled);
}

}  // namespace hyperservo::cli
