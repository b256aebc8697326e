#include "cli_args.h"
#include "commands.h"
#include "progress.h"

#include "nn/neural_controller.h"
#include "nn/observer_spec.h"
#include "render/image.h"
#include "eval/evaluation.h"
#include "train/controller_trainer.h"
#include "train/e2e_trainer.h"
#include "train/observer_trainer.h"
#include "util/stage_clock.h"
#include "util/errors.h"
#include "util/stage_clock.h"
#include "util/json_io.h"
#include "util/resources.h"

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

namespace hyperservo::cli {

namespace {

// `train observer`: stage 2 on labelled images.
int runTrainObserver(int argc, char** argv, const std::string& command) {
  CliArgs args(argc, argv);
  ObserverTrainConfig config;
  config.command = command;
  config.annotationsFile = args.required("--dataset");
  config.imagesDir = args.value("--images", (std::filesystem::path(config.annotationsFile).parent_path() / "images").string());
  config.object = ObjectModel::loadByNameOrPath(args.value("--object", "apriltag"));
  config.camera = CameraModel::load(args.value("--camera", resourcePath("cameras/default.json")));
  config.count = static_cast<int>(args.integer("--count", 0, 0, 100000000));
  config.backbone = args.value("--backbone", "light");
  config.stride = static_cast<int>(args.integer("--stride", config.backbone == "light" ? 4 : 8, 1, 64));
  config.epochs = static_cast<int>(args.integer("--epochs", config.epochs, 1, 1000000));
  config.batchSize = static_cast<int>(args.integer("--batch-size", config.batchSize, 1, 4096));
  config.learningRate = args.number("--lr", config.learningRate, 1e-8, 1.0);
  config.augment = !args.flag("--no-augment");
  config.validateEvery = static_cast<int>(args.integer("--validate-every", 1, 1, 1000000));
  config.augmentAfterErrorPx = args.number("--augment-after-px", config.augmentAfterErrorPx, 0.0, 1e6);
  config.augmentByShare = args.number("--augment-by", config.augmentByShare, 0.0, 1.0);
  config.augmentWarmupEpochs = static_cast<int>(args.integer("--augment-warmup", config.augmentWarmupEpochs, 0, 1000000));
  config.augmentWarmupBatches = static_cast<int>(args.integer("--augment-warmup-batches", config.augmentWarmupBatches, 0, 100000000));
  config.augmentTurnShare = args.number("--augment-turns", config.augmentTurnShare, 0.0, 1.0);
  config.occludedPeak = args.number("--occluded-peak", config.occludedPeak, 0.0, 1.0);
  const std::string schedule = args.value("--lr-schedule", "cosine");
  if (schedule != "cosine" && schedule != "constant") {
    throw InputError("--lr-schedule: expected cosine or constant, got \"" + schedule + "\"");
  }
  config.cosineLearningRate = schedule == "cosine";
  config.pretrained = args.value("--pretrained", "");
  const std::string photos = args.value("--background-photos", "");
  config.seed = static_cast<std::uint64_t>(args.integer("--seed", 12345, 0, 1LL << 62));
  config.threads = static_cast<int>(args.integer("--threads", 0, 0, 1024));
  config.resume = args.flag("--resume");
  config.outDir = args.required("--out");
  const ProgressMode mode = parseProgressMode(args.value("--progress", "bar"));
  args.finish();
  checkObserverArchitecture(config.backbone, config.stride);  // before the data set is read
  if (!photos.empty()) config.backgroundPhotos = listImageFilesRecursively(photos, "--background-photos " + photos);
  ProgressReporter reporter(mode, "train observer");
  InterruptGuard interrupts;
  const ObserverTrainResult result = trainObserver(
      config,
      [&](const ObserverEpochLog& e) {
        if (reporter.jsonLines()) {
          reporter.event({{"event", "epoch"}, {"epoch", e.epoch}, {"epochs", e.epochs}, {"loss", e.loss},
                          {"validation_loss", e.validationLoss}, {"validation_error_px", e.validationErrorPx},
                          {"validated", e.validated}, {"wall_s", e.wallSeconds}});
        } else {
          reporter.update(e.epoch, e.epochs);
          if (mode != ProgressMode::None) {
            std::fprintf(stderr, "\nepoch %d/%d  loss %.4g  validation loss %.4g  error %.2f px  (%.0f s)%s\n", e.epoch,
                         e.epochs, e.loss, e.validationLoss, e.validationErrorPx, e.wallSeconds, e.best ? "  best" : "");
          }
        }
        return !InterruptGuard::requested();
      },
      &InterruptGuard::flag());
  reporter.finish();
  return reporter.conclude({{"epochs_done", result.epochsDone},
                               {"train_images", result.trainImages}, {"validation_images", result.validationImages},
                               {"best_validation_loss", result.bestValidationLoss},
                               {"best_validation_error_px", result.bestValidationErrorPx},
                               {"best_model", result.bestModelPath}, {"out", config.outDir}},
                          result.stopped);
}

// `train e2e`: stage 3, observer and controller fine-tuned together.
int runTrainE2e(int argc, char** argv, const std::string& command) {
  CliArgs args(argc, argv);
  E2eTrainConfig config;
  config.command = command;
  config.controllerModel = args.required("--controller-model");
  config.observerModel = args.required("--observer-model");
  config.annotationsFile = args.required("--dataset");
  config.imagesDir = args.value("--images", (std::filesystem::path(config.annotationsFile).parent_path() / "images").string());
  config.object = ObjectModel::loadByNameOrPath(args.value("--object", "apriltag"));
  config.camera = CameraModel::load(args.value("--camera", resourcePath("cameras/default.json")));
  const std::string robot = args.value("--robot", "sim");
  config.scene = args.value("--scene", "unseen");
  const std::string backgrounds = args.value("--backgrounds", "");
  const std::string photos = args.value("--background-photos", "");
  config.epochs = static_cast<int>(args.integer("--epochs", config.epochs, 1, 100000));
  config.stepsPerEpoch = static_cast<int>(args.integer("--steps-per-epoch", config.stepsPerEpoch, 1, 10000000));
  config.iterationsPerEpoch = static_cast<int>(args.integer("--iterations", config.iterationsPerEpoch, 1, 10000000));
  config.ncBatch = static_cast<int>(args.integer("--nc-batch", config.ncBatch, 1, 65536));
  config.noBatch = static_cast<int>(args.integer("--no-batch", config.noBatch, 1, 256));
  config.e2eBatch = static_cast<int>(args.integer("--e2e-batch", config.e2eBatch, 1, 256));
  config.weightE2e = args.number("--e2e-weight", config.weightE2e, 0.0, 1e9);
  config.weightNo = args.number("--no-weight", config.weightNo, 0.0, 1e9);
  config.weightNc = args.number("--nc-weight", config.weightNc, 0.0, 1e9);
  config.learningRate = args.number("--lr", config.learningRate, 1e-9, 1.0);
  config.controllerLearningRate = args.number("--controller-lr", config.controllerLearningRate, 0.0, 1.0);
  config.beta0 = args.number("--beta", config.beta0, 0.0, 1.0);
  config.teacher = args.value("--teacher", config.teacher);
  config.ncLoss = args.value("--nc-loss", config.ncLoss);
  config.e2eControllerShare = args.number("--e2e-controller-share", config.e2eControllerShare, 0.0, 1.0);
  config.annotationCount = static_cast<int>(args.integer("--count", 0, 0, 100000000));
  config.ncRehearsalSteps = static_cast<int>(args.integer("--nc-rehearsal-steps", config.ncRehearsalSteps, 0, 100000000));
  config.motionLabelBatch = static_cast<int>(args.integer("--motion-label-batch", config.motionLabelBatch, 0, 64));
  config.scriptPort = static_cast<int>(args.integer("--script-port", 30002, 1, 65535));
  config.seed = static_cast<std::uint64_t>(args.integer("--seed", static_cast<long long>(config.seed), 0, 1LL << 62));
  config.threads = static_cast<int>(args.integer("--threads", 0, 0, 1024));
  config.resume = args.flag("--resume");
  config.outDir = args.required("--out");
  const ProgressMode mode = parseProgressMode(args.value("--progress", "bar"));
  const bool profile = args.flag("--profile");
  args.finish();
  StageClock::enable(profile);
  if (robot != "sim" && robot != "ur5-sim" && robot.rfind("ur://", 0) != 0) {
    throw InputError("--robot: expected sim, ur5-sim or ur://HOST[:PORT], got \"" + robot + "\"");
  }
  config.robot = robot;
  if (!backgrounds.empty()) config.backgroundImages = listBackgroundImages(backgrounds);
  if (!photos.empty()) config.backgroundPhotos = listImageFilesRecursively(photos, "--background-photos " + photos);
  ProgressReporter reporter(mode, "train e2e");
  InterruptGuard interrupts;
  const auto trainStart = std::chrono::steady_clock::now();
  const E2eTrainResult result = trainEndToEnd(
      config,
      [&](const E2eEpochLog& e) {
        nlohmann::json j = {{"event", "epoch"}, {"epoch", e.epoch}, {"epochs", e.epochs}, {"loss", e.lossNc + e.lossNo + e.lossE2e},
                            {"loss_nc", e.lossNc}, {"loss_no", e.lossNo}, {"loss_e2e", e.lossE2e},
                            {"validation_e2e", e.validationE2e}, {"collect_success_rate", e.collectSuccessRate},
                            {"pairs", e.pairs}, {"wall_s", e.wallSeconds}};
        if (config.motionLabelBatch > 0) {
          j["motion_labels"] = {{"episodes", e.motionLabelledEpisodes}, {"tried", e.motionLabelTries},
                                {"frames", e.motionLabelledFrames}, {"error_px", e.motionLabelErrorPx},
                                {"observer_error_px", e.motionLabelObserverErrorPx}};
        }
        if (reporter.jsonLines()) {
          reporter.event(j);
        } else {
          reporter.update(e.epoch, e.epochs);
          if (mode != ProgressMode::None) {
            std::fprintf(stderr, "\nepoch %d/%d  L_NC %.3g  L_NO %.3g  L_E2E %.3g  validation E2E %.3g  collection SR %.0f %%  (%.0f s)%s\n",
                         e.epoch, e.epochs, e.lossNc, e.lossNo, e.lossE2e, e.validationE2e, 100.0 * e.collectSuccessRate,
                         e.wallSeconds, e.best ? "  best" : "");
            if (config.motionLabelBatch > 0) {
              std::fprintf(stderr, "  labels from motion: %d of %d episodes, %ld frames, %.2f px from the truth (detections %.2f px)\n",
                           e.motionLabelledEpisodes, e.motionLabelTries, e.motionLabelledFrames, e.motionLabelErrorPx,
                           e.motionLabelObserverErrorPx);
            }
          }
        }
        return !InterruptGuard::requested();
      },
      &InterruptGuard::flag());
  reporter.finish();
  if (profile) writeStageProfile(std::chrono::duration<double>(std::chrono::steady_clock::now() - trainStart).count(), config.outDir);
  return reporter.conclude({{"epochs_done", result.epochsDone}, {"best_validation_e2e", result.bestValidationE2e},
                            {"best_controller", result.bestControllerPath}, {"best_observer", result.bestObserverPath},
                            {"out", config.outDir}},
                           result.stopped);
}

}  // namespace

int runTrain(int argc, char** argv) {
  const std::string what = argc >= 1 ? argv[0] : "";
  if (what != "controller" && what != "observer" && what != "e2e") {
    throw InputError("train: expected \"train controller\", \"train observer\" or \"train e2e\"");
  }
  // The command line, frozen into the run's config and its model files.
  std::string command = "hyperservo train";
  for (int i = 0; i < argc; ++i) command += std::string(" ") + argv[i];
  if (what == "observer") return runTrainObserver(argc - 1, argv + 1, command);
  if (what == "e2e") return runTrainE2e(argc - 1, argv + 1, command);
  CliArgs args(argc - 1, argv + 1);
  ControllerTrainConfig config;
  config.command = command;
  config.object = ObjectModel::loadByNameOrPath(args.value("--object", "apriltag"));
  config.camera = CameraModel::load(args.value("--camera", resourcePath("cameras/default.json")));
  config.protocol = ProtocolConfig::loadByNameOrPath(args.value("--protocol", "sim"));
  config.initModel = args.value("--init", "");
  const std::string arch = args.value("--arch", "hpn");
  config.architecture = parseArchitecture(arch);
  config.teacher = args.value("--teacher", "pbvs");
  config.epochs = static_cast<int>(args.integer("--epochs", config.epochs, 1, 100000));
  config.stepsPerEpoch = static_cast<int>(args.integer("--steps-per-epoch", config.stepsPerEpoch, 1, 100000000));
  config.batchesPerEpoch = static_cast<int>(args.integer("--batches", config.batchesPerEpoch, 0, 100000000));
  config.batchSize = static_cast<int>(args.integer("--batch-size", config.batchSize, 1, 1 << 20));
  config.learningRate = args.number("--lr", config.learningRate, 1e-9, 10.0);
  config.loss = args.value("--loss", config.loss);
  config.relativeFloor = args.number("--relative-floor", config.relativeFloor, 1e-9, 10.0);
  config.collectTolerancePx = args.number("--collect-tolerance-px", config.collectTolerancePx, 0.0, 1e6);
  config.keypointNoisePx = args.number("--keypoint-noise-px", config.keypointNoisePx, 0.0, 50.0);
  config.finalLearningRateRatio = args.number("--final-lr-ratio", config.finalLearningRateRatio, 0.0, 1.0);
  config.beta0 = args.number("--beta0", config.beta0, 0.0, 1.0);
  config.betaDecay = args.number("--beta-decay", config.betaDecay, 0.0, 1.0);
  config.evalEvery = static_cast<int>(args.integer("--eval-every", config.evalEvery, 1, 100000));
  config.evalTrials = static_cast<int>(args.integer("--eval-trials", config.evalTrials, 1, 1000000));
  config.seed = static_cast<std::uint64_t>(args.integer("--seed", static_cast<long long>(config.seed), 0, 1LL << 62));
  config.validationSeed = static_cast<std::uint64_t>(
      args.integer("--validation-seed", static_cast<long long>(config.validationSeed), 0, 1LL << 62));
  config.maxDatasetSize = static_cast<int>(args.integer("--max-dataset", config.maxDatasetSize, 1000, 100000000));
  config.failureStepsPerEpoch =
      static_cast<int>(args.integer("--failure-steps", config.failureStepsPerEpoch, 0, 100000000));
  config.failureEpisodesMax =
      static_cast<int>(args.integer("--failure-episodes-max", config.failureEpisodesMax, 1, 100000000));
  config.threads = static_cast<int>(args.integer("--threads", 0, 0, 1024));
  config.resume = args.flag("--resume");
  if (args.has("--desired-poses")) config.heldDesiredPoses = loadDesiredPoses(args.value("--desired-poses", ""));
  if (!config.initModel.empty()) {
    const ModelFile init = ModelFile::load(config.initModel);
    const Architecture initArchitecture = NeuralNetwork::specFromMetadata(init.metadata, config.initModel).architecture;
    if (args.has("--arch") && initArchitecture != config.architecture) {
      throw InputError("--arch: " + arch + " does not match --init " + config.initModel + ", a " +
                       architectureName(initArchitecture) + " model");
    }
    // Fine-tuning keeps the teacher and loss the model learnt from, unless told otherwise.
    const nlohmann::json training = init.metadata.value("training", nlohmann::json::object());
    if (!args.has("--teacher")) config.teacher = training.value("teacher", config.teacher);
    if (!args.has("--loss")) config.loss = training.value("loss", config.loss);
    if (!args.has("--relative-floor")) config.relativeFloor = training.value("relative_floor", config.relativeFloor);
    if (!args.has("--keypoint-noise-px")) config.keypointNoisePx = training.value("keypoint_noise_px", config.keypointNoisePx);
  }
  config.outDir = args.required("--out");
  const ProgressMode mode = parseProgressMode(args.value("--progress", "bar"));
  args.finish();

  ProgressReporter reporter(mode, "train " + arch);
  InterruptGuard interrupts;
  const ControllerTrainResult result = trainController(
      config,
      [&](const EpochLog& e) {
        nlohmann::json j = {{"event", "epoch"}, {"epoch", e.epoch}, {"epochs", e.epochs}, {"loss", e.loss},
                            {"dataset_size", e.datasetSize}, {"wall_s", e.wallSeconds}};
        if (e.successRate) {
          j["success_rate"] = *e.successRate;
          j["ts_mean"] = *e.successRate > 0.0 ? nlohmann::json(*e.tsMean) : nlohmann::json(nullptr);
        }
        if (reporter.jsonLines()) {
          reporter.event(j);
        } else {
          reporter.update(e.epoch, e.epochs);
          if (e.successRate && mode != ProgressMode::None) {
            std::fprintf(stderr, "\nepoch %d/%d  loss %.3g  validation SR %.1f%%  TS %.1f  (%.0f s)%s\n", e.epoch,
                         e.epochs, e.loss, 100.0 * *e.successRate, *e.tsMean, e.wallSeconds,
                         e.best ? "  best" : "");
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

}  // namespace hyperservo::cli
