#include "eval/evaluation.h"

#include "nn/model_file.h"
#include "nn/neural_controller.h"
#include "nn/tensor_threads.h"
#include "observe/desired_registration.h"
#include "observe/observer.h"
#include "observe/unsupervised_observer.h"
#include "render/renderer.h"
#include "util/json_io.h"
#include "util/stage_clock.h"
#include "util/worker_pool.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

namespace hyperservo {

namespace {

struct MeanStd {
  double mean = 0.0, std = 0.0;
};

MeanStd meanStd(const std::vector<double>& values) {
  MeanStd stats;
  if (values.empty()) return stats;
  for (double x : values) stats.mean += x;
  stats.mean /= static_cast<double>(values.size());
  for (double x : values) stats.std += (x - stats.mean) * (x - stats.mean);
  stats.std = std::sqrt(stats.std / static_cast<double>(values.size()));
  return stats;
}

nlohmann::json vectorJson(const Eigen::VectorXd& vector) {
  nlohmann::json array = nlohmann::json::array();
  for (Eigen::Index i = 0; i < vector.size(); ++i) {
    if (std::isfinite(vector(i)))
      array.push_back(vector(i));
    else
      array.push_back(nullptr);
  }
  return array;
}

nlohmann::json poseJson(const Pose& pose) { return poseToRowMajor(pose); }

// One frame of a failed episode, as the observer sees it afresh (no tracking
// prior): the rendered image (stem.png, for `detect`), the same with the true
// keypoints (green rings) and the observed ones (red crosses) drawn
// (stem_marked.png), and the observer's verdict.
nlohmann::json writeFailureFrame(Renderer& renderer, Observer& observer, const ObjectModel& object, const Pose& oMc,
                                 const std::string& stem) {
  const RgbImage image = renderer.render(oMc);
  const Observation seen = observer.observe({&image, oMc, std::nullopt});
  const Projection truth = projectPoints(renderer.camera(), oMc, object.points());
  saveImage(image, stem + ".png");
  RgbImage marked = image;
  cv::Mat canvas(marked.height, marked.width, CV_8UC3, marked.data.data());
  const bool hasPixels = seen.pixels.size() == static_cast<Eigen::Index>(2 * object.size());
  for (std::size_t k = 0; k < object.size(); ++k) {
    cv::circle(canvas, cv::Point2d(truth.pixels(2 * k), truth.pixels(2 * k + 1)), 6, cv::Scalar(0, 255, 0), 1,
               cv::LINE_AA);
    if (hasPixels && std::isfinite(seen.pixels(2 * k))) {
      cv::drawMarker(canvas, cv::Point2d(seen.pixels(2 * k), seen.pixels(2 * k + 1)), cv::Scalar(255, 0, 0),
                     cv::MARKER_CROSS, 9, 1, cv::LINE_AA);
    }
  }
  saveImage(marked, stem + "_marked.png");
  nlohmann::json document = {{"image", std::filesystem::path(stem).filename().string() + ".png"},
                             {"found", seen.found},
                             {"true_px", vectorJson(truth.pixels)}};
  if (hasPixels) document["observed_px"] = vectorJson(seen.pixels);
  if (!seen.message.empty()) document["message"] = seen.message;
  if (seen.found)
    document["error_px"] = (seen.pixels - truth.pixels).reshaped(2, object.size()).colwise().norm().mean();
  return document;
}

std::string formatPlusMinus(double mean, double std, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f ± %.*f", decimals, mean, decimals, std);
  return buffer;
}

}  // namespace

nlohmann::json EvalSummary::toJson() const {
  nlohmann::json document;
  document["controller"] = controller;
  document["object"] = object;
  document["trials"] = trials;
  document["seed"] = seed;
  document["success_rate"] = successRate;
  document["successes"] = successes;
  // TS, RE and TE are over the successful episodes: none, no figure.
  auto overSuccesses = [&](double figure) { return successes > 0 ? nlohmann::json(figure) : nlohmann::json(nullptr); };
  document["ts_mean"] = overSuccesses(tsMean);
  document["ts_std"] = overSuccesses(tsStd);
  document["re_mean_rad"] = overSuccesses(reMeanRad);
  document["re_std_rad"] = overSuccesses(reStdRad);
  document["te_mean_cm"] = overSuccesses(teMeanCm);
  document["te_std_cm"] = overSuccesses(teStdCm);
  document["within_pose_tolerance"] = withinPoseTolerance;
  document["failures"] = failures;
  document["inference_us_mean"] = inferenceUsMean;
  document["controller_calls"] = controllerCalls;
  document["noise_px"] = noisePx;
  document["observer"] = observer;
  if (!scene.empty()) document["scene"] = scene;
  if (registerToDesired) {
    document["register_to_desired"] = true;
    document["observed_frames"] = registration.observedFrames;
    document["registered_frames"] = registration.registeredFrames;
    document["bridged_frames"] = registration.bridgedFrames;
  }
  document["wall_seconds"] = wallSeconds;
  if (!shard.whole()) {
    document["shard"] = shard.text();
    document["run_episodes"] = runEpisodes;
  }
  return document;
}

std::string EvalSummary::tableHeader() {
  return "| Controller | SR (%) | TS (0.1 s) | RE (rad) | TE (cm) | Inference (µs) |\n"
         "| --- | --- | --- | --- | --- | --- |";
}

std::string EvalSummary::tableRow() const {
  char sr[32], inference[32];
  std::snprintf(sr, sizeof sr, "%.1f", 100.0 * successRate);
  std::snprintf(inference, sizeof inference, "%.2f", inferenceUsMean);
  std::ostringstream row;
  const bool any = successes > 0;
  row << "| " << controller << " | " << sr << " | " << (any ? formatPlusMinus(tsMean, tsStd, 2) : "—") << " | "
      << (any ? formatPlusMinus(reMeanRad, reStdRad, 3) : "—") << " | "
      << (any ? formatPlusMinus(teMeanCm, teStdCm, 3) : "—") << " | " << inference << " |";
  return row.str();
}

EvalSummary summarize(const std::vector<EpisodeResult>& episodes, const EvalRequest& request) {
  EvalSummary summary;
  summary.controller = request.controllerName;
  summary.object = request.object.name;
  summary.trials = static_cast<int>(episodes.size());
  summary.seed = request.seed;
  summary.noisePx = request.noisePx;
  summary.observer = request.observer;
  if (request.observer != "gt") summary.scene = sceneKindName(request.scene);
  for (EpisodeReason r : allReasons()) {
    if (r != EpisodeReason::Converged && r != EpisodeReason::PoseTolerance) summary.failures[reasonName(r)] = 0;
  }
  std::vector<double> ts, re, te;
  double controllerSeconds = 0.0;
  long controllerCalls = 0;
  for (const EpisodeResult& e : episodes) {
    controllerSeconds += e.controllerSeconds;
    controllerCalls += e.controllerCalls;
    if (e.reRad < request.protocol.rotationToleranceRad && e.teCm < request.protocol.translationToleranceCm) {
      ++summary.withinPoseTolerance;
    }
    if (!e.success) {
      ++summary.failures[reasonName(e.reason)];
      continue;
    }
    ++summary.successes;
    ts.push_back(e.steps);
    re.push_back(e.reRad);
    te.push_back(e.teCm);
  }
  summary.successRate = summary.trials > 0 ? static_cast<double>(summary.successes) / summary.trials : 0.0;
  const MeanStd tsStats = meanStd(ts), reStats = meanStd(re), teStats = meanStd(te);
  summary.tsMean = tsStats.mean;
  summary.tsStd = tsStats.std;
  summary.reMeanRad = reStats.mean;
  summary.reStdRad = reStats.std;
  summary.teMeanCm = teStats.mean;
  summary.teStdCm = teStats.std;
  summary.inferenceUsMean = controllerCalls > 0 ? 1e6 * controllerSeconds / controllerCalls : 0.0;
  summary.controllerCalls = controllerCalls;
  summary.shard = request.shard;
  summary.runEpisodes = request.episodeCount();
  return summary;
}

namespace {

// What one thread needs to run episodes: its own controller and, with images
// in the loop, its own renderer, observer and registration.
struct EpisodeWorker {
  std::unique_ptr<Controller> controller;
  std::unique_ptr<Renderer> renderer;
  std::unique_ptr<Observer> observer;
  std::unique_ptr<DesiredImageRegistration> registration;
  RegistrationCounts counts;
  EpisodeOptions options;
};

std::unique_ptr<EpisodeWorker> makeWorker(const EvalRequest& request, const ControllerFactory& makeController) {
  auto worker = std::make_unique<EpisodeWorker>();
  worker->controller = makeController();
  worker->options.noisePx = request.noisePx;
  worker->options.recordTrajectory = request.recordTrajectories;
  if (request.observer != "gt") {
    // Images in the loop: render, observe, feed the observed keypoints.
    worker->observer =
        makeObserver(request.observer, request.object, request.camera, request.observerModel, request.observerRules);
    worker->renderer = std::make_unique<Renderer>(request.camera);
    if (request.registerToDesired)
      worker->registration = std::make_unique<DesiredImageRegistration>(request.camera, request.object);
    observeRenderedImages(worker->options, *worker->renderer, *worker->observer, worker->registration.get(),
                          &worker->counts);
  }
  return worker;
}

// A failed episode's desired, first and last frames and its failures.jsonl line.
std::string writeFailureFrames(EpisodeWorker& worker, const EvalRequest& request, const EpisodeResult& episode) {
  char stem[32];
  std::snprintf(stem, sizeof stem, "%04d_", episode.index);
  const std::filesystem::path base = std::filesystem::path(request.failureFramesDir) / stem;
  nlohmann::json line = {{"index", episode.index}, {"reason", reasonName(episode.reason)}, {"steps", episode.steps}};
  line["desired"] =
      writeFailureFrame(*worker.renderer, *worker.observer, request.object, episode.oMd, base.string() + "desired");
  line["first"] =
      writeFailureFrame(*worker.renderer, *worker.observer, request.object, episode.oMc0, base.string() + "first");
  line["last"] =
      writeFailureFrame(*worker.renderer, *worker.observer, request.object, episode.oMcFinal, base.string() + "last");
  return line.dump() + "\n";
}

}  // namespace

std::vector<int> EvalRequest::shardEpisodes() const {
  std::vector<int> all = episodeIndices;
  if (all.empty()) {
    for (int i = 0; i < trials; ++i) all.push_back(i);
  }
  const auto [first, last] = shard.range(static_cast<int>(all.size()));
  return std::vector<int>(all.begin() + first, all.begin() + last);
}

EvalOutcome evaluate(const EvalRequest& request, const ControllerFactory& makeController,
                     const ProgressCallback& progress) {
  const Stopwatch wall;
  if (request.jobs < 1) throw InputError("jobs: expected 1 or more, got " + std::to_string(request.jobs));
  const std::vector<std::string> neural = neuralControllerNames();
  if (request.observer == "unsupervised" &&
      std::find(neural.begin(), neural.end(), request.controllerName) == neural.end()) {
    throw InputError::ofField("observer", " unsupervised: its keypoints are not the object's, so " +
                                              request.controllerName + " cannot read them");
  }
  EpisodeSampler sampler(request.object, request.camera, request.protocol, request.seed);
  sampler.holdDesiredPoses(request.heldDesiredPoses);
  const EpisodeRunner runner(request.object, request.camera, request.protocol);
  const std::vector<int> indices = request.shardEpisodes();
  const int count = static_cast<int>(indices.size());
  const int jobs = std::max(1, std::min(request.jobs, std::max(count, 1)));
  // Workers share the cores: one LibTorch thread each, not one per core each.
  const TensorThreadsDuringRun threads(jobs > 1 ? 1 : 0);
  std::vector<std::unique_ptr<EpisodeWorker>> workers;
  for (int j = 0; j < jobs; ++j) workers.push_back(makeWorker(request, makeController));

  const bool writeFailures = request.observer != "gt" && !request.failureFramesDir.empty();
  if (writeFailures) {
    std::error_code error;
    std::filesystem::create_directories(request.failureFramesDir, error);
    if (error) throw InputError(request.failureFramesDir + ": cannot create folder: " + error.message());
  }

  // Episodes go to whichever worker is free; results land in their slots, so
  // the outcome is the sequential run's whatever the order they finish in.
  std::vector<std::optional<EpisodeResult>> results(static_cast<std::size_t>(count));
  std::map<int, std::string> failureLines;  // by episode index
  std::mutex mutex;
  std::atomic<int> next{0};
  std::atomic<bool> stop{false};
  int done = 0;
  long frames = 0;
  bool cancelled = false;
  runOnWorkers(jobs, stop, [&](int workerIndex) {
    EpisodeWorker& worker = *workers[static_cast<std::size_t>(workerIndex)];
    for (int n = next++; n < count && !stop; n = next++) {
      const int episodeIndex = indices[static_cast<std::size_t>(n)];
      if (worker.renderer) {
        // Each episode its own table, light and camera effects, the same for every controller.
        worker.renderer->setScene(buildScene(
            request.object, {request.scene, streamSeed(request.seed, episodeIndex, 41), request.backgroundImages}));
      }
      EpisodeResult episode = runner.run(sampler.episode(episodeIndex), *worker.controller, worker.options);
      const std::string failureLine =
          writeFailures && !episode.success ? writeFailureFrames(worker, request, episode) : std::string();
      std::lock_guard<std::mutex> lock(mutex);
      if (!failureLine.empty()) {
        failureLines[episode.index] = failureLine;
        std::string lines;
        for (const auto& [index, line] : failureLines) lines += line;
        writeFileAtomically((std::filesystem::path(request.failureFramesDir) / "failures.jsonl").string(), lines);
      }
      frames += episode.steps + 1;
      results[static_cast<std::size_t>(n)] = std::move(episode);
      ++done;
      if (progress && !stop && !progress({done, count, frames})) {
        cancelled = true;
        stop = true;
      }
    }
  });

  EvalOutcome outcome;
  outcome.cancelled = cancelled;
  for (std::optional<EpisodeResult>& episode : results) {
    if (episode) outcome.episodes.push_back(std::move(*episode));
  }
  RegistrationCounts counts;
  for (const auto& worker : workers) {
    counts.observedFrames += worker->counts.observedFrames;
    counts.registeredFrames += worker->counts.registeredFrames;
    counts.bridgedFrames += worker->counts.bridgedFrames;
  }
  outcome.summary = summarize(outcome.episodes, request);
  outcome.summary.registerToDesired = workers.front()->registration != nullptr;
  outcome.summary.registration = counts;
  outcome.summary.wallSeconds = wall.seconds();
  return outcome;
}

void checkControllerReadsObserver(const std::string& controllerModel, const std::string& observer,
                                  const std::string& observerModel) {
  if (controllerModel.empty()) {
    if (observer == "unsupervised") {
      throw InputError::ofField("observer",
                                ": unsupervised keypoints are not the object's; only a neural controller "
                                "trained on them (train controller --keypoint-observer) reads them");
    }
    return;
  }
  const ModelFile model = ModelFile::load(controllerModel);
  const auto learnt = model.metadata.find("keypoint_observer");
  if (learnt == model.metadata.end()) {
    if (observer == "unsupervised") {
      throw InputError::ofField(
          "model", " " + controllerModel + ": reads the object's keypoints, not an unsupervised observer's");
    }
    return;
  }
  if (observer != "unsupervised") {
    throw InputError::ofField("observer", " " + observer + ": " + controllerModel +
                                              " reads an unsupervised observer's keypoints (--observer unsupervised "
                                              "--observer-model, e.g. " +
                                              learnt->value("model", std::string("its observer")) + ")");
  }
  const int expected = learnt->value("keypoints", 0);
  const int found = unsupervisedObserverKeypoints(observerModel);
  if (found != expected) {
    throw InputError::ofField("observer-model", " " + observerModel + ": finds " + std::to_string(found) +
                                                    " keypoints, but " + controllerModel + " reads " +
                                                    std::to_string(expected));
  }
}

std::vector<Pose> loadDesiredPoses(const std::string& file) {
  std::vector<Pose> poses;
  auto parsePose = [&](const JsonField& field) {
    std::array<double, 16> values{};
    if (field.arraySize() != 16) field.fail("expected 16 numbers (a row-major 4x4 pose)");
    for (std::size_t i = 0; i < 16; ++i) values[i] = field.element(i).asNumber();
    try {
      poses.push_back(poseFromRowMajor(values));
    } catch (const std::invalid_argument& e) {
      field.fail(e.what());
    }
  };
  if (file.size() > 6 && file.compare(file.size() - 6, 6, ".jsonl") == 0) {
    std::ifstream in(file);
    if (!in) throw InputError(file + ": cannot open file");
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      if (line.empty()) continue;
      nlohmann::json document;
      try {
        document = nlohmann::json::parse(line);
      } catch (const nlohmann::json::exception&) {
        throw InputError(file + ": line " + std::to_string(number) + ": not valid JSON");
      }
      parsePose(JsonField(document, file, "line " + std::to_string(number)).member("oMd"));
    }
  } else {
    const JsonDocument doc = JsonDocument::load(file);
    const JsonField list = doc.root().member("poses");
    for (std::size_t i = 0; i < list.arraySize(); ++i) parsePose(list.element(i));
  }
  if (poses.empty()) throw InputError(file + ": no desired poses");
  return poses;
}

nlohmann::json episodeToJson(const EpisodeResult& episode) {
  return {{"index", episode.index},       {"success", episode.success},     {"reason", reasonName(episode.reason)},
          {"steps", episode.steps},       {"re_rad", episode.reRad},        {"te_cm", episode.teCm},
          {"oMd", poseJson(episode.oMd)}, {"oMc0", poseJson(episode.oMc0)}, {"oMc_final", poseJson(episode.oMcFinal)}};
}

nlohmann::json stepToJson(const StepRecord& record, bool withObserved) {
  nlohmann::json document = {{"step", record.step},       {"oMc", poseJson(record.oMc)},
                             {"s", vectorJson(record.s)}, {"s_star", vectorJson(record.sStar)},
                             {"Z", vectorJson(record.Z)}, {"Z_star", vectorJson(record.ZStar)}};
  if (record.hasCommand)
    document["v"] = vectorJson(record.v);
  else
    document["v"] = nullptr;
  if (withObserved) {
    document["s_observed"] = vectorJson(record.sObserved);
    document["s_star_observed"] = vectorJson(record.sStarObserved);
  }
  return document;
}

void writeEvalOutputs(const EvalOutcome& outcome, const EvalRequest& request, const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code error;
  fs::create_directories(dir, error);
  if (error) throw std::runtime_error(dir + ": cannot create folder: " + error.message());

  std::string episodes;
  for (const EpisodeResult& e : outcome.episodes) episodes += episodeToJson(e).dump() + "\n";
  writeFileAtomically((fs::path(dir) / "episodes.jsonl").string(), episodes);

  if (request.recordTrajectories) {
    const fs::path trajectories = fs::path(dir) / "trajectories";
    fs::create_directories(trajectories, error);
    if (error) throw std::runtime_error(trajectories.string() + ": cannot create folder");
    const bool withObserved = request.noisePx > 0.0 || request.observer != "gt";
    for (const EpisodeResult& e : outcome.episodes) {
      std::string lines;
      for (const StepRecord& r : e.trajectory) lines += stepToJson(r, withObserved).dump() + "\n";
      char name[32];
      std::snprintf(name, sizeof name, "%04d.jsonl", e.index);
      writeFileAtomically((trajectories / name).string(), lines);
    }
  }
  // The protocol the episodes ran under, so a run can be repeated exactly.
  writeFileAtomically((fs::path(dir) / "protocol.json").string(), request.protocol.toJson());
  if (request.observer == "neural") {  // the rules the observer decided by, loadable with --observer-rules
    writeFileAtomically((fs::path(dir) / "observer_rules.json").string(),
                        request.observerRules.toJson().dump(2) + "\n");
  }
  // The summary last: its presence means the run is complete.
  writeFileAtomically((fs::path(dir) / "summary.json").string(), outcome.summary.toJson().dump(2) + "\n");
}

}  // namespace hyperservo
