#pragma once
// Stage 3: end-to-end self-supervised fine-tuning of the observer and the
// controller together (paper Sec. III-C, DESIGN §5). The integrated model is
// one LibTorch graph: NO(I*) -> s*, NO(I) -> s, HPN(s*) -> NC, NC(s* - s) -> V.
// DAgger in simulation with rendered images: each epoch rolls out a mixture of
// the PBVS teacher and the integrated model, labels every visited state with
// PBVS from the true poses, and aggregates D_NC (keypoints, V), D_E2E (image,
// desired image, V); training minimises L = L_NC + L_NO + L_E2E on batches of
// 512, 2 (the labelled images of stage 2, augmented) and 1. The model with the
// smallest E2E validation loss (20 % of the episodes; the best so far is
// scored again on each epoch's grown set) is kept and starts the next epoch. LibTorch stays inside the .cpp.
//
//   E2eTrainConfig c;
//   c.controllerModel = "hpn.hsm"; c.observerModel = "observer.hsm";
//   c.annotationsFile = "data/annotations.json"; c.imagesDir = "data/images";
//   c.object = ObjectModel::loadByNameOrPath("apriltag"); c.outDir = "runs/e2e/1";
//   E2eTrainResult r = trainEndToEnd(c, onEpoch, &stopFlag);
//   // r.bestControllerPath, r.bestObserverPath: eval --model ... --observer-model ...

#include "geometry/camera.h"
#include "geometry/se3.h"
#include "render/image.h"
#include "render/scene_kind.h"
#include "scene/object_model.h"
#include "scene/protocol.h"

#include <atomic>
#include "train/phase_progress.h"

#include <functional>
#include <string>
#include <vector>

namespace hyperservo {

struct E2eTrainConfig {
  std::string controllerModel, observerModel;  // stage 1 and stage 2 models (.hsm)
  std::string annotationsFile, imagesDir;      // D_NO: the observer's labelled images
  int annotationCount = 0;  // D_NO: the first N labelled images of the file (0: all), as stage 2's --count
  ObjectModel object;
  CameraModel camera;
  ProtocolConfig protocol;
  SceneKind scene = SceneKind::Unseen;  // where the robot collects its images
  // sim: the protocol's simulated camera (fast). ur5-sim: the simulated UR5
  // through the safety layer and the servo loop at 10 Hz (real time).
  // ur://HOST[:PORT]: a UR or `hyperservo emulate-ur`, the same loop; its
  // labels come from the robot's poses with the standard work cell's bMo.
  std::string robot = "sim";
  int scriptPort = 30002;
  std::vector<std::string> backgroundImages;
  // Photographs for the D_NO batches' background replacement (as stage 2's --background-photos).
  std::vector<std::string> backgroundPhotos;
  int epochs = 5;                // the paper's 5 DAgger epochs
  int stepsPerEpoch = 2000;      // of 2,000 steps
  int iterationsPerEpoch = 500;  // optimisation steps per epoch (the paper does not say)
  int ncBatch = 512, noBatch = 2, e2eBatch = 1;
  double weightNc = 1.0, weightNo = 1.0, weightE2e = 1.0;
  // How much of L_E2E's gradient the controller (hyper-net and NC) takes;
  // the observer always takes all of it. 1 is the paper's joint update; 0
  // lets L_E2E teach the observer through a controller that only L_NC
  // trains (L_E2E's labels on noisy observed keypoints otherwise shrink the
  // controller's commands).
  double e2eControllerShare = 1.0;
  double learningRate = 1e-4;  // the observer's (Adam)
  // The controller's: where stage 1 ends (its cosine's floor), since a fresh
  // Adam moves every weight by about its rate per step whatever the gradient
  // (docs/training.md); 0 freezes it.
  double controllerLearningRate = 1e-5;
  double beta0 = 0.5, betaDecay = 0.5;  // the teacher acts with probability beta0 * betaDecay^epoch
  // The labels' law: empty takes the controller model's stage-1 teacher (its
  // metadata), else pbvs (the paper's); or any classical law by name.
  std::string teacher;
  // L_NC's form: empty takes the controller model's stage-1 loss (mse or
  // relative, with its floor); stage 1's relative loss is what keeps the
  // small commands near the goal, and MSE here loses them.
  std::string ncLoss;
  double teacherLambda = 0.4;
  // Rehearsal: each epoch also rolls out the current controller (the mixture
  // with the teacher) on true keypoints in the kinematic simulation, with no
  // image, and adds these teacher-labelled steps to D_NC, so that L_NC keeps
  // the controller's stage-1 competence while L_E2E adapts it to the observer.
  // 0 turns it off (D_NC then holds only the robot's steps).
  int ncRehearsalSteps = 10000;
  // Labels from the robot's motion (train/motion_labels.h), beside L_E2E:
  // the frames of each training episode, labelled where the observer's own
  // detections agree on one object pose, join L_NO's batches, this many per
  // step (not augmented: their backgrounds are the scene's). 0: the paper's
  // stage 3, whose only signal from the robot's scene is L_E2E.
  int motionLabelBatch = 0;
  int maxEpisodeSteps = 300;
  int maxPairs = 8000;  // D_E2E keeps the newest pairs (each is a 320x240 image)
  std::uint64_t seed = 2024;
  int threads = 0;
  bool resume = false;
  std::string outDir, command;
  PhaseProgressCallback onPhase;  // within each epoch, when set
};

struct E2eEpochLog {
  int epoch = 0, epochs = 0;
  double lossNc = 0.0, lossNo = 0.0, lossE2e = 0.0;  // mean training terms (unweighted)
  double validationE2e = 0.0;                        // mean E2E MSE on the validation pairs
  double bestValidationE2e = 0.0;                    // the best model's, on the same pairs
  double collectSuccessRate = 0.0;                   // episodes of the mixture policy that converged
  // Labels from motion: episodes labelled of those tried, frames kept, and
  // (in simulation) the mean distance from the true keypoints of the labels
  // and of the detections they came from, over this epoch's labelled episodes.
  int motionLabelledEpisodes = 0, motionLabelTries = 0;
  long motionLabelledFrames = 0;
  double motionLabelErrorPx = 0.0, motionLabelObserverErrorPx = 0.0;
  double beta = 0.0;
  long pairs = 0, validationPairs = 0, ncSamples = 0;
  double collectSeconds = 0.0, trainSeconds = 0.0, wallSeconds = 0.0;
  bool best = false;
};

struct E2eTrainResult {
  int epochsDone = 0;
  bool stopped = false;
  double bestValidationE2e = 0.0;
  std::string bestControllerPath, bestObserverPath;
};

// Returns false to stop after the epoch. A run folder: config.json,
// log.jsonl, metrics.json, best_controller.hsm, best_observer.hsm,
// last_*.hsm, optimizer.pt, state.json. A resumed run starts from its best
// models and collects fresh data (the aggregate is not kept on disk).
E2eTrainResult trainEndToEnd(const E2eTrainConfig& config, const std::function<bool(const E2eEpochLog&)>& onEpoch,
                             const std::atomic<bool>* stop = nullptr);

// One L_E2E evaluation and backward pass on an image pair, for tests: the
// gradient norms reaching the observer and the controller (hyper-net).
struct E2eGradients {
  double loss = 0.0, observerGradientNorm = 0.0, controllerGradientNorm = 0.0;
};
E2eGradients e2eGradients(const std::string& controllerModel, const std::string& observerModel,
                          const ObjectModel& object, const CameraModel& camera, const RgbImage& current,
                          const RgbImage& desired, const Twist& target);

}  // namespace hyperservo
