#include "train/observer_trainer.h"
#include "util/build_info.h"

#include "data/annotations.h"
#include "nn/observer_network.h"
#include "nn/tensor_threads.h"
#include "observe/heatmap_decoding.h"
#include "observe/observer.h"
#include "render/image.h"
#include "scene/object_pose.h"
#include "train/observer_augmentation.h"
#include "train/observer_loss.h"
#include "train/optimizer_checkpoint.h"
#include "util/errors.h"
#include "util/json_io.h"
#include "util/seeded_random.h"
#include "util/stage_clock.h"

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

// The steepest view among the training images whose keypoints are all
// labelled and fit a rigid view (PnP on the labels): what the model learnt
// from, which the observer answers for (ObserverRules::beyondTrainingViewsDeg).
nlohmann::json trainingViews(const std::vector<ObserverSample>& train, const ObjectModel& object,
                             const CameraModel& camera, double toCamera) {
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
  nlohmann::json document = {{"images_posed", posed}, {"images", train.size()}};
  // No posed image: nothing known, so no limit from the training views.
  document["max_view_angle_deg"] = posed > 0 ? steepest : 90.0;
  return document;
}

// Stage 2 as named phases: start or resume, then per epoch train (shuffled,
// with the augmentation's ramp), validate, and checkpoint at validations.
class ObserverTrainer {
 public:
  ObserverTrainer(const ObserverTrainConfig& config, const std::atomic<bool>* stop);
  ObserverTrainResult run(const ObserverEpochCallback& onEpoch);

 private:
  nlohmann::json makeConfigJson() const;
  ModelFile modelFile(const nlohmann::json& metrics);
  void startOrResume();
  double augmentShare(int epoch) const;
  double learningRate(int epoch) const;
  bool train(ObserverEpochLog& entry, int epoch);  // false when stopped within the epoch
  void validate(int epoch);
  void keepIfBest(ObserverEpochLog& entry);
  void checkpoint(const ObserverEpochLog& entry);
  bool stopRequested() const { return stop_ && stop_->load(); }

  const ObserverTrainConfig& config_;
  const std::atomic<bool>* stop_;
  Stopwatch wall_;
  ObserverSpec spec_;
  double toCamera_ = 2.0;  // camera pixels per input pixel
  std::vector<ObserverSample> train_, validation_;
  BackgroundPhotos photos_;
  fs::path dir_;
  ObserverNet net_{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer_;
  ObserverTrainResult result_;
  int firstEpoch_ = 0;
  double lastValidationLoss_ = 0.0, lastValidationErrorPx_ = 0.0;
  int augmentFrom_ = -1;  // the first epoch with augmentation (-1: not yet), from the validation error
  std::string log_;
  nlohmann::json views_;
  nlohmann::json configJson_;  // the run's settings, in config.json and every model file
  int batchesPerEpoch_ = 1, warmupEpochs_ = 0;
};

ObserverTrainer::ObserverTrainer(const ObserverTrainConfig& config, const std::atomic<bool>* stop)
    : config_(config), stop_(stop), dir_(config.outDir) {
  setTensorThreads(config.threads);
  torch::manual_seed(config.seed);
  spec_.backbone = config.backbone;
  spec_.keypoints = static_cast<int>(config.object.size());
  spec_.stride = config.stride;
  spec_.inputWidth = config.camera.width / 2;
  spec_.inputHeight = config.camera.height / 2;
  toCamera_ = static_cast<double>(config.camera.width) / spec_.inputWidth;
  loadObserverSamples(config.annotationsFile, config.imagesDir, config.object, config.camera, spec_, config.count,
                      train_, validation_);
  photos_ = BackgroundPhotos(config.backgroundPhotos);
  fs::create_directories(dir_);
  net_ = ObserverNet(spec_);
  if (!config.pretrained.empty()) net_->importFrom(ModelFile::load(config.pretrained));
  optimizer_ = std::make_unique<torch::optim::Adam>(net_->parameters(), torch::optim::AdamOptions(config.learningRate));
  result_.trainImages = static_cast<int>(train_.size());
  result_.validationImages = static_cast<int>(validation_.size());
  result_.bestValidationLoss = std::numeric_limits<double>::infinity();
  augmentFrom_ = config.augmentAfterErrorPx <= 0 ? 0 : -1;
  views_ = trainingViews(train_, config.object, config.camera, toCamera_);
  configJson_ = makeConfigJson();
  // The augmentation ramp in epochs: augmentWarmupEpochs, and at least augmentWarmupBatches.
  batchesPerEpoch_ = std::max(1, static_cast<int>((train_.size() + config.batchSize - 1) / config.batchSize));
  warmupEpochs_ = config.augmentWarmupEpochs <= 0
                      ? 0
                      : std::max(config.augmentWarmupEpochs,
                                 (config.augmentWarmupBatches + batchesPerEpoch_ - 1) / batchesPerEpoch_);
}

nlohmann::json ObserverTrainer::makeConfigJson() const {
  const auto outlined =
      std::count_if(train_.begin(), train_.end(), [](const ObserverSample& sample) { return !sample.outline.empty(); });
  return {{"object", config_.object.name},
          {"backbone", spec_.backbone},
          {"stride", spec_.stride},
          {"annotations", config_.annotationsFile},
          {"images", config_.imagesDir},
          {"count", config_.count},
          {"train_images", train_.size()},
          {"validation_images", validation_.size()},
          {"epochs", config_.epochs},
          {"batch_size", config_.batchSize},
          {"learning_rate", config_.learningRate},
          {"gamma_h", config_.gammaHeatmap},
          {"gamma_k", config_.gammaKeypoint},
          {"augment", config_.augment},
          {"augment_after_error_px", config_.augmentAfterErrorPx},
          {"augment_by_share", config_.augmentByShare},
          {"augment_warmup_epochs", config_.augmentWarmupEpochs},
          {"augment_warmup_batches", config_.augmentWarmupBatches},
          {"augment_turns", config_.augmentTurnShare},
          {"background_photos", config_.backgroundPhotos.size()},
          {"train_images_with_outline", outlined},
          {"learning_rate_schedule", config_.cosineLearningRate ? "cosine" : "constant"},
          {"occluded_peak", config_.occludedPeak},
          {"seed", config_.seed},
          {"command", config_.command},
          {"hyperservo", buildInfoJson()}};
}

ModelFile ObserverTrainer::modelFile(const nlohmann::json& metrics) {
  ModelFile file;
  nlohmann::json names = nlohmann::json::array();
  for (const Keypoint& k : config_.object.keypoints) names.push_back(k.name);
  file.metadata = {{"format", "hyperservo-observer"},
                   {"backbone", spec_.backbone},
                   {"keypoints", spec_.keypoints},
                   {"input_width", spec_.inputWidth},
                   {"input_height", spec_.inputHeight},
                   {"stride", spec_.stride},
                   {"object", config_.object.toJson()},
                   {"keypoint_names", names},
                   {"camera", config_.camera.toJsonObject()},
                   {"training", configJson_},
                   {"metrics", metrics},
                   {"training_views", views_},
                   {"visibility", {{"occluded_peak", config_.occludedPeak}}}};
  net_->exportTo(file);
  return file;
}

void ObserverTrainer::startOrResume() {
  if (!config_.resume) {
    writeFileAtomically((dir_ / "config.json").string(), configJson_.dump(2) + "\n");
    return;
  }
  if (!fs::exists(dir_ / "state.json")) throw InputError(config_.outDir + ": nothing to resume (no state.json)");
  const auto state = JsonDocument::load((dir_ / "state.json").string()).root().raw();
  firstEpoch_ = state.at("epochs_done").get<int>();
  augmentFrom_ = state.value("augment_from_epoch", augmentFrom_);
  result_.bestValidationLoss = state.at("best_validation_loss").get<double>();
  result_.bestValidationErrorPx = state.value("best_validation_error_px", 0.0);
  net_->importFrom(ModelFile::load((dir_ / "last.hsm").string()));
  loadOptimizer(*optimizer_, dir_ / "optimizer.pt");
  std::ifstream oldLog(dir_ / "log.jsonl");
  log_.assign(std::istreambuf_iterator<char>(oldLog), std::istreambuf_iterator<char>());
}

ObserverTrainResult ObserverTrainer::run(const ObserverEpochCallback& onEpoch) {
  startOrResume();
  for (int epoch = firstEpoch_; epoch < config_.epochs; ++epoch) {
    ObserverEpochLog entry;
    entry.epoch = epoch + 1;
    entry.epochs = config_.epochs;
    if (!train(entry, epoch)) {
      result_.stopped = true;
      break;
    }
    // Validation without augmentation, every validateEvery epochs and at the last.
    entry.validated = (epoch + 1) % std::max(1, config_.validateEvery) == 0 || epoch + 1 == config_.epochs;
    net_->eval();
    if (entry.validated) validate(epoch);
    entry.validationLoss = lastValidationLoss_;
    entry.validationErrorPx = lastValidationErrorPx_;
    entry.wallSeconds = wall_.seconds();
    if (augmentFrom_ < 0 && ((entry.validated && entry.validationErrorPx < config_.augmentAfterErrorPx) ||
                             epoch + 1 >= config_.augmentByShare * config_.epochs)) {
      augmentFrom_ = epoch + 1;
    }
    keepIfBest(entry);
    checkpoint(entry);
    result_.epochsDone = entry.epoch;
    if (onEpoch && !onEpoch(entry)) {
      result_.stopped = entry.epoch < config_.epochs;
      break;
    }
  }
  if (fs::exists(dir_ / "best.hsm")) result_.bestModelPath = (dir_ / "best.hsm").string();
  return result_;
}

double ObserverTrainer::augmentShare(int epoch) const {
  if (!config_.augment || augmentFrom_ < 0) return 0.0;
  return warmupEpochs_ <= 0 ? 1.0 : std::min(1.0, double(epoch - augmentFrom_ + 1) / warmupEpochs_);
}

double ObserverTrainer::learningRate(int epoch) const {
  if (!config_.cosineLearningRate) return config_.learningRate;
  return config_.learningRate * (0.05 + 0.95 * 0.5 * (1.0 + std::cos(M_PI * epoch / std::max(1, config_.epochs))));
}

// One pass over the training images in a shuffled order; a share of them augmented.
bool ObserverTrainer::train(ObserverEpochLog& entry, int epoch) {
  SeededRandom random(streamSeed(config_.seed, static_cast<std::uint64_t>(epoch), 61));
  std::vector<std::size_t> order(train_.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  for (std::size_t i = order.size(); i > 1; --i)
    std::swap(order[i - 1], order[static_cast<std::size_t>(random.uniform(0, 1) * i) % i]);
  entry.augmentShare = augmentShare(epoch);
  const double lr = learningRate(epoch);
  for (auto& group : optimizer_->param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
  net_->train();
  double lossSum = 0;
  int batches = 0;
  for (std::size_t first = 0; first < order.size(); first += config_.batchSize) {
    if (stopRequested()) return false;
    std::vector<ObserverSample> samples;
    for (std::size_t j = first; j < std::min(order.size(), first + config_.batchSize); ++j) {
      const bool augmented = random.uniform(0, 1) < entry.augmentShare;
      samples.push_back(augmented ? augmentSample(train_[order[j]], random, &photos_, config_.augmentTurnShare)
                                  : train_[order[j]]);
    }
    const ObserverBatch batch = makeObserverBatch(samples, config_.occludedPeak);
    const ObserverLossTerms terms = observerLoss(net_->forward(batch.images), batch, spec_, config_.gammaHeatmap,
                                                 config_.gammaKeypoint, config_.heatmapSigmaPx, toCamera_);
    optimizer_->zero_grad();
    terms.total.backward();
    optimizer_->step();
    lossSum += terms.total.item<double>();
    ++batches;
    if (config_.onPhase) config_.onPhase({epoch + 1, config_.epochs, "train", batches, batchesPerEpoch_, "batches"});
  }
  entry.loss = batches ? lossSum / batches : 0.0;
  return true;
}

void ObserverTrainer::validate(int epoch) {
  torch::NoGradGuard noGrad;
  double lossTotal = 0, errorTotal = 0, count = 0;
  int validationBatches = 0;
  for (std::size_t first = 0; first < validation_.size(); first += 16) {
    const std::size_t end = std::min(validation_.size(), first + 16);
    std::vector<ObserverSample> samples(validation_.begin() + first, validation_.begin() + end);
    const ObserverBatch batch = makeObserverBatch(samples, config_.occludedPeak);
    const ObserverLossTerms terms = observerLoss(net_->forward(batch.images), batch, spec_, config_.gammaHeatmap,
                                                 config_.gammaKeypoint, config_.heatmapSigmaPx, toCamera_);
    lossTotal += terms.total.item<double>();
    errorTotal += terms.errorPx;
    if (config_.onPhase) {
      config_.onPhase({epoch + 1, config_.epochs, "validate", static_cast<long>(end),
                       static_cast<long>(validation_.size()), "images"});
    }
    count += terms.count;
    ++validationBatches;
  }
  lastValidationLoss_ = lossTotal / std::max(1, validationBatches);
  lastValidationErrorPx_ = count > 0 ? errorTotal / count : 0.0;
}

// The smallest validation loss wins.
void ObserverTrainer::keepIfBest(ObserverEpochLog& entry) {
  if (!entry.validated || entry.validationLoss >= result_.bestValidationLoss) return;
  entry.best = true;
  result_.bestValidationLoss = entry.validationLoss;
  result_.bestValidationErrorPx = entry.validationErrorPx;
  const nlohmann::json metrics = {{"epoch", entry.epoch},
                                  {"validation_loss", entry.validationLoss},
                                  {"validation_error_px", entry.validationErrorPx},
                                  {"wall_seconds", entry.wallSeconds}};
  modelFile(metrics).save((dir_ / "best.hsm").string());
  writeFileAtomically((dir_ / "metrics.json").string(), metrics.dump(2) + "\n");
}

// Checkpoints at validations (a resume redoes at most validateEvery - 1 epochs).
void ObserverTrainer::checkpoint(const ObserverEpochLog& entry) {
  const nlohmann::json line = {{"epoch", entry.epoch},
                               {"loss", entry.loss},
                               {"validation_loss", entry.validationLoss},
                               {"validation_error_px", entry.validationErrorPx},
                               {"augmented", entry.augmentShare},
                               {"wall_s", entry.wallSeconds},
                               {"best", entry.best}};
  log_ += line.dump() + "\n";
  if (!entry.validated) return;
  writeFileAtomically((dir_ / "log.jsonl").string(), log_);
  modelFile({}).save((dir_ / "last.hsm").string());
  saveOptimizer(*optimizer_, dir_ / "optimizer.pt");
  const nlohmann::json state = {{"epochs_done", entry.epoch},
                                {"best_validation_loss", result_.bestValidationLoss},
                                {"best_validation_error_px", result_.bestValidationErrorPx},
                                {"augment_from_epoch", augmentFrom_}};
  writeFileAtomically((dir_ / "state.json").string(), state.dump(2));
}

}  // namespace

ObserverTrainResult trainObserver(const ObserverTrainConfig& config, const ObserverEpochCallback& onEpoch,
                                  const std::atomic<bool>* stop) {
  return ObserverTrainer(config, stop).run(onEpoch);
}

}  // namespace hyperservo
