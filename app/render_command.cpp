// `hyperservo render`: a synthetic labelled data set (images, COCO keypoints, poses).

#include "cli_args.h"
#include "commands.h"
#include "progress.h"

#include "data/synthetic_dataset.h"
#include "render/image.h"
#include "util/errors.h"
#include "util/resources.h"

#include <iostream>

namespace hyperservo::cli {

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
