#include "data/synthetic_dataset.h"

#include "data/annotations.h"
#include "eval/episode_sampler.h"
#include "render/renderer.h"
#include "util/errors.h"
#include "util/json_io.h"

#include <chrono>
#include <cstdio>
#include <filesystem>

namespace hyperservo {

namespace fs = std::filesystem;

DatasetSummary renderDataset(const DatasetConfig& config, const std::function<bool(int, int)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  if (config.outDir.empty()) throw InputError("--out: a folder is required");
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

  for (int i = 0; i < config.count; ++i) {
    // Half near the desired poses, half over the initial poses' wider range.
    SeededRandom random(streamSeed(config.seed, static_cast<std::uint64_t>(i), 53));
    const bool nearGoal = random.uniform(0, 1) < 0.5;
    const Pose oMc = nearGoal ? sampler.samplePose(random, protocol.desiredXY, protocol.desiredZ, protocol.desiredZSpread)
                              : sampler.samplePose(random, protocol.initialXY, protocol.initialZ, protocol.initialZSpread);
    const RenderScene scene =
        buildScene(config.object, {config.scene, streamSeed(config.seed, static_cast<std::uint64_t>(i), 59),
                                   config.backgroundImages});
    renderer.setScene(scene);
    const auto renderStart = std::chrono::steady_clock::now();
    const RgbImage image = renderer.render(oMc);
    summary.renderSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - renderStart).count();

    char name[32];
    std::snprintf(name, sizeof name, "%05d.png", i);
    saveImage(image, (fs::path(config.outDir) / "images" / name).string());
    const int index = annotations.addImage(name, config.camera.width, config.camera.height);
    const Projection p = projectPoints(config.camera, oMc, points);
    for (std::size_t k = 0; k < points.size(); ++k) {
      const Eigen::Vector2d uv(p.pixels(2 * k), p.pixels(2 * k + 1));
      KeypointLabel label{uv.x(), uv.y(), Visibility::Unlabeled};
      if (p.depths(k) > 0 && config.camera.inImage(uv)) {
        // Hidden when a surface lies clearly in front of the keypoint.
        const bool hidden = renderer.surfaceDepth(uv.x(), uv.y()) < p.depths(k) - 0.002;
        label.visibility = hidden ? Visibility::Occluded : Visibility::Visible;
        (hidden ? summary.keypointsOccluded : summary.keypointsVisible)++;
      } else {
        ++summary.keypointsOutside;
      }
      annotations.setLabel(index, static_cast<int>(k), label);
    }
    const auto rowMajor = poseToRowMajor(oMc);
    poses += nlohmann::json{{"file", name}, {"oMc", rowMajor}, {"scene", scene.description}}.dump() + "\n";
    ++summary.images;
    if (progress && !progress(i + 1, config.count)) {
      summary.cancelled = true;
      break;
    }
  }
  annotations.saveCoco((fs::path(config.outDir) / "annotations.json").string());
  writeFileAtomically((fs::path(config.outDir) / "poses.jsonl").string(), poses);
  writeFileAtomically((fs::path(config.outDir) / "camera.json").string(), config.camera.toJson());
  summary.wallSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace hyperservo
