// `hyperservo render`: a synthetic labelled data set (images, COCO keypoints, poses).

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
      {"-z", -Eigen::Vector3d::UnitZ()}, {"+z", Eigen::Vector3d::UnitZ()},  {"-y", -Eigen::Vector3d::UnitY()},
      {"+y", Eigen::Vector3d::UnitY()},  {"-x", -Eigen::Vector3d::UnitX()}, {"+x", Eigen::Vector3d::UnitX()}};
  std::vector<Eigen::Vector3d> chosen;
  std::size_t from = 0;
  while (from <= list.size()) {
    const std::size_t comma = std::min(list.find(',', from), list.size());
    const std::string text = list.substr(from, comma - from);
    const auto it = std::find_if(faces.begin(), faces.end(), [&](const auto& f) { return f.first == text; });
    if (it == faces.end())
      throw InputError(
          "--rest-on: expected a list of -z, +z, -y, +y, -x, +x (the object's faces on the table), got \"" + text +
          "\" in \"" + list + "\"");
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
  if (colon == std::string::npos || lowEnd != colon || highEnd != text.size() - colon - 1 ||
      !(low >= 0 && low <= high && high < 90))
    throw InputError("--view-angles: expected MIN:MAX degrees off the table's normal, 0 <= MIN <= MAX < 90, got \"" +
                     text + "\"");
  return {low, high};
}

struct RenderOptions {
  RenderOptions() : camera(resourcePath("cameras/default.json")) {}
  DatasetConfig config;
  std::string object = "apriltag";
  std::string camera;
  std::string backgrounds;
  std::string restOn = "-z";
  std::string viewAngles;
  std::string shard;
  std::string progress = "bar";
};

int runRender(RenderOptions& o, const CLI::App& command) {
  DatasetConfig& config = o.config;
  config.object = ObjectModel::loadByNameOrPath(o.object);
  config.camera = CameraModel::load(o.camera);
  if (given(command, "--backgrounds")) config.backgroundImages = listBackgroundImages(o.backgrounds);
  config.restingFaces = parseRestingFaces(o.restOn);
  if (given(command, "--view-angles")) config.viewAnglesDeg = parseViewAngles(o.viewAngles);
  if (needsViewAngles(config.restingFaces) && !config.viewAnglesDeg)
    throw InputError("--rest-on " + o.restOn +
                     " needs --view-angles MIN:MAX: the protocol's poses look down the object's z axis");
  if (given(command, "--shard")) config.shard = Shard::parse(o.shard, "--shard");
  const ProgressMode mode = parseProgressMode(o.progress);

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

}  // namespace

void declareRender(CommandLine& cli) {
  auto o = std::make_shared<RenderOptions>();
  CLI::App* command = cli.root().add_subcommand(
      "render", "a synthetic labelled data set: OUT/images/, annotations.json (COCO keypoints), poses.jsonl");
  command->add_option("--object", o->object, "apriltag, charging_port, toy_horse, water_cup, or an object JSON file");
  command->add_option("--camera", o->camera, "camera intrinsics JSON");
  command->add_option("--count", o->config.count, "images to render")->check(CLI::Range(1, 10000000));
  addSceneOption(command, o->config.scene, "lab (our table), unseen (other tables and lights), plain");
  addSeedOption(command, o->config.seed, "the seed that draws the poses, scenes and lights");
  command
      ->add_option("--supersampling", o->config.supersampling,
                   "render at N times the size, then shrink (anti-aliasing)")
      ->check(CLI::Range(1, 4));
  command->add_option("--backgrounds", o->backgrounds, "a folder of your own table images for unseen scenes");
  command->add_option("--view-angles", o->viewAngles,
                      "MIN:MAX: cameras from all round, MIN to MAX degrees off the table's normal");
  command->add_option("--rest-on", o->restOn,
                      "the object's faces on the table, one of the list per image: -z,+z,-y,+y,-x,+x");
  command->add_option("--shard", o->shard, "only the I-th of N blocks of the images, I/N; `merge` joins them");
  command->add_option("--out", o->config.outDir, "the data set's folder")->required();
  addProgressOption(command, o->progress);
  cli.onRun(command, [o, command] { return runRender(*o, *command); });
}

}  // namespace hyperservo::cli
