// `hyperservo detect`: keypoints and the PnP pose of the object in one image,
// in every frame of a folder or a video, or scored on a labelled set.

#include "commands.h"
#include "progress.h"

#include "eval/evaluation.h"
#include "observe/neural_observer.h"
#include "observe/observer.h"
#include "observe/observer_evaluation.h"
#include "render/image.h"
#include "robot/camera_source.h"
#include "scene/object_pose.h"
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
  std::string video;
  std::string out;
  bool noTracking = false;
  std::string progress = "bar";
};

// One frame's keypoints as detect prints them, and as a JSON line.
nlohmann::json keypointsJson(const ObjectModel& object, const Observation& seen) {
  nlohmann::json keypoints = nlohmann::json::array();
  for (std::size_t k = 0; k < object.size(); ++k) {
    nlohmann::json entry = {{"name", object.keypoints[k].name}, {"state", visibilityName(seen.states[k])}};
    if (seen.states[k] != Visibility::Unlabeled) {
      entry["u"] = seen.pixels(2 * k);
      entry["v"] = seen.pixels(2 * k + 1);
    }
    keypoints.push_back(entry);
  }
  return keypoints;
}

// DeepLabCut's analysed-video CSV: three header rows (scorer, bodyparts,
// coords x/y/likelihood), then one row per frame. Our observers report
// visibility, not a probability: likelihood 1 for a visible keypoint, 0 for a
// hidden one; x and y empty where nothing was found.
std::string deepLabCutHeader(const ObjectModel& object, const std::string& scorer) {
  std::string rows[3] = {"scorer", "bodyparts", "coords"};
  for (const Keypoint& k : object.keypoints) {
    for (const char* coordinate : {"x", "y", "likelihood"}) {
      rows[0] += "," + scorer;
      rows[1] += "," + k.name;
      rows[2] += std::string(",") + coordinate;
    }
  }
  return rows[0] + "\n" + rows[1] + "\n" + rows[2] + "\n";
}

std::string deepLabCutRow(const std::string& index, const ObjectModel& object, const Observation& seen) {
  std::string row = index;
  for (std::size_t k = 0; k < object.size(); ++k) {
    if (!seen.found || seen.states[k] == Visibility::Unlabeled) {
      row += ",,,0";
      continue;
    }
    row += "," + printfText("%.3f", seen.pixels(2 * k)) + "," + printfText("%.3f", seen.pixels(2 * k + 1)) +
           (seen.states[k] == Visibility::Visible ? ",1" : ",0");
  }
  return row + "\n";
}

// The files `--out BASE` names: BASE.jsonl and BASE.csv (a given .jsonl or .csv dropped).
std::pair<std::string, std::string> outputFiles(const std::string& out) {
  std::filesystem::path base(out);
  if (base.extension() == ".jsonl" || base.extension() == ".csv") base.replace_extension();
  return {base.string() + ".jsonl", base.string() + ".csv"};
}

// --images DIR or --video FILE: every frame, each tracked from the last one
// found (as a servo loop does) unless --no-tracking.
int detectFrames(const DetectOptions& o, const ObjectModel& object, const CameraModel& camera,
                 const std::function<std::unique_ptr<Observer>()>& makeDetector) {
  if (o.out.empty()) throw InputError("--out: required with --images or --video (BASE.jsonl and BASE.csv are written)");
  if (o.observer == "gt") throw InputError("--observer gt: needs a camera pose per frame; give apriltag or neural");
  std::vector<std::string> files;
  std::unique_ptr<CameraSource> video;
  if (!o.video.empty()) {
    if (!std::filesystem::is_regular_file(o.video)) throw InputError("--video " + o.video + ": no such file");
    video = makeCameraSource("file:" + o.video, camera);
  } else {
    files = listImageFiles(o.images, "--images " + o.images);
    if (files.empty()) throw InputError("--images " + o.images + ": no images in the folder");
  }
  const auto [jsonlFile, csvFile] = outputFiles(o.out);
  const std::unique_ptr<Observer> observer = makeDetector();
  ProgressReporter reporter(parseProgressMode(o.progress), "detect");
  InterruptGuard interrupts;
  std::string lines, csv = deepLabCutHeader(object, "hyperservo-" + o.observer);
  std::optional<Eigen::VectorXd> last;
  int frames = 0, found = 0;
  for (;; ++frames) {
    if (InterruptGuard::requested()) break;
    std::optional<RgbImage> image;
    std::string name;
    if (video) {
      image = video->grab();
      if (!image) break;
      name = std::to_string(frames);
    } else {
      if (frames >= static_cast<int>(files.size())) break;
      image = loadCameraImage(files[static_cast<std::size_t>(frames)], camera);
      name = std::filesystem::relative(files[static_cast<std::size_t>(frames)], o.images).string();
    }
    const Observation seen = observer->observe({&*image, std::nullopt, o.noTracking ? std::nullopt : last});
    if (seen.found) {
      last = seen.pixels;
      ++found;
    } else {
      last.reset();
    }
    nlohmann::json line = {{"frame", frames}, {"found", seen.found}, {"keypoints", keypointsJson(object, seen)}};
    if (video)
      line["video"] = o.video;
    else
      line["image"] = files[static_cast<std::size_t>(frames)];
    std::optional<Pose> cMo;
    if (seen.found) cMo = estimateObjectPose(camera, object, seen.pixels);
    line["cMo"] = cMo ? nlohmann::json(poseToRowMajor(*cMo)) : nlohmann::json(nullptr);
    if (!seen.found) line["message"] = seen.message;
    lines += line.dump() + "\n";
    csv += deepLabCutRow(name, object, seen);
    reporter.update(frames + 1, video ? 0 : static_cast<int>(files.size()), frames + 1);
  }
  reporter.finish();
  writeFileAtomically(jsonlFile, lines);
  writeFileAtomically(csvFile, csv);
  return reporter.conclude({{"frames", frames},
                            {"found", found},
                            {"observer", o.observer},
                            {"object", object.name},
                            {"jsonl", jsonlFile},
                            {"csv", csvFile}},
                           InterruptGuard::requested());
}

int runDetect(const DetectOptions& o, const CLI::App& command) {
  const std::string& observerName = o.observer;
  const ObjectModel object = ObjectModel::loadByNameOrPath(o.object);
  const CameraModel camera = CameraModel::load(o.camera);
  const std::string& datasetFile = o.dataset;
  const bool frames = !o.video.empty() || (datasetFile.empty() && given(command, "--images"));
  if (!frames && datasetFile.empty() && o.image.empty())
    throw InputError("--image: required (or --images, --video, --dataset)");
  if (!o.video.empty() && (given(command, "--images") || !o.image.empty() || !datasetFile.empty())) {
    throw InputError("--video: give one of --image, --images, --video or --dataset");
  }
  if (frames && !o.image.empty()) throw InputError("--images: give one of --image, --images, --video or --dataset");
  const std::string& imageFile = o.image;
  const std::string& poseFile = o.cameraPose;
  const std::string& modelFile = o.model;
  const bool json = o.json;
  ObserverRules rules;
  if (given(command, "--observer-rules")) {
    if (observerName != "neural")
      throw InputError("--observer-rules: only the neural observer has rules (--observer neural)");
    rules = ObserverRules::load(o.rules);
  }
  const long long views = o.views;
  if (given(command, "--views") && observerName != "neural")
    throw InputError("--views: only the neural observer looks through views");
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

  if (frames) return detectFrames(o, object, camera, makeDetector);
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
          std::cout << "| " << score.keypointNames[k] << " | " << score.meanErrorPx[k] << " | "
                    << score.medianErrorPx[k] << " |\n";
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

  const nlohmann::json keypoints = keypointsJson(object, seen);
  nlohmann::json out = {{"image", imageFile},
                        {"observer", observerName},
                        {"object", object.name},
                        {"found", seen.found},
                        {"keypoints", keypoints}};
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
    std::cerr << "hyperservo detect: " << imageFile << ": object " << object.name << " not found: " << seen.message
              << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

void declareDetect(CommandLine& cli) {
  auto o = std::make_shared<DetectOptions>();
  CLI::App* command =
      cli.root().add_subcommand("detect",
                                "the object's keypoints and PnP pose cMo in one image (exit 1 when it is not found), "
                                "or the observer's per-keypoint error on a labelled set");
  command->add_option("--observer", o->observer, "gt, apriltag or neural");
  command->add_option("--model", o->model, "the neural observer's model file");
  command->add_option("--observer-rules", o->rules, "the neural observer's acceptance rules, JSON");
  command->add_option("--object", o->object, "apriltag, charging_port, toy_horse, water_cup, or an object JSON file");
  command->add_option("--camera", o->camera, "camera intrinsics JSON");
  command->add_option("--image", o->image, "the image to look at");
  command->add_option("--camera-pose", o->cameraPose, "for --observer gt: {\"oMc\": [16 numbers]}");
  command->add_option("--views", o->views, "the neural observer's views of an image without a prior (fewer: faster)")
      ->check(CLI::Range(1LL, o->views));
  command->add_option("--dataset", o->dataset,
                      "a labelled set (COCO annotations.json) to score the observer on, instead of --image");
  command->add_option(
      "--images", o->images,
      "a folder of frames to detect in, with --out; with --dataset, the set's images (default: images/ beside it)");
  command->add_option("--video", o->video, "a video file to detect in, frame by frame, with --out");
  command->add_option("--out", o->out,
                      "with --images or --video: BASE.jsonl (one line per frame) and BASE.csv (DeepLabCut's layout)");
  command->add_flag("--no-tracking", o->noTracking,
                    "look at each frame afresh instead of tracking from the last one found");
  addProgressOption(command, o->progress);
  command->add_flag("--json", o->json, "print JSON instead of a table");
  cli.onRun(command, [o, command] { return runDetect(*o, *command); });
}

}  // namespace hyperservo::cli
