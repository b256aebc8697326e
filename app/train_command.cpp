#include "commands.h"
#include "progress.h"

#include "eval/evaluation.h"
#include "nn/neural_controller.h"
#include "nn/observer_spec.h"
#include "render/image.h"
#include "render/scene_kind.h"
#include "train/controller_trainer.h"
#include "train/e2e_trainer.h"
#include "train/observer_trainer.h"
#include "train/unsupervised_observer_trainer.h"
#include "util/errors.h"
#include "util/json_io.h"
#include "util/resources.h"
#include "util/stage_clock.h"

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

namespace hyperservo::cli {

namespace {

// The options every trainer shares besides its config.
struct CommonTrainFlags {
  CommonTrainFlags() : camera(resourcePath("cameras/default.json")) {}
  std::string object = "apriltag";
  std::string camera;
  std::string progress = "bar";
};

void declareCommonTrainFlags(CLI::App* command, CommonTrainFlags& f, bool& resume, std::string& out) {
  command->add_option("--object", f.object, "apriltag, charging_port, toy_horse, water_cup, or an object JSON file");
  command->add_option("--camera", f.camera, "camera intrinsics JSON");
  command->add_option("--out", out, "the run folder: config.json, log.jsonl, checkpoints, best and last models")
      ->required();
  command->add_flag("--resume", resume, "go on from the run folder's last checkpoint");
  addProgressOption(command, f.progress);
}

// The default images folder of a COCO file: images/ beside it.
std::string imagesBeside(const std::string& annotationsFile) {
  return (std::filesystem::path(annotationsFile).parent_path() / "images").string();
}

struct ObserverFlags {
  ObserverTrainConfig config;
  bool unsupervised = false;
  UnsupervisedObserverTrainConfig unsupervisedConfig;
  std::string scene = "lab";
  std::string protocol = "sim";
  CommonTrainFlags common;
  bool noAugment = false;
  std::string schedule = "cosine";
  std::string photos;
};

// `train observer --unsupervised`: keypoints learnt from rendered views, no labels.
int runTrainUnsupervisedObserver(ObserverFlags& f, const CLI::App& command) {
  for (const char* labelled : {"--dataset", "--images", "--count", "--backbone", "--stride", "--pretrained", "--resume",
                               "--no-augment", "--background-photos"}) {
    if (given(command, labelled)) {
      throw InputError::ofField(std::string(labelled).substr(2),
                                std::string(": ") + labelled + " is for labelled images, not --unsupervised");
    }
  }
  UnsupervisedObserverTrainConfig& config = f.unsupervisedConfig;
  config.command = typedCommand();
  config.object = ObjectModel::loadByNameOrPath(f.common.object);
  config.camera = CameraModel::load(f.common.camera);
  config.protocol = ProtocolConfig::loadByNameOrPath(f.protocol);
  config.scene = sceneKindNamed(f.scene);
  config.outDir = f.config.outDir;
  if (given(command, "--epochs")) config.epochs = f.config.epochs;
  config.batchSize = given(command, "--batch-size") ? f.config.batchSize : config.batchSize;
  config.learningRate = f.config.learningRate;
  config.seed = f.config.seed;
  config.threads = f.config.threads;
  const ProgressMode mode = parseProgressMode(f.common.progress);
  ProgressReporter reporter(mode, "train observer --unsupervised");
  config.onPhase = [&](const PhaseProgress& p) { reporter.phase(p); };
  InterruptGuard interrupts;
  const UnsupervisedObserverTrainResult result = trainUnsupervisedObserver(
      config,
      [&](const UnsupervisedObserverEpochLog& e) {
        if (reporter.jsonLines()) {
          reporter.event({{"event", "epoch"},
                          {"epoch", e.epoch},
                          {"epochs", e.epochs},
                          {"loss", e.loss},
                          {"validation_loss", e.validationLoss},
                          {"consistency_rms_px", e.consistencyRmsPx},
                          {"nearest_keypoint_cm", e.nearestKeypointCm},
                          {"keypoint_breadth_cm", e.keypointBreadthCm},
                          {"wall_s", e.wallSeconds}});
        } else {
          reporter.update(e.epoch, e.epochs);
          reporter.line(printfText(
              "epoch %d/%d  loss %.4g (depth %.3g, parts %.3g, separation %.3g, inside %.3g, "
              "turn %.3g, views %.3g, spread %.3g, breadth %.3g)  validation loss %.4g  consistency "
              "%.1f px  nearest keypoint %.1f cm  breadth %.1f cm  (%.0f s)%s",
              e.epoch, e.epochs, e.loss, e.depthLoss, e.segmentationLoss, e.separationLoss, e.insideLoss,
              e.equivarianceLoss, e.multiViewLoss, e.spreadLoss, e.breadthLoss, e.validationLoss, e.consistencyRmsPx,
              e.nearestKeypointCm, e.keypointBreadthCm, e.wallSeconds, e.best ? "  best" : ""));
        }
        return !InterruptGuard::requested();
      },
      &InterruptGuard::flag());
  reporter.finish();
  return reporter.conclude({{"epochs_done", result.epochsDone},
                            {"best_validation_loss", result.bestValidationLoss},
                            {"best_consistency_rms_px", result.bestConsistencyRmsPx},
                            {"best_model", result.bestModelPath},
                            {"preview", result.previewPath},
                            {"out", config.outDir}},
                           result.stopped);
}

// `train observer`: stage 2 on labelled images.
int runTrainObserver(ObserverFlags& f, const CLI::App& command) {
  if (f.unsupervised) return runTrainUnsupervisedObserver(f, command);
  if (f.config.annotationsFile.empty()) {
    throw InputError::ofField("dataset", ": --dataset is required (or --unsupervised, which needs no labels)");
  }
  ObserverTrainConfig& config = f.config;
  config.command = typedCommand();
  if (!given(command, "--images")) config.imagesDir = imagesBeside(config.annotationsFile);
  config.object = ObjectModel::loadByNameOrPath(f.common.object);
  config.camera = CameraModel::load(f.common.camera);
  if (!given(command, "--stride")) config.stride = config.backbone == "light" ? 4 : 8;
  config.augment = !f.noAugment;
  config.cosineLearningRate = f.schedule == "cosine";
  const std::string& photos = f.photos;
  const ProgressMode mode = parseProgressMode(f.common.progress);
  checkObserverArchitecture(config.backbone, config.stride);  // before the data set is read
  if (!photos.empty()) config.backgroundPhotos = listImageFilesRecursively(photos, "--background-photos " + photos);
  ProgressReporter reporter(mode, "train observer");
  config.onPhase = [&](const PhaseProgress& p) { reporter.phase(p); };
  InterruptGuard interrupts;
  const ObserverTrainResult result = trainObserver(
      config,
      [&](const ObserverEpochLog& e) {
        if (reporter.jsonLines()) {
          reporter.event({{"event", "epoch"},
                          {"epoch", e.epoch},
                          {"epochs", e.epochs},
                          {"loss", e.loss},
                          {"validation_loss", e.validationLoss},
                          {"validation_error_px", e.validationErrorPx},
                          {"validated", e.validated},
                          {"wall_s", e.wallSeconds}});
        } else {
          reporter.update(e.epoch, e.epochs);
          reporter.line(e.validated
                            ? printfText("epoch %d/%d  loss %.4g  validation loss %.4g  error %.2f px  (%.0f s)%s",
                                         e.epoch, e.epochs, e.loss, e.validationLoss, e.validationErrorPx,
                                         e.wallSeconds, e.best ? "  best" : "")
                            : printfText("epoch %d/%d  loss %.4g  (not validated this epoch)  (%.0f s)", e.epoch,
                                         e.epochs, e.loss, e.wallSeconds));
        }
        return !InterruptGuard::requested();
      },
      &InterruptGuard::flag());
  reporter.finish();
  return reporter.conclude({{"epochs_done", result.epochsDone},
                            {"train_images", result.trainImages},
                            {"validation_images", result.validationImages},
                            {"best_validation_loss", result.bestValidationLoss},
                            {"best_validation_error_px", result.bestValidationErrorPx},
                            {"best_model", result.bestModelPath},
                            {"out", config.outDir}},
                           result.stopped);
}

struct E2eFlags {
  E2eTrainConfig config;
  CommonTrainFlags common;
  std::string robot = "sim";
  std::string backgrounds;
  std::string photos;
  bool profile = false;
};

// `train e2e`: stage 3, observer and controller fine-tuned together.
int runTrainE2e(E2eFlags& f, const CLI::App& command) {
  E2eTrainConfig& config = f.config;
  config.command = typedCommand();
  if (!given(command, "--images")) config.imagesDir = imagesBeside(config.annotationsFile);
  config.object = ObjectModel::loadByNameOrPath(f.common.object);
  config.camera = CameraModel::load(f.common.camera);
  const std::string& robot = f.robot;
  const std::string& backgrounds = f.backgrounds;
  const std::string& photos = f.photos;
  const ProgressMode mode = parseProgressMode(f.common.progress);
  const bool profile = f.profile;
  StageClock::enable(profile);
  if (robot != "sim" && robot != "ur5-sim" && robot.rfind("ur://", 0) != 0) {
    throw InputError("--robot: expected sim, ur5-sim or ur://HOST[:PORT], got \"" + robot + "\"");
  }
  config.robot = robot;
  if (!backgrounds.empty()) config.backgroundImages = listBackgroundImages(backgrounds);
  if (!photos.empty()) config.backgroundPhotos = listImageFilesRecursively(photos, "--background-photos " + photos);
  ProgressReporter reporter(mode, "train e2e");
  config.onPhase = [&](const PhaseProgress& p) { reporter.phase(p); };
  InterruptGuard interrupts;
  const auto trainStart = std::chrono::steady_clock::now();
  const E2eTrainResult result = trainEndToEnd(
      config,
      [&](const E2eEpochLog& e) {
        nlohmann::json j = {{"event", "epoch"},
                            {"epoch", e.epoch},
                            {"epochs", e.epochs},
                            {"loss", e.lossNc + e.lossNo + e.lossE2e},
                            {"loss_nc", e.lossNc},
                            {"loss_no", e.lossNo},
                            {"loss_e2e", e.lossE2e},
                            {"validation_e2e", e.validationE2e},
                            {"collect_success_rate", e.collectSuccessRate},
                            {"pairs", e.pairs},
                            {"wall_s", e.wallSeconds}};
        if (config.motionLabelBatch > 0) {
          j["motion_labels"] = {{"episodes", e.motionLabelledEpisodes},
                                {"tried", e.motionLabelTries},
                                {"frames", e.motionLabelledFrames},
                                {"error_px", e.motionLabelErrorPx},
                                {"observer_error_px", e.motionLabelObserverErrorPx}};
        }
        if (reporter.jsonLines()) {
          reporter.event(j);
        } else {
          reporter.update(e.epoch, e.epochs);
          reporter.line(printfText(
              "epoch %d/%d  L_NC %.3g  L_NO %.3g  L_E2E %.3g  validation E2E %.3g  collection SR %.0f %%  (%.0f s)%s",
              e.epoch, e.epochs, e.lossNc, e.lossNo, e.lossE2e, e.validationE2e, 100.0 * e.collectSuccessRate,
              e.wallSeconds, e.best ? "  best" : ""));
          if (config.motionLabelBatch > 0) {
            reporter.line(printfText(
                "  labels from motion: %d of %d episodes, %ld frames, %.2f px from the truth (detections %.2f px)",
                e.motionLabelledEpisodes, e.motionLabelTries, e.motionLabelledFrames, e.motionLabelErrorPx,
                e.motionLabelObserverErrorPx));
          }
        }
        return !InterruptGuard::requested();
      },
      &InterruptGuard::flag());
  reporter.finish();
  if (profile)
    writeStageProfile(std::chrono::duration<double>(std::chrono::steady_clock::now() - trainStart).count(),
                      config.outDir);
  return reporter.conclude({{"epochs_done", result.epochsDone},
                            {"best_validation_e2e", result.bestValidationE2e},
                            {"best_controller", result.bestControllerPath},
                            {"best_observer", result.bestObserverPath},
                            {"out", config.outDir}},
                           result.stopped);
}

struct ControllerFlags {
  ControllerTrainConfig config;
  CommonTrainFlags common;
  std::string protocol = "sim";
  std::string arch = "hpn";
  std::string ibvsInteraction = "mean";
  std::string desiredPoses;
  std::string keypointObserverScene = "lab";
};

// `train controller`: stage 1, DAgger imitation of a PBVS teacher.
int runTrainController(ControllerFlags& f, const CLI::App& command) {
  ControllerTrainConfig& config = f.config;
  config.command = typedCommand();
  config.proceduralObjects = f.common.object == "any";
  if (!config.proceduralObjects) config.object = ObjectModel::loadByNameOrPath(f.common.object);
  config.camera = CameraModel::load(f.common.camera);
  config.protocol = ProtocolConfig::loadByNameOrPath(f.protocol);
  const std::string& arch = f.arch;
  config.architecture = parseArchitecture(arch);
  config.spec.ibvsInteraction = parseIbvsInteraction(f.ibvsInteraction);
  if (given(command, "--desired-poses")) config.heldDesiredPoses = loadDesiredPoses(f.desiredPoses);
  config.keypointObserverScene = sceneKindNamed(f.keypointObserverScene);
  if (!config.initModel.empty()) {
    const ModelFile init = ModelFile::load(config.initModel);
    const ArchitectureSpec initSpec = NeuralNetwork::specFromMetadata(init.metadata, config.initModel);
    const Architecture initArchitecture = initSpec.architecture;
    if (given(command, "--arch") && initArchitecture != config.architecture) {
      throw InputError("--arch: " + arch + " does not match --init " + config.initModel + ", a " +
                       architectureName(initArchitecture) + " model");
    }
    if (given(command, "--ibvs-interaction") && initSpec.ibvsInteraction != config.spec.ibvsInteraction) {
      throw InputError("--ibvs-interaction: " + f.ibvsInteraction + " does not match --init " + config.initModel);
    }
    // Fine-tuning keeps the teacher and loss the model learnt from, unless told otherwise.
    const nlohmann::json training = init.metadata.value("training", nlohmann::json::object());
    if (!given(command, "--teacher")) config.teacher = training.value("teacher", config.teacher);
    if (!given(command, "--loss")) config.loss = training.value("loss", config.loss);
    if (!given(command, "--relative-floor"))
      config.relativeFloor = training.value("relative_floor", config.relativeFloor);
    if (!given(command, "--keypoint-noise-px"))
      config.keypointNoisePx = training.value("keypoint_noise_px", config.keypointNoisePx);
  }
  const ProgressMode mode = parseProgressMode(f.common.progress);

  ProgressReporter reporter(mode, "train " + arch);
  config.onPhase = [&](const PhaseProgress& p) { reporter.phase(p); };
  InterruptGuard interrupts;
  const ControllerTrainResult result = trainController(
      config,
      [&](const EpochLog& e) {
        nlohmann::json j = {{"event", "epoch"},
                            {"epoch", e.epoch},
                            {"epochs", e.epochs},
                            {"loss", e.loss},
                            {"dataset_size", e.datasetSize},
                            {"wall_s", e.wallSeconds}};
        if (e.successRate) {
          j["success_rate"] = *e.successRate;
          j["ts_mean"] = *e.successRate > 0.0 ? nlohmann::json(*e.tsMean) : nlohmann::json(nullptr);
        }
        if (reporter.jsonLines()) {
          reporter.event(j);
        } else {
          reporter.update(e.epoch, e.epochs);
          if (e.successRate) {
            const std::string ts = *e.successRate > 0.0 ? printfText("%.1f", *e.tsMean) : std::string("-");
            reporter.line(printfText("epoch %d/%d  loss %.3g  validation SR %.1f%%  TS %s  (%.0f s)%s", e.epoch,
                                     e.epochs, e.loss, 100.0 * *e.successRate, ts.c_str(), e.wallSeconds,
                                     e.best ? "  best" : ""));
          } else {
            reporter.line(printfText("epoch %d/%d  loss %.3g  (%.0f s)", e.epoch, e.epochs, e.loss, e.wallSeconds));
          }
        }
        return !InterruptGuard::requested();
      },
      &InterruptGuard::flag());
  reporter.finish();
  return reporter.conclude({{"epochs_done", result.epochsDone},
                            {"best_success_rate", result.bestSuccessRate},
                            {"best_ts_mean", result.bestTsMean},
                            {"best_model", result.bestModelPath},
                            {"out", config.outDir}},
                           result.stopped);
}

void declareTrainController(CommandLine& cli, CLI::App* train) {
  auto f = std::make_shared<ControllerFlags>();
  ControllerTrainConfig& c = f->config;
  CLI::App* command =
      train->add_subcommand("controller", "stage 1: the neural controller imitates a PBVS teacher, with DAgger");
  command->add_option("--arch", f->arch, "hpn (HPN-NC), fcn, densenet, ae, or ohpn (reads the object too)");
  command
      ->add_option("--ibvs-interaction", f->ibvsInteraction,
                   "ohpn: its IBVS step's interaction matrix, mean (of the desired and the current view's, current "
                   "depths estimated from the image) or desired")
      ->check(CLI::IsMember({"mean", "desired"}));
  declareCommonTrainFlags(command, f->common, c.resume, c.outDir);
  command->get_option("--object")
      ->description(
          "apriltag, charging_port, toy_horse, water_cup, an object JSON file, or any: a new procedural object "
          "every episode (ohpn)");
  command->add_option("--object-seed", c.trainObjectSeed, "with --object any: episode k's object seed is this + k")
      ->check(CLI::Range(std::uint64_t{0}, std::uint64_t{1} << 62));
  command
      ->add_option("--validation-object-seed", c.validationObjectSeed,
                   "with --object any: validation object i's seed is this + i, below --object-seed")
      ->check(CLI::Range(std::uint64_t{0}, std::uint64_t{1} << 62));
  command->add_option("--protocol", f->protocol, "the episodes' thresholds and pose ranges: sim, real, or a JSON file");
  command->add_option("--teacher", c.teacher, "pbvs, pbvs-centroid, pbvs-scaled or pbvs-centroid-scaled");
  command->add_option("--epochs", c.epochs, "training epochs")->check(CLI::Range(1, 100000));
  command->add_option("--steps-per-epoch", c.stepsPerEpoch, "DAgger steps collected per epoch")
      ->check(CLI::Range(1, 100000000));
  command->add_option("--batches", c.batchesPerEpoch, "gradient steps per epoch")->check(CLI::Range(0, 100000000));
  command->add_option("--batch-size", c.batchSize, "samples per gradient step")->check(CLI::Range(1, 1 << 20));
  command->add_option("--lr", c.learningRate, "Adam's learning rate")->check(CLI::Range(1e-9, 10.0));
  command
      ->add_option("--final-lr-ratio", c.finalLearningRateRatio,
                   "the learning rate at the last epoch, as a share of --lr")
      ->check(CLI::Range(0.0, 1.0));
  command->add_option("--loss", c.loss, "mse (the paper's) or relative (error over the teacher's speed)")
      ->check(CLI::IsMember({"mse", "relative"}));
  command->add_option("--relative-floor", c.relativeFloor, "the relative loss's floor on the teacher's speed")
      ->check(CLI::Range(1e-9, 10.0));
  command->add_option("--collect-tolerance-px", c.collectTolerancePx, "collection stops an episode this close to s*")
      ->check(CLI::Range(0.0, 1e6));
  command
      ->add_option("--keypoint-noise-px", c.keypointNoisePx, "Gaussian noise on what the learner reads (s and s*), px")
      ->check(CLI::Range(0.0, 50.0));
  command->add_option("--beta0", c.beta0, "DAgger: the teacher's share of the first epoch's actions")
      ->check(CLI::Range(0.0, 1.0));
  command->add_option("--beta-decay", c.betaDecay, "DAgger: the teacher's share shrinks by this factor each epoch")
      ->check(CLI::Range(0.0, 1.0));
  command
      ->add_option("--failure-steps", c.failureStepsPerEpoch,
                   "failure mining: steps per epoch from the learner's failed episodes")
      ->check(CLI::Range(0, 100000000));
  command->add_option("--failure-episodes-max", c.failureEpisodesMax, "failure mining: the most failed episodes kept")
      ->check(CLI::Range(1, 100000000));
  command->add_option("--max-dataset", c.maxDatasetSize, "the aggregated data set's cap, samples")
      ->check(CLI::Range(1000, 100000000));
  command->add_option("--eval-every", c.evalEvery, "epochs between validations")->check(CLI::Range(1, 100000));
  command->add_option("--eval-trials", c.evalTrials, "validation episodes")->check(CLI::Range(1, 1000000));
  addSeedOption(command, c.seed, "the training episodes' seed");
  command->add_option("--validation-seed", c.validationSeed, "the validation episodes' seed")
      ->check(CLI::Range(std::uint64_t{0}, std::uint64_t{1} << 62));
  command->add_option("--init", c.initModel, "fine-tune this model instead of starting afresh");
  command->add_option("--keypoint-observer", c.keypointObserverModel,
                      "the learner reads this unsupervised observer's keypoints on rendered images "
                      "(train observer --unsupervised); the teacher acts on the true pose");
  command
      ->add_option("--keypoint-observer-scene", f->keypointObserverScene,
                   "--keypoint-observer: the rendered scenes' style")
      ->check(CLI::IsMember(sceneKindNames()));
  command->add_option("--desired-poses", f->desiredPoses,
                      "held desired poses (JSON lines of oMd) instead of drawn ones");
  addThreadsOption(command, c.threads);
  cli.onRun(command, [f, command] { return runTrainController(*f, *command); });
}

void declareTrainObserver(CommandLine& cli, CLI::App* train) {
  auto f = std::make_shared<ObserverFlags>();
  ObserverTrainConfig& c = f->config;
  CLI::App* command = train->add_subcommand(
      "observer", "stage 2: the heatmap keypoint detector, from labelled images (or, --unsupervised, from none)");
  command->add_option("--dataset", c.annotationsFile,
                      "the labelled images, COCO keypoints (annotations.json); required unless --unsupervised");
  command->add_flag("--unsupervised", f->unsupervised,
                    "KOVIS's unsupervised keypoints: learnt from rendered views of --object, no labels");
  command->add_option("--keypoints", f->unsupervisedConfig.keypoints, "--unsupervised: how many keypoints to learn")
      ->check(CLI::Range(2, 32));
  command->add_option("--train-images", f->unsupervisedConfig.trainImages, "--unsupervised: views rendered to train on")
      ->check(CLI::Range(1, 10000000));
  command
      ->add_option("--validation-images", f->unsupervisedConfig.validationImages,
                   "--unsupervised: views rendered to validate on")
      ->check(CLI::Range(6, 10000000));
  command->add_option("--scene", f->scene, "--unsupervised: the views' scene style")
      ->check(CLI::IsMember(sceneKindNames()));
  command->add_option("--protocol", f->protocol, "--unsupervised: the views' poses: sim, real, or a JSON file");
  command
      ->add_option("--turn-equivariance", f->unsupervisedConfig.turnEquivarianceWeight,
                   "--unsupervised: the weight of the keypoints' turn equivariance (ours; 0: KOVIS's losses alone)")
      ->check(CLI::Range(0.0, 1e6));
  command
      ->add_option("--input-width", f->unsupervisedConfig.inputWidth,
                   "--unsupervised: the network's input width, a multiple of 32 (height: the camera's aspect)")
      ->check(CLI::Range(32, 1024));
  command
      ->add_option("--multi-view-consistency", f->unsupervisedConfig.multiViewWeight,
                   "--unsupervised: the weight of each keypoint's agreement with one object point over the views at "
                   "their rendered poses (ours; 0: off)")
      ->check(CLI::Range(0.0, 1e6));
  command
      ->add_option(
          "--object-spread", f->unsupervisedConfig.objectSpreadWeight,
          "--unsupervised: the weight that keeps the keypoints' triangulated object points apart (ours; 0: off)")
      ->check(CLI::Range(0.0, 1e6));
  command
      ->add_option("--object-breadth", f->unsupervisedConfig.objectBreadthWeight,
                   "--unsupervised: the weight that keeps the keypoints' triangulated object points off one line, "
                   "as each view sees them (ours; 0: off)")
      ->check(CLI::Range(0.0, 1e6));
  command
      ->add_option("--separation-sharpness", f->unsupervisedConfig.separationSharpness,
                   "--unsupervised: the keypoints' separation exp(-sharpness d), d in image halves (KOVIS: 20)")
      ->check(CLI::Range(0.1, 1000.0));
  command->add_option("--images", c.imagesDir, "the images' folder (default: images/ beside --dataset)");
  declareCommonTrainFlags(command, f->common, c.resume, c.outDir);
  command->add_option("--count", c.count, "use the first N labelled images, split 80/20 (0: all)")
      ->check(CLI::Range(0, 100000000));
  command->add_option("--backbone", c.backbone, "light (ours, from scratch) or resnet18")
      ->check(CLI::IsMember({"light", "resnet18"}));
  command->add_option("--stride", c.stride, "input pixels per heatmap cell (default: 4 for light, 8 for resnet18)")
      ->check(CLI::Range(1, 64))
      ->default_str("");
  command->add_option("--pretrained", c.pretrained, "start from these weights (.hsm)");
  command->add_option("--epochs", c.epochs, "training epochs")->check(CLI::Range(1, 1000000));
  command->add_option("--batch-size", c.batchSize, "images per gradient step")->check(CLI::Range(1, 4096));
  command->add_option("--lr", c.learningRate, "Adam's learning rate")->check(CLI::Range(1e-8, 1.0));
  command->add_option("--lr-schedule", f->schedule, "cosine (to 5 % at the last epoch) or constant")
      ->check(CLI::IsMember({"cosine", "constant"}));
  command->add_option("--validate-every", c.validateEvery, "epochs between validations")->check(CLI::Range(1, 1000000));
  command->add_flag("--no-augment", f->noAugment, "no augmentation (backgrounds, light, blur, occluders, turns)");
  command
      ->add_option("--augment-after-px", c.augmentAfterErrorPx,
                   "augmentation starts once validation error is below this, px")
      ->check(CLI::Range(0.0, 1e6));
  command->add_option("--augment-by", c.augmentByShare, "the share of augmented images once it starts")
      ->check(CLI::Range(0.0, 1.0));
  command->add_option("--augment-warmup", c.augmentWarmupEpochs, "epochs over which augmentation ramps up")
      ->check(CLI::Range(0, 1000000));
  command->add_option("--augment-warmup-batches", c.augmentWarmupBatches, "or this many batches, whichever is longer")
      ->check(CLI::Range(0, 100000000));
  command->add_option("--augment-turns", c.augmentTurnShare, "the share of images turned about the object (0: none)")
      ->check(CLI::Range(0.0, 1.0));
  command->add_option("--occluded-peak", c.occludedPeak, "the heatmap peak taught for keypoints labelled hidden")
      ->check(CLI::Range(0.0, 1.0));
  command->add_option("--background-photos", f->photos,
                      "a folder of photographs for background replacement (searched recursively)");
  addSeedOption(command, c.seed, "the split, augmentation and initialisation seed");
  addThreadsOption(command, c.threads);
  cli.onRun(command, [f, command] { return runTrainObserver(*f, *command); });
}

void declareTrainE2e(CommandLine& cli, CLI::App* train) {
  auto f = std::make_shared<E2eFlags>();
  E2eTrainConfig& c = f->config;
  CLI::App* command = train->add_subcommand("e2e", "stage 3: observer and controller fine-tuned together, end to end");
  command->add_option("--controller-model", c.controllerModel, "the stage-1 controller (.hsm)")->required();
  command->add_option("--observer-model", c.observerModel, "the stage-2 observer (.hsm)")->required();
  command->add_option("--dataset", c.annotationsFile, "the labelled images (COCO), the observer's regulariser L_NO")
      ->required();
  command->add_option("--images", c.imagesDir, "the images' folder (default: images/ beside --dataset)");
  command->add_option("--count", c.annotationCount, "use the first N labelled images (0: all)")
      ->check(CLI::Range(0, 100000000));
  declareCommonTrainFlags(command, f->common, c.resume, c.outDir);
  command->add_option("--robot", f->robot, "sim, ur5-sim (the simulated UR5) or ur://HOST[:PORT] (a real UR)");
  command->add_option("--script-port", c.scriptPort, "the UR controller's URScript port")->check(CLI::Range(1, 65535));
  addSceneOption(command, c.scene, "the rendered scenes' style");
  command->add_option("--backgrounds", f->backgrounds, "a folder of your own table images for unseen scenes");
  command->add_option("--background-photos", f->photos,
                      "a folder of photographs for the observer's background replacement");
  command->add_option("--epochs", c.epochs, "training epochs")->check(CLI::Range(1, 100000));
  command->add_option("--steps-per-epoch", c.stepsPerEpoch, "servo steps collected per epoch")
      ->check(CLI::Range(1, 10000000));
  command->add_option("--iterations", c.iterationsPerEpoch, "gradient steps per epoch")->check(CLI::Range(1, 10000000));
  command->add_option("--nc-batch", c.ncBatch, "controller samples per step (L_NC)")->check(CLI::Range(1, 65536));
  command->add_option("--no-batch", c.noBatch, "labelled images per step (L_NO)")->check(CLI::Range(1, 256));
  command->add_option("--e2e-batch", c.e2eBatch, "image pairs per step (L_E2E)")->check(CLI::Range(1, 256));
  command->add_option("--e2e-weight", c.weightE2e, "L_E2E's weight")->check(CLI::Range(0.0, 1e9));
  command->add_option("--no-weight", c.weightNo, "L_NO's weight")->check(CLI::Range(0.0, 1e9));
  command->add_option("--nc-weight", c.weightNc, "L_NC's weight")->check(CLI::Range(0.0, 1e9));
  command->add_option("--lr", c.learningRate, "the observer's learning rate")->check(CLI::Range(1e-9, 1.0));
  command->add_option("--controller-lr", c.controllerLearningRate, "the controller's learning rate")
      ->check(CLI::Range(0.0, 1.0));
  command->add_option("--beta", c.beta0, "DAgger: the teacher's share of the first epoch's actions")
      ->check(CLI::Range(0.0, 1.0));
  command->add_option("--teacher", c.teacher,
                      "the teacher that labels the collected steps (default: the controller's own)");
  command->add_option("--nc-loss", c.ncLoss, "mse or relative (default: the controller's own)");
  command
      ->add_option("--e2e-controller-share", c.e2eControllerShare,
                   "how much of L_E2E's gradient reaches the controller")
      ->check(CLI::Range(0.0, 1.0));
  command
      ->add_option("--nc-rehearsal-steps", c.ncRehearsalSteps, "stage-1 steps rehearsed per epoch, against forgetting")
      ->check(CLI::Range(0, 100000000));
  command
      ->add_option("--motion-label-batch", c.motionLabelBatch,
                   "labels from the robot's motion per L_NO batch (0: none)")
      ->check(CLI::Range(0, 64));
  addSeedOption(command, c.seed, "the collection and sampling seed");
  addThreadsOption(command, c.threads);
  command->add_flag("--profile", f->profile, "where the time went, per stage, to stderr and OUT/profile.json");
  cli.onRun(command, [f, command] { return runTrainE2e(*f, *command); });
}

}  // namespace

void declareTrain(CommandLine& cli) {
  CLI::App* train = addCommandGroup(cli, "train", "the three training stages: controller, observer, e2e",
                                    "expected \"train controller\", \"train observer\" or \"train e2e\"");
  declareTrainController(cli, train);
  declareTrainObserver(cli, train);
  declareTrainE2e(cli, train);
}

}  // namespace hyperservo::cli
