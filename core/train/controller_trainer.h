#pragma once
// Stage 1: a neural controller imitates a PBVS teacher in simulation with
// DAgger (paper Sec. III-A, DESIGN §5). LibTorch stays inside the .cpp.
//
//   ControllerTrainConfig config;            // the paper's schedule by default
//   config.architecture = Architecture::Hpn;
//   config.object = ObjectModel::loadByNameOrPath("apriltag");
//   config.outDir = "runs/controller/hpn";
//   ControllerTrainResult r = trainController(config, [](const EpochLog& e) { return true; }, nullptr);

#include "geometry/camera.h"
#include "nn/architecture.h"
#include "render/scene_kind.h"
#include "scene/object_model.h"
#include "scene/procedural_object.h"
#include "scene/protocol.h"
#include "train/phase_progress.h"

#include <atomic>

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace hyperservo {

struct ControllerTrainConfig {
  Architecture architecture = Architecture::Hpn;
  ArchitectureSpec spec;  // keypoints filled from the object
  ObjectModel object;
  // Objects nobody defined (ohpn only): episode k servoes
  // proceduralObject(trainObjectSeed + k), and validation runs one episode on
  // each of evalTrials objects from validationObjectSeed, which lie below the
  // training objects (these count upward); `object` is not read.
  bool proceduralObjects = false;
  ProceduralObjectOptions proceduralOptions;
  std::uint64_t trainObjectSeed = 2100000;
  std::uint64_t validationObjectSeed = 2000000;
  CameraModel camera;
  ProtocolConfig protocol;
  std::string teacher = "pbvs";  // or pbvs-centroid, pbvs-scaled, pbvs-centroid-scaled
  double teacherLambda = 0.4;

  int epochs = 100;
  int stepsPerEpoch = 10000;
  int batchesPerEpoch = 500;
  int batchSize = 512;
  double learningRate = 1e-3;
  // "mse": the paper's loss. "relative": squared error divided by
  // (|V|^2 + relativeFloor^2), which weighs the small commands near the goal
  // as much as the large ones far away.
  std::string loss = "mse";
  double relativeFloor = 0.01;
  // DAgger mixture: the teacher acts with probability beta0 * betaDecay^epoch.
  double beta0 = 1.0;
  double betaDecay = 0.5;
  // Collection episodes run until this keypoint error (px) rather than the
  // protocol's δf, so that D_NC holds states close to the goal, where the
  // learner must be most precise.
  double collectTolerancePx = 1.0;
  // σ (px) of Gaussian noise on every keypoint the learner reads (s each step,
  // s* once per episode) in collection, failure mining and validation; the
  // teacher still labels from the true pose: the controller meets an
  // observer's error and jitter in training, not first in the loop.
  double keypointNoisePx = 0.0;
  // Failure mining: each epoch also rolls out the learner alone on up to
  // failureEpisodesMax fresh episodes and keeps only the states of those it
  // fails (by the protocol's rules), until failureStepsPerEpoch are added. A
  // learner at 99 % visits its failure states in 1 % of the aggregate; these
  // are where it must change. 0 turns it off (the paper's DAgger).
  int failureStepsPerEpoch = 0;
  int failureEpisodesMax = 5000;
  // Learning rate decays by cosine annealing to learningRate * finalLearningRateRatio.
  double finalLearningRateRatio = 0.01;
  int maxDatasetSize = 1000000;   // oldest samples are dropped beyond this
  int autoEncoderBatches = 2000;  // AE-NC: pre-training of the frozen auto-encoder

  int evalEvery = 5;
  int evalTrials = 100;
  std::uint64_t seed = 12345;          // training episodes
  std::uint64_t validationSeed = 777;  // held-out validation episodes
  int threads = 0;                     // 0: all cores

  // When set, the learner reads the keypoints that this unsupervised observer
  // model (train observer --unsupervised) finds on rendered images of
  // `object`, in a scene of keypointObserverScene's style, one per episode;
  // the teacher still acts on the true pose (the paper's Table III).
  std::string keypointObserverModel;
  SceneKind keypointObserverScene = SceneKind::Lab;

  std::string initModel;               // fine-tune from this model
  std::vector<Pose> heldDesiredPoses;  // fine-tune for these desired poses
  std::string outDir;
  std::string command;            // recorded in the model's metadata
  PhaseProgressCallback onPhase;  // within each epoch, when set
  bool resume = false;
};

struct EpochLog {
  int epoch = 0;  // 1-based
  int epochs = 0;
  double loss = 0.0;  // mean training MSE of the epoch's batches
  double beta = 0.0;
  long datasetSize = 0;
  int failureEpisodes = 0, failureSteps = 0;  // failure mining: failed episodes found, states added
  double collectSeconds = 0.0, trainSeconds = 0.0, wallSeconds = 0.0;  // wall since the run began
  std::optional<double> successRate, tsMean;                           // on validation epochs
  bool best = false;
};

struct ControllerTrainResult {
  bool stopped = false;
  int epochsDone = 0;
  double bestSuccessRate = -1.0;
  double bestTsMean = 0.0;
  std::string bestModelPath;
};

// Returns false to stop after the current epoch.
using EpochCallback = std::function<bool(const EpochLog&)>;

// Runs (or, with config.resume, continues) a run in config.outDir: config.json,
// log.jsonl, metrics.json, best.hsm (the best validated model), last.hsm and
// the checkpoint (optimizer.pt, dataset.bin, state.json). `stop`, when set,
// is polled between batches.
ControllerTrainResult trainController(ControllerTrainConfig config, const EpochCallback& onEpoch,
                                      const std::atomic<bool>* stop);

}  // namespace hyperservo
