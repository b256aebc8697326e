#include "eval/evaluation.h"

#include "nn/tensor_threads.h"
#include "observe/desired_registration.h"
#include "observe/observer.h"
#include "render/renderer.h"
#include "util/json_io.h"
#include "util/stage_clock.h"

#include <opencv2/imgproc.hpp>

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
  MeanStd m;
  if (values.empty()) return m;
  for (double x : values) m.mean += x;
  m.mean /= static_cast<double>(values.size());
  for (double x : values) m.std += (x - m.mean) * (x - m.mean);
  m.std = std::sqrt(m.std / static_cast<double>(values.size()));
  return m;
}

nlohmann::json vectorJson(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (std::isfinite(v(i)))
      a.push_back(v(i));
    else
      a.push_back(nullptr);
  }
  return a;
}

nlohmann::json poseJson(const Pose& M) { return poseToRowMajor(M); }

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
  nlohmann::json j = {{"image", std::filesystem::path(stem).filename().string() + ".png"},
                      {"found", seen.found},
                      {"true_px", vectorJson(truth.pixels)}};
  if (hasPixels) j["observed_px"] = vectorJson(seen.pixels);
  if (!seen.message.empty()) j["message"] = seen.message;
  if (seen.found) j["error_px"] = (seen.pixels - truth.pixels).reshaped(2, object.size()).colwise().norm().mean();
  return j;
}

std::string formatPlusMinus(double mean, double std, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f ± %.*f", decimals, mean, decimals, std);
  return buffer;
}

}  // namespace

nlohmann::json EvalSummary::toJson() const {
  nlohmann::json j;
  j["controller"] = controller;
  j["object"] = object;
  j["trials"] = trials;
  j["seed"] = seed;
  j["success_rate"] = successRate;
  j["successes"] = successes;
  // TS, RE and TE are over the successful episodes: none, no figure.
  auto overSuccesses = [&](double x) { return successes > 0 ? nlohmann::json(x) : nlohmann::json(nullptr); };
  j["ts_mean"] = overSuccesses(tsMean);
  j["ts_std"] = overSuccesses(tsStd);
  j["re_mean_rad"] = overSuccesses(reMeanRad);
  j["re_std_rad"] = overSuccesses(reStdRad);
  j["te_mean_cm"] = overSuccesses(teMeanCm);
  j["te_std_cm"] = overSuccesses(teStdCm);
  j["within_pose_tolerance"] = withinPoseTolerance;
  j["failures"] = failures;
  j["inference_us_mean"] = inferenceUsMean;
  j["controller_calls"] = controllerCalls;
  j["noise_px"] = noisePx;
  j["observer"] = observer;
  if (!scene.empty()) j["scene"] = scene;
  if (registerToDesired) {
    j["register_to_desired"] = true;
    j["observed_frames"] = registration.observedFrames;
    j["registered_frames"] = registration.registeredFrames;
    j["bridged_frames"] = registration.bridgedFrames;
  }
  j["wall_seconds"] = wallSeconds;
  if (!shard.whole()) {
    j["shard"] = shard.text();
    j["run_episodes"] = runEpisodes;
  }
  return j;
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
  EvalSummary s;
  s.controller = request.controllerName;
  s.object = request.object.name;
  s.trials = static_cast<int>(episodes.size());
  s.seed = request.seed;
  s.noisePx = request.noisePx;
  s.observer = request.observer;
  if (request.observer != "gt") s.scene = sceneKindName(request.scene);
  for (EpisodeReason r : allReasons()) {
    if (r != EpisodeReason::Converged && r != EpisodeReason::PoseTolerance) s.failures[reasonName(r)] = 0;
  }
  std::vector<double> ts, re, te;
  double controllerSeconds = 0.0;
  long controllerCalls = 0;
  for (const EpisodeResult& e : episodes) {
    controllerSeconds += e.controllerSeconds;
    controllerCalls += e.controllerCalls;
    if (e.reRad < request.protocol.rotationToleranceRad && e.teCm < request.protocol.translationToleranceCm) {
      ++s.withinPoseTolerance;
    }
    if (!e.success) {
      ++s.failures[reasonName(e.reason)];
      continue;
    }
    ++s.successes;
    ts.push_back(e.steps);
    re.push_back(e.reRad);
    te.push_back(e.teCm);
  }
  s.successRate = s.trials > 0 ? static_cast<double>(s.successes) / s.trials : 0.0;
  const MeanStd tsStats = meanStd(ts), reStats = meanStd(re), teStats = meanStd(te);
  s.tsMean = tsStats.mean;
  s.tsStd = tsStats.std;
  s.reMeanRad = reStats.mean;
  s.reStdRad = reStats.std;
  s.teMeanCm = teStats.mean;
  s.teStdCm = teStats.std;
  s.inferenceUsMean = controllerCalls > 0 ? 1e6 * controllerSeconds / controllerCalls : 0.0;
  s.controllerCalls = controllerCalls;
  s.shard = request.shard;
  s.runEpisodes = request.episodeCount();
  return s;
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

// Resets LibTorch's threads to what they were when the run ends.
class TensorThreadsDuringRun {
 public:
  explicit TensorThreadsDuringRun(int threads) : before_(threads > 0 ? setTensorThreads(threads) : 0) {}
  ~TensorThreadsDuringRun() {
    if (before_ > 0) setTensorThreads(before_);
  }

 private:
  int before_;
};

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
  std::exception_ptr failure;
  auto work = [&](EpisodeWorker& worker) {
    try {
      for (int n = next++; n < count && !stop; n = next++) {
        const int i = indices[static_cast<std::size_t>(n)];
        if (worker.renderer) {
          // Each episode its own table, light and camera effects, the same for every controller.
          worker.renderer->setScene(
              buildScene(request.object, {request.scene, streamSeed(request.seed, i, 41), request.backgroundImages}));
        }
        EpisodeResult episode = runner.run(sampler.episode(i), *worker.controller, worker.options);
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
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!failure) failure = std::current_exception();
      stop = true;
    }
  };
  if (jobs == 1) {
    work(*workers.front());
  } else {
    std::vector<std::thread> pool;
    for (auto& worker : workers) pool.emplace_back(work, std::ref(*worker));
    for (std::thread& t : pool) t.join();
  }
  if (failure) std::rethrow_exception(failure);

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

std::vector<Pose> loadDesiredPoses(const std::string& file) {
  std::vector<Pose> poses;
  auto parsePose = [&](const JsonField& f) {
    std::array<double, 16> values{};
    if (f.arraySize() != 16) f.fail("expected 16 numbers (a row-major 4x4 pose)");
    for (std::size_t i = 0; i < 16; ++i) values[i] = f.element(i).asNumber();
    try {
      poses.push_back(poseFromRowMajor(values));
    } catch (const std::invalid_argument& e) {
      f.fail(e.what());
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
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(line);
      } catch (const nlohmann::json::exception&) {
        throw InputError(file + ": line " + std::to_string(number) + ": not valid JSON");
      }
      parsePose(JsonField(j, file, "line " + std::to_string(number)).member("oMd"));
    }
  } else {
    const JsonDocument doc = JsonDocument::load(file);
    const JsonField list = doc.root().member("poses");
    for (std::size_t i = 0; i < list.arraySize(); ++i) parsePose(list.element(i));
  }
  if (poses.empty()) throw InputError(file + ": no desired poses");
  return poses;
}

nlohmann::json episodeToJson(const EpisodeResult& e) {
  return {{"index", e.index},       {"success", e.success},     {"reason", reasonName(e.reason)},
          {"steps", e.steps},       {"re_rad", e.reRad},        {"te_cm", e.teCm},
          {"oMd", poseJson(e.oMd)}, {"oMc0", poseJson(e.oMc0)}, {"oMc_final", poseJson(e.oMcFinal)}};
}

nlohmann::json stepToJson(const StepRecord& r, bool withObserved) {
  nlohmann::json j = {{"step", r.step},       {"oMc", poseJson(r.oMc)},
                      {"s", vectorJson(r.s)}, {"s_star", vectorJson(r.sStar)},
                      {"Z", vectorJson(r.Z)}, {"Z_star", vectorJson(r.ZStar)}};
  if (r.hasCommand)
    j["v"] = vectorJson(r.v);
  else
    j["v"] = nullptr;
  if (withObserved) {
    j["s_observed"] = vectorJson(r.sObserved);
    j["s_star_observed"] = vectorJson(r.sStarObserved);
  }
  return j;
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
