#include "train/observer_trainer.h"
#include "util/build_info.h"

#include "data/annotations.h"
#include "util/seeded_random.h"
#include "scene/object_pose.h"
#include "nn/observer_network.h"
#include "observe/heatmap_decoding.h"
#include "observe/observer.h"
#include "render/image.h"
#include "train/observer_augmentation.h"
#include "train/observer_loss.h"
#include "train/optimizer_checkpoint.h"
#include "util/errors.h"
#include "util/json_io.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

namespace hyperservo {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;


// The steepest view among the training images whose keypoints are all
// labelled and fit a rigid view (PnP on the labels): what the model learnt
// from, which the observer answers for (ObserverRules::beyondTrainingViewsDeg).
nlohmann::json trainingViews(const std::vector<ObserverSample>& train, const ObjectModel& object, const CameraModel& camera,
                             double toCamera) {
  double steepest = 0.0;
  int posed = 0;
  for (const ObserverSample& sample : train) {
    if (std::count(sample.labeled.begin(), sample.labeled.end(), true) != static_cast<long>(object.size())) continue;
    Eigen::VectorXd pixels(2 * object.size());
    for (std::size_t k = 0; k < object.size(); ++k) {
      pixels(2 * k) = toCameraPixel(static_cast<double>(sample.keypoints[k].x), toCamera);
      pixels(2 * k + 1) = toCameraPixel(static_cast<double>(sample.keypoints[k].y), toCamera);
    }
    const std::optional<Pose> cMo = estimateObjectPose(camera, object, pixels);
    if (!cMo || (object.size() >= 4 && rigidReprojectionRmsPx(camera, object, pixels, *cMo) > 3.0)) continue;
    steepest = std::max(steepest, viewAngleDeg(object, *cMo));
    ++posed;
  }
  nlohmann::json j = {{"images_posed", posed}, {"images", train.size()}};
  // No posed image: nothing known, so no limit from the training views.
  j["max_view_angle_deg"] = posed > 0 ? steepest : 90.0;
  return j;
}

}  // namespace

ObserverTrainResult trainObserver(const ObserverTrainConfig& config, const ObserverEpochCallback& onEpoch,
                                  const std::atomic<bool>* stop) {
  const auto start = Clock::now();
  torch::set_num_threads(config.threads > 0 ? config.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  torch::manual_seed(config.seed);
  ObserverSpec spec;
  spec.backbone = config.backbone;
  spec.keypoints = static_cast<int>(config.object.size());
  spec.stride = config.stride;
  spec.inputWidth = config.camera.width / 2;
  spec.inputHeight = config.camera.height / 2;
  const double toCamera = static_cast<double>(config.camera.width) / spec.inputWidth;

  std::vector<ObserverSample> train, validation;
  loadObserverSamples(config.annotationsFile, config.imagesDir, config.object, config.camera, spec, config.count, train,
                      validation);

  const BackgroundPhotos photos(config.backgroundPhotos);
  const fs::path dir(config.outDir);
  fs::create_directories(dir);
  ObserverNet net(spec);
  if (!config.pretrained.empty()) net->importFrom(ModelFile::load(config.pretrained));
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(config.learningRate));
  ObserverTrainResult result;
  result.trainImages = static_cast<int>(train.size());
  result.validationImages = static_cast<int>(validation.size());
  result.bestValidationLoss = std::numeric_limits<double>::infinity();
  int firstEpoch = 0;
  double lastValidationLoss = 0.0, lastValidationErrorPx = 0.0;
  // The first epoch with augmentation (-1: not yet), from the validation error.
  int augmentFrom = config.augmentAfterErrorPx <= 0 ? 0 : -1;
  std::string log;
  const auto outlined = std::count_if(train.begin(), train.end(), [](const ObserverSample& s) { return !s.outline.empty(); });
  const nlohmann::json configJson = {{"object", config.object.name}, {"backbone", spec.backbone},
                                     {"stride", spec.stride}, {"annotations", config.annotationsFile}, {"images", config.imagesDir},
                                     {"count", config.count}, {"train_images", train.size()},
                                     {"validation_images", validation.size()}, {"epochs", config.epochs},
                                     {"batch_size", config.batchSize}, {"learning_rate", config.learningRate},
                                     {"gamma_h", config.gammaHeatmap}, {"gamma_k", config.gammaKeypoint},
                                     {"augment", config.augment}, {"augment_after_error_px", config.augmentAfterErrorPx},
                                     {"augment_by_share", config.augmentByShare},
                                     {"augment_warmup_epochs", config.augmentWarmupEpochs},
                                     {"augment_warmup_batches", config.augmentWarmupBatches},
                                     {"augment_turns", config.augmentTurnShare},
                                     {"background_photos", config.backgroundPhotos.size()},
                                     {"train_images_with_outline", outlined},
                                     {"learning_rate_schedule", config.cosineLearningRate ? "cosine" : "constant"},
                                     {"occluded_peak", config.occludedPeak},
                                     {"seed", config.seed}, {"command", config.command},
                                     {"hyperservo", buildInfoJson()}};
  const nlohmann::json views = trainingViews(train, config.object, config.camera, toCamera);
  auto modelFile = [&](const nlohmann::json& metrics) {
    ModelFile file;
    nlohmann::json names = nlohmann::json::array();
    for (const Keypoint& k : config.object.keypoints) names.push_back(k.name);
    file.metadata = {{"format", "hyperservo-observer"}, {"backbone", spec.backbone}, {"keypoints", spec.keypoints},
                     {"input_width", spec.inputWidth}, {"input_height", spec.inputHeight}, {"stride", spec.stride},
                     {"object", config.object.toJson()}, {"keypoint_names", names},
                     {"camera", config.camera.toJsonObject()}, {"training", configJson}, {"metrics", metrics},
                     {"training_views", views}, {"visibility", {{"occluded_peak", config.occludedPeak}}}};
    net->exportTo(file);
    return file;
  };
  if (config.resume) {
    if (!fs::exists(dir / "state.json")) throw InputError(config.outDir + ": nothing to resume (no state.json)");
    const auto state = JsonDocument::load((dir / "state.json").string()).root().raw();
    firstEpoch = state.at("epochs_done").get<int>();
    augmentFrom = state.value("augment_from_epoch", augmentFrom);
    result.bestValidationLoss = state.at("best_validation_loss").get<double>();
    result.bestValidationErrorPx = state.value("best_validation_error_px", 0.0);
    net->importFrom(ModelFile::load((dir / "last.hsm").string()));
    loadOptimizer(optimizer, dir / "optimizer.pt");
    std::ifstream oldLog(dir / "log.jsonl");
    log.assign(std::istreambuf_iterator<char>(oldLog), std::istreambuf_iterator<char>());
  } else {
    writeFileAtomically((dir / "config.json").string(), configJson.dump(2) + "\n");
  }

  // The augmentation ramp in epochs: augmentWarmupEpochs, and at least augmentWarmupBatches.
  const int batchesPerEpoch = std::max(1, static_cast<int>((train.size() + config.batchSize - 1) / config.batchSize));
  const int warmupEpochs = config.augmentWarmupEpochs <= 0 ? 0
      : std::max(config.augmentWarmupEpochs, (config.augmentWarmupBatches + batchesPerEpoch - 1) / batchesPerEpoch);
  for (int epoch = firstEpoch; epoch < config.epochs; ++epoch) {
    ObserverEpochLog entry;
    entry.epoch = epoch + 1;
    entry.epochs = config.epochs;
    SeededRandom random(streamSeed(config.seed, static_cast<std::uint64_t>(epoch), 61));
    std::vector<std::size_t> order(train.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    for (std::size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[static_cast<std::size_t>(random.uniform(0, 1) * i) % i]);
    double augmentShare = 0.0;
    if (config.augment && augmentFrom >= 0) {
      augmentShare = warmupEpochs <= 0 ? 1.0 : std::min(1.0, double(epoch - augmentFrom + 1) / warmupEpochs);
    }
    const double learningRate = config.cosineLearningRate
        ? config.learningRate * (0.05 + 0.95 * 0.5 * (1.0 + std::cos(M_PI * epoch / std::max(1, config.epochs))))
        : config.learningRate;
    for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(learningRate);
    net->train();
    double lossSum = 0;
    int batches = 0;
    bool stopping = false;
    for (std::size_t first = 0; first < order.size(); first += config.batchSize) {
      if (stop && stop->load()) {
        stopping = true;
        break;
      }
      std::vector<ObserverSample> samples;
      for (std::size_t j = first; j < std::min(order.size(), first + config.batchSize); ++j) {
        const bool augmented = random.uniform(0, 1) < augmentShare;
        samples.push_back(augmented ? augmentSample(train[order[j]], random, &photos, config.augmentTurnShare) : train[order[j]]);
      }
      const ObserverBatch batch = makeObserverBatch(samples, config.occludedPeak);
      const ObserverLossTerms terms = observerLoss(net->forward(batch.images), batch, spec, config.gammaHeatmap, config.gammaKeypoint, config.heatmapSigmaPx, toCamera);
      optimizer.zero_grad();
      terms.total.backward();
      optimizer.step();
      lossSum += terms.total.item<double>();
      ++batches;
      if (config.onPhase) config.onPhase({epoch + 1, config.epochs, "train", batches, batchesPerEpoch, "batches"});
    }
    if (stopping) {
      result.stopped = true;
      break;
    }
    entry.loss = batches ? lossSum / batches : 0.0;

    // Validation without augmentation; the smallest validation loss wins.
    const bool validating = (epoch + 1) % std::max(1, config.validateEvery) == 0 || epoch + 1 == config.epochs;
    net->eval();
    entry.validated = validating;
    if (validating) {
      torch::NoGradGuard noGrad;
      double lossTotal = 0, errorTotal = 0, count = 0;
      int validationBatches = 0;
      for (std::size_t first = 0; first < validation.size(); first += 16) {
        std::vector<ObserverSample> samples(validation.begin() + first, validation.begin() + std::min(validation.size(), first + 16));
        const ObserverBatch batch = makeObserverBatch(samples, config.occludedPeak);
        const ObserverLossTerms terms = observerLoss(net->forward(batch.images), batch, spec, config.gammaHeatmap, config.gammaKeypoint, config.heatmapSigmaPx, toCamera);
        lossTotal += terms.total.item<double>();
        errorTotal += terms.errorPx;
        if (config.onPhase) {
          config.onPhase({epoch + 1, config.epochs, "validate", static_cast<long>(std::min(validation.size(), first + 16)),
                          static_cast<long>(validation.size()), "images"});
        }
        count += terms.count;
        ++validationBatches;
      }
      lastValidationLoss = lossTotal / std::max(1, validationBatches);
      lastValidationErrorPx = count > 0 ? errorTotal / count : 0.0;
    }
    entry.validationLoss = lastValidationLoss;
    entry.validationErrorPx = lastValidationErrorPx;
    entry.wallSeconds = std::chrono::duration<double>(Clock::now() - start).count();
    if (augmentFrom < 0 && ((validating && entry.validationErrorPx < config.augmentAfterErrorPx) ||
                            epoch + 1 >= config.augmentByShare * config.epochs)) {
      augmentFrom = epoch + 1;
    }
    entry.augmentShare = augmentShare;
    if (validating && entry.validationLoss < result.bestValidationLoss) {
      entry.best = true;
      result.bestValidationLoss = entry.validationLoss;
      result.bestValidationErrorPx = entry.validationErrorPx;
      const nlohmann::json metrics = {{"epoch", entry.epoch}, {"validation_loss", entry.validationLoss},
                                      {"validation_error_px", entry.validationErrorPx}, {"wall_seconds", entry.wallSeconds}};
      modelFile(metrics).save((dir / "best.hsm").string());
      writeFileAtomically((dir / "metrics.json").string(), metrics.dump(2) + "\n");
    }
    log += nlohmann::json{{"epoch", entry.epoch}, {"loss", entry.loss}, {"validation_loss", entry.validationLoss},
                          {"validation_error_px", entry.validationErrorPx}, {"augmented", entry.augmentShare},
                          {"wall_s", entry.wallSeconds},
                          {"best", entry.best}}.dump() + "\n";
    // Checkpoints at validations (a resume redoes at most validateEvery - 1 epochs).
    if (validating) {
      writeFileAtomically((dir / "log.jsonl").string(), log);
      modelFile({}).save((dir / "last.hsm").string());
      saveOptimizer(optimizer, dir / "optimizer.pt");
      writeFileAtomically((dir / "state.json").string(),
                          nlohmann::json{{"epochs_done", entry.epoch}, {"best_validation_loss", result.bestValidationLoss},
                                         {"best_validation_error_px", result.bestValidationErrorPx},
                                         {"augment_from_epoch", augmentFrom}}.dump(2));
    }
    result.epochsDone = entry.epoch;
    if (onEpoch && !onEpoch(entry)) {
      result.stopped = entry.epoch < config.epochs;
      break;
    }
  }
  if (fs::exists(dir / "best.hsm")) result.bestModelPath = (dir / "best.hsm").string();
  return result;
}

}  // namespace hyperservo
