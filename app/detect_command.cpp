// `hyperservo detect`: keypoints and the PnP pose of the object in one image.

#include "commands.h"

#include "control/pbvs_pnp.h"
#include "eval/evaluation.h"
#include "observe/neural_observer.h"
#include "observe/observer.h"
#include "observe/observer_evaluation.h"
#include "render/image.h"
#include "util/errors.h"
#include "util/json_io.h"
#include "util/resources.h"

#include <filesystem>
#include <iostream>

namespace hyperservo::cli {

namespace {

struct DetectOptions {
  DetectOptions() : camera(resourcePath("cameras/default.json")) {}
  std::string observer = "apriltag";
  std::string object = "apriltag";
  std::string camera;
  std::string dataset;
  std::string image;
  std::string images;
  std::string cameraPose;
  std::string model;
  std::string rules;
  long long views = static_cast<long long>(NeuralObserver::defaultViewsWithoutPrior().size());
  bool json = false;
};

int runDetect(const DetectOptions& o, const CLI::App& command) {
  const std::string& observerName = o.observer;
  const ObjectModel object = ObjectModel::loadByNameOrPath(o.object);
  const CameraModel camera = CameraModel::load(o.camera);
  const std::string& datasetFile = o.dataset;
  if (datasetFile.empty() && o.image.empty()) throw InputError("--image: required (or --dataset)");
  const std::string& imageFile = o.image;
  const std::string& poseFile = o.cameraPose;
  const std::string& modelFile = o.model;
  const bool json = o.json;
  ObserverRules rules;
  if (given(command, "--observer-rules")) {
    if (observerName != "neural") throw InputError("--observer-rules: only the neural observer has rules (--observer neural)");
    rules = ObserverRules::load(o.rules);
  }
  const long long views = o.views;
  if (given(command, "--views") && observerName != "neural") throw InputError("--views: only the neural observer looks through views");
  const std::string imagesDir =
      given(command, "--images") ? o.images : (std::filesystem::path(datasetFile).parent_path() / "images").string();
  // The observer, looking at an image without a prior through its first `views` views.
  auto makeDetector = [&] {
    std::unique_ptr<Observer> observer = makeObserver(observerName, object, camera, modelFile, rules);
    if (auto* neural = dynamic_cast<NeuralObserver*>(observer.get())) {
      std::vector<NeuralObserver::View> first = NeuralObserver::defaultViewsWithoutPrior();
      first.resize(static_cast<std::size_t>(views));
      neural->setViewsWithoutPrior(first);
    }
    return observer;
  };

  if (!datasetFile.empty()) {
    // Score the observer on a labelled set: per-keypoint pixel error.
    if (!imageFile.empty()) throw InputError("--dataset: give either --image or --dataset");
    const AnnotationSet set = AnnotationSet::loadCoco(datasetFile, object);
    const std::unique_ptr<Observer> observer = makeDetector();
    const ObserverScore score = scoreObserver(*observer, set, imagesDir, camera);
    nlohmann::json out = score.toJson();
    out["observer"] = observerName;
    out["dataset"] = datasetFile;
    if (json) {
      std::cout << out.dump(2) << "\n";
    } else {
      std::cout << "| keypoint | mean error (px) | median (px) |\n| --- | --- | --- |\n";
      for (std::size_t k = 0; k < score.keypointNames.size(); ++k) {
        if (score.scoredPx[k] == 0) {
          std::cout << "| " << score.keypointNames[k] << " | — (never visible) | — |\n";
        } else {
          std::cout << "| " << score.keypointNames[k] << " | " << score.meanErrorPx[k] << " | " << score.medianErrorPx[k] << " |\n";
        }
      }
      if (score.occludedLabels > 0) {
        std::cout << score.occludedAgreed << " of " << score.occludedLabels
                  << " keypoints labelled occluded were called occluded by the observer (placed "
                  << score.occludedMeanErrorPx << " px from their labels on average)\n";
      }
      std::cout << score.visibleCalledOccluded << " of " << score.visibleLabels
                << " keypoints labelled visible were called occluded\n";
      std::cout << score.found << " of " << score.images << " images found, mean error " << score.meanErrorAllPx
                << " px, " << score.msPerFrame << " ms per frame\n";
    }
    return 0;
  }

  const RgbImage image = loadCameraImage(imageFile, camera);
  std::optional<Pose> oMc;
  if (!poseFile.empty()) {
    // The ground-truth observer projects at a known pose: {"oMc": [16 numbers]}.
    const JsonDocument doc = JsonDocument::load(poseFile);
    const std::vector<double> v = doc.root().numbers("oMc", 16);
    std::array<double, 16> values{};
    std::copy(v.begin(), v.end(), values.begin());
    oMc = poseFromRowMajor(values);
  } else if (observerName == "gt") {
    throw InputError("--observer gt: needs --camera-pose FILE ({\"oMc\": [16 numbers]})");
  }
  const std::unique_ptr<Observer> observer = makeDetector();
  const Observation seen = observer->observe({&image, oMc, std::nullopt});

  nlohmann::json keypoints = nlohmann::json::array();
  for (std::size_t k = 0; k < object.size(); ++k) {
    nlohmann::json entry = {{"name", object.keypoints[k].name}, {"state", visibilityName(seen.states[k])}};
    if (seen.states[k] != Visibility::Unlabeled) {
      entry["u"] = seen.pixels(2 * k);
      entry["v"] = seen.pixels(2 * k + 1);
    }
    keypoints.push_back(entry);
  }
  nlohmann::json out = {{"image", imageFile}, {"observer", observerName}, {"object", object.name},
                        {"found", seen.found}, {"keypoints", keypoints}};
  std::optional<Pose> cMo;
  if (seen.found) cMo = estimateObjectPose(camera, object, seen.pixels);
  out["cMo"] = cMo ? nlohmann::json(poseToRowMajor(*cMo)) : nlohmann::json(nullptr);
  if (!seen.found) out["message"] = seen.message;

  if (json) {
    std::cout << out.dump(2) << "\n";
  } else if (seen.found) {
    for (const auto& k : keypoints) {
      std::cout << k["name"].get<std::string>() << "  " << k.value("u", 0.0) << "  " << k.value("v", 0.0) << "  "
                << k["state"].get<std::string>() << "\n";
    }
    if (cMo) std::cout << "cMo translation (m): " << cMo->translation().transpose() << "\n";
  }
  if (!seen.found) {
    std::cerr << "hyperservo detect: " << imageFile << ": object " << object.name << " not found: " << seen.message << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

void declareDetect(CommandLine& cli) {
  auto o = std::make_shared<DetectOptions>();
  CLI::App* command = cli.root().add_subcommand(
      "detect", "the object's keypoints and PnP pose cMo in one image (exit 1 when it is not found), "
                "or the observer's per-keypoint error on a labelled set");
  command->add_option("--observer", o->observer, "gt, apriltag or neural");
  command->add_option("--model", o->model, "the neural observer's model file");
  command->add_option("--observer-rules", o->rules, "the neural observer's acceptance rules, JSON");
  command->add_option("--object", o->object, "apriltag, charging_port, toy_horse, or an object JSON file");
  command->add_option("--camera", o->camera, "camera intrinsics JSON");
  command->add_option("--image", o->image, "the image to look at");
  command->add_option("--camera-pose", o->cameraPose, "for --observer gt: {\"oMc\": [16 numbers]}");
  command->add_option("--views", o->views, "the neural observer's views of an image without a prior (fewer: faster)")
      ->check(CLI::Range(1LL, o->views));
  command->add_option("--dataset", o->dataset, "a labelled set (COCO annotations.json) to score the observer on, instead of --image");
  command->add_option("--images", o->images, "the labelled set's images (default: the folder images/ beside --dataset)");
  command->add_flag("--json", o->json, "print JSON instead of a table");
  cli.onRun(command, [o, command] { return runDetect(*o, *command); });
}

}  // namespace hyperservo::cli
