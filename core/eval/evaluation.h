#pragma once
// Evaluation of one controller on N seeded episodes, with the paper's
// metrics, and the files of `hyperservo eval`.
//
//   EvalRequest request{object, camera, ProtocolConfig::simulation(), "pbvs", 500, 1};
//   EvalOutcome out = evaluate(request, [&] { return makeController("pbvs", context); },
//                              [](int done, int total) { return true; });
//   writeEvalOutputs(out, "runs/pbvs", /*trajectories=*/false);

#include "control/controller.h"
#include "eval/episode_runner.h"
#include "eval/images_in_the_loop.h"
#include "observe/observer_rules.h"
#include "render/scene_kind.h"
#include "util/shard.h"

#include <nlohmann/json.hpp>

#include <functional>
#include <map>
#include <memory>
#include <string>

namespace hyperservo {

struct EvalRequest {
  ObjectModel object;
  CameraModel camera;
  ProtocolConfig protocol;
  std::string controllerName;
  int trials = 500;
  std::uint64_t seed = 1;
  // When set, only these episode indices of `seed` run, in this order (a
  // failed episode replayed alone, with its own poses and scene), and
  // `trials` is not read.
  std::vector<int> episodeIndices;
  // How many episodes run: `trials`, or the chosen indices.
  int episodeCount() const { return episodeIndices.empty() ? trials : static_cast<int>(episodeIndices.size()); }
  double noisePx = 0.0;
  bool recordTrajectories = false;
  // When set, every episode's desired pose is one of these (see EpisodeSampler).
  std::vector<Pose> heldDesiredPoses;
  // Images in the loop: "gt" feeds the projections (no images); "apriltag"
  // (or a neural observer) renders each step in a scene of `scene` style
  // (lab | unseen), one scene per episode, and feeds what the observer finds.
  std::string observer = "gt";
  std::string observerModel;
  ObserverRules observerRules;  // the neural observer's
  SceneKind scene = SceneKind::Lab;
  std::vector<std::string> backgroundImages;
  // With images in the loop: each frame's keypoints registered against the
  // desired image where it can be (DesiredImageRegistration), so the error
  // near the goal is the measured image motion, not the observer's bias.
  bool registerToDesired = false;
  // With images in the loop: where each failed episode's desired, first and
  // last frames go, drawn with the true and the observed keypoints, and
  // failures.jsonl says what the observer made of each (empty: none).
  std::string failureFramesDir;
  // Episodes run on this many threads at once, each with its own renderer,
  // observer and controller (LibTorch then one thread each); the outcome is
  // the one-thread run's.
  int jobs = 1;
  // Only this shard's block of the episodes above runs (`merge` joins the shards).
  Shard shard;
  // The episode indices this request runs: its indices, or 0..trials-1, cut to its shard.
  std::vector<int> shardEpisodes() const;
};

// The paper's metrics: SR over all trials; TS, RE, TE mean and (population)
// std over the successful trials only.
struct EvalSummary {
  std::string controller;
  std::string object;
  int trials = 0;
  std::uint64_t seed = 0;
  double successRate = 0.0;  // 0-1
  int successes = 0;
  double tsMean = 0.0, tsStd = 0.0;
  double reMeanRad = 0.0, reStdRad = 0.0;
  double teMeanCm = 0.0, teStdCm = 0.0;
  // Episodes, successful or not, that ended within δr and δt of the desired pose.
  int withinPoseTolerance = 0;
  std::map<std::string, int> failures;  // count per reason of failed episodes
  double inferenceUsMean = 0.0;         // controller time per control step
  long controllerCalls = 0;
  double noisePx = 0.0;
  std::string observer = "gt";
  std::string scene;  // empty without images
  // With registerToDesired: what the registration did.
  bool registerToDesired = false;
  RegistrationCounts registration;
  double wallSeconds = 0.0;
  // A shard's summary: which, and how many episodes the whole run has.
  Shard shard;
  int runEpisodes = 0;

  nlohmann::json toJson() const;
  // The paper's table row: SR %, TS, RE, TE with ± std.
  std::string tableRow() const;
  static std::string tableHeader();
};

EvalSummary summarize(const std::vector<EpisodeResult>& episodes, const EvalRequest& request);

struct EvalOutcome {
  EvalSummary summary;
  std::vector<EpisodeResult> episodes;
  bool cancelled = false;  // the progress callback asked to stop
};

using ControllerFactory = std::function<std::unique_ptr<Controller>()>;
// Where a run is, after each episode: episodes done of the total, and the
// frames (control steps and the final state, each a rendered frame with
// images in the loop) those episodes took.
struct EvalProgress {
  int done = 0, total = 0;
  long frames = 0;
};
// Returns false to cancel; called after every episode.
using ProgressCallback = std::function<bool(const EvalProgress& progress)>;

EvalOutcome evaluate(const EvalRequest& request, const ControllerFactory& makeController,
                     const ProgressCallback& progress);

// A neural controller trained on an unsupervised observer's keypoints
// (its model names a keypoint_observer) reads only what such an observer
// finds, and every other controller only the object's keypoints: throws
// InputError naming --model or --observer when `observer` (and its model's
// keypoint count) does not match `controllerModel`. No model (a classical
// law): only the unsupervised observer is refused.
void checkControllerReadsObserver(const std::string& controllerModel, const std::string& observer,
                                  const std::string& observerModel);

// Desired poses to hold: {"poses": [[16 numbers], ...]} or an episodes.jsonl
// whose lines carry "oMd". Throws InputError naming the file and entry.
std::vector<Pose> loadDesiredPoses(const std::string& file);

nlohmann::json episodeToJson(const EpisodeResult& episode);
nlohmann::json stepToJson(const StepRecord& step, bool withObserved);

// summary.json, episodes.jsonl and (with trajectories) trajectories/NNNN.jsonl,
// each written atomically. Creates `dir`.
void writeEvalOutputs(const EvalOutcome& outcome, const EvalRequest& request, const std::string& dir);

}  // namespace hyperservo
