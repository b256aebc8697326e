#pragma once
// Stage 2 without labels, in the manner of KOVIS (Puang et al. 2020): the
// keypoint autoencoder (nn/keypoint_autoencoder.h) learns from rendered
// images of the object alone to rebuild each view's depth and a segmentation
// of the object's parts (its meshes) through K keypoints. The views are the protocol's: camera poses on the
// way from its initial to its desired poses. A run folder like stage 2's:
// config.json, log.jsonl, metrics.json, best.hsm, last.hsm, preview.png (the
// keypoints found on six validation images).
//
//   UnsupervisedObserverTrainConfig c;
//   c.object = ObjectModel::loadByNameOrPath("water_cup"); c.keypoints = 8; c.outDir = "runs/cup_kp";
//   UnsupervisedObserverTrainResult r = trainUnsupervisedObserver(c, onEpoch, &stopFlag);

#include "geometry/camera.h"
#include "geometry/se3.h"
#include "render/scene_kind.h"
#include "scene/object_model.h"
#include "scene/protocol.h"
#include "train/phase_progress.h"

#include <atomic>
#include <functional>
#include <string>
#include <vector>

namespace hyperservo {

struct UnsupervisedObserverTrainConfig {
  ObjectModel object;
  CameraModel camera;
  ProtocolConfig protocol;
  int keypoints = 8;
  // The network's input width (a multiple of 32); its height follows the
  // camera's aspect and must come out a multiple of 8.
  int inputWidth = 128;
  int trainImages = 3000, validationImages = 300;  // rendered once, at the start
  SceneKind scene = SceneKind::Lab;                // one table and light per 10 images
  int epochs = 20;
  int batchSize = 32;
  double learningRate = 1e-3;  // cosine to 1 % by the last epoch
  // Ours, beyond KOVIS's losses: the weight of turnEquivarianceLoss on each
  // batch turned by random angles (0: KOVIS's losses alone).
  double turnEquivarianceWeight = 10.0;
  // Ours, beyond KOVIS: the weight of multiViewConsistencyLoss over each
  // batch's views at their rendered poses (0: off).
  double multiViewWeight = 1000.0;
  // Ours: the weight of objectPointSpreadLoss on the batch's triangulated
  // keypoints, at a scale of an eighth of the object's collision box diagonal (0: off).
  double objectSpreadWeight = 10.0;
  // Ours: the weight of objectPointBreadthLoss on them, at the same scale (0: off, the default).
  double objectBreadthWeight = 0.0;
  // The separation's exp(-sharpness d), d in image halves (KOVIS: 20).
  double separationSharpness = 20.0;
  std::uint64_t seed = 12345;  // views, scenes, initialisation
  int threads = 0;
  std::string outDir, command;
  PhaseProgressCallback onPhase;
};

struct UnsupervisedObserverEpochLog {
  int epoch = 0, epochs = 0;
  double loss = 0.0, depthLoss = 0.0, segmentationLoss = 0.0, separationLoss = 0.0, insideLoss = 0.0;
  double equivarianceLoss = 0.0, multiViewLoss = 0.0, spreadLoss = 0.0, breadthLoss = 0.0;
  double validationLoss = 0.0;
  // Over the validation views: each keypoint triangulated from all of them at
  // the true poses, the RMS distance (camera pixels) of its detections to
  // that one 3D point's projections: 0 for keypoints fixed on the object.
  double consistencyRmsPx = 0.0;
  // Those triangulated points: the mean distance (cm) of each to its nearest
  // other, 0 when every keypoint is one point seen K times.
  double nearestKeypointCm = 0.0;
  // Their standard deviation (cm) along their second principal direction:
  // 0 when they lie on one line.
  double keypointBreadthCm = 0.0;
  double wallSeconds = 0.0;
  bool best = false;
};

struct UnsupervisedObserverTrainResult {
  int epochsDone = 0;
  bool stopped = false;
  double bestValidationLoss = 0.0, bestConsistencyRmsPx = 0.0;
  std::string bestModelPath, previewPath;
};

// How far keypoints are from being fixed points of the object: each keypoint
// (columns 2k, 2k + 1 of `pixels`, one row per view, camera pixels)
// triangulated (DLT) from every view at its true pose oMc, then the RMS over
// views and keypoints of its detections' distance to that point's projections.
// `points`, when given, receives the triangulated points (object frame, metres).
double keypointConsistencyRmsPx(const CameraModel& camera, const std::vector<Pose>& oMc, const Eigen::MatrixXd& pixels,
                                std::vector<Eigen::Vector3d>* points = nullptr);

using UnsupervisedObserverEpochCallback = std::function<bool(const UnsupervisedObserverEpochLog&)>;

// Throws InputError for a bad config (keypoints outside 2..32, no images, an input size the network cannot take).
UnsupervisedObserverTrainResult trainUnsupervisedObserver(const UnsupervisedObserverTrainConfig& config,
                                                          const UnsupervisedObserverEpochCallback& onEpoch,
                                                          const std::atomic<bool>* stop);

}  // namespace hyperservo
