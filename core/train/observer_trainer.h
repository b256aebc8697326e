#pragma once
// Stage 2: the neural observer trained on labelled images (COCO keypoints),
// with the paper's heatmap loss (gamma_h = 10, gamma_k = 1e-5, pixel units),
// augmentation (background replacement, translation, scaling, rotation,
// homography, light), batches of 8, the file's 80/20 train/validation split,
// and the smallest validation loss kept. A run folder like stage 1's:
// config.json, log.jsonl, metrics.json, best.hsm, last.hsm, state.json.
//
//   ObserverTrainConfig c;
//   c.annotationsFile = "data/annotations.json"; c.imagesDir = "data/images";
//   c.object = ObjectModel::loadByNameOrPath("apriltag"); c.outDir = "runs/obs";
//   ObserverTrainResult r = trainObserver(c, onEpoch, &stopFlag);

#include "geometry/camera.h"
#include "nn/observer_spec.h"
#include "scene/object_model.h"

#include <atomic>
#include "train/phase_progress.h"

#include <functional>
#include <string>

namespace hyperservo {

struct ObserverTrainConfig {
  ObjectModel object;
  CameraModel camera;
  std::string annotationsFile, imagesDir, outDir;
  int count = 0;          // use the first N labelled images, split 80/20 by the file (0: all)
  int validateEvery = 1;  // epochs between validations (small sets run many short epochs)
  std::string backbone = "light";
  int epochs = 60;
  int batchSize = 8;
  double learningRate = 1e-3;
  double gammaHeatmap = 10.0, gammaKeypoint = 1e-5;
  // Heatmap cell in input pixels: 4 (light backbone only, the finer) or 8.
  int stride = 4;
  double heatmapSigmaPx = kHeatmapSigmaPx;  // the target Gaussian's width in input pixels
  // The target peak of a keypoint labelled hidden (COCO v = 1), which the
  // observer still places; below the seen ones' 1, so that its peak tells
  // the observer which keypoints it sees (ObserverRules::visiblePeak). 1: as seen.
  double occludedPeak = 0.4;
  bool augment = true;
  // Augmentation starts once the network has found the keypoints (augmented
  // from the start it stays on its all-zero-heatmap plateau), or at the latest
  // after augmentByShare of the epochs (on a few annotations it never finds
  // them unaugmented); docs/training.md has the runs behind these defaults.
  double augmentAfterErrorPx = 20.0;
  double augmentByShare = 0.3;
  // The ramp lasts augmentWarmupEpochs, and at least augmentWarmupBatches, so
  // that a small set's few batches do not meet the augmentation all at once.
  int augmentWarmupEpochs = 10;
  int augmentWarmupBatches = 600;
  // Share of the augmented images also turned by up to 180 degrees about the
  // object (augmentSample's turnShare; 0: none, the default until now).
  double augmentTurnShare = 0.0;
  bool cosineLearningRate = true;  // decay to 5 % of learningRate by the last epoch
  std::string pretrained;          // weights file (.hsm) to start from
  // Photographs for background replacement (half of the replacements; none: procedural only).
  std::vector<std::string> backgroundPhotos;
  std::uint64_t seed = 12345;
  int threads = 0;
  bool resume = false;
  std::string command;
  PhaseProgressCallback onPhase;  // within each epoch, when set
};

struct ObserverEpochLog {
  int epoch = 0, epochs = 0;
  double loss = 0.0, validationLoss = 0.0, validationErrorPx = 0.0, wallSeconds = 0.0;
  double augmentShare = 0.0;  // share of the epoch's images augmented
  bool validated = true;      // false: validation skipped this epoch (values repeat the last)
  bool best = false;
};

struct ObserverTrainResult {
  int epochsDone = 0;
  bool stopped = false;
  double bestValidationLoss = 0.0, bestValidationErrorPx = 0.0;
  int trainImages = 0, validationImages = 0;
  std::string bestModelPath;
};

using ObserverEpochCallback = std::function<bool(const ObserverEpochLog&)>;
ObserverTrainResult trainObserver(const ObserverTrainConfig& config, const ObserverEpochCallback& onEpoch,
                                  const std::atomic<bool>* stop = nullptr);

}  // namespace hyperservo
