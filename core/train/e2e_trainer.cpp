#include "train/e2e_trainer.h"
#include "util/build_info.h"

#include "control/controller.h"
#include "eval/episode_runner.h"
#include "nn/model_file.h"
#include "nn/neural_controller.h"
#include "nn/observer_network.h"
#include "nn/observer_spec.h"
#include "nn/tensor_threads.h"
#include "nn/torch_networks.h"
#include "observe/heatmap_decoding.h"
#include "observe/observer.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "robot/camera_source.h"
#include "robot/robot_factory.h"
#include "robot/servo_loop.h"
#include "robot/sim_robot.h"
#include "robot/workcell.h"
#include "scene/episode_sampler.h"
#include "train/motion_labels.h"
#include "train/observer_loss.h"
#include "train/optimizer_checkpoint.h"
#include "util/errors.h"
#include "util/hash.h"
#include "util/json_io.h"
#include "util/stage_clock.h"

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

namespace hyperservo {

namespace {

namespace fs = std::filesystem;

// Pixels (u1, v1, ...) of normalized image coordinates: normalizeKeypoints undone.
Eigen::VectorXd pixelsOf(const CameraModel& camera, const Eigen::VectorXd& normalized) {
  Eigen::VectorXd pixels(normalized.size());
  for (Eigen::Index i = 0; i < normalized.size(); ++i)
    pixels(i) = i % 2 == 0 ? normalized(i) * camera.fx + camera.cx : normalized(i) * camera.fy + camera.cy;
  return pixels;
}

// The two networks of the integrated model and what links them.
struct IntegratedModel {
  ObserverNet observer{nullptr};
  ControllerNet controller{nullptr};
  ModelFile observerFile, controllerFile;  // metadata kept for the exported models
  ObserverSpec spec;
  CameraModel camera;
  double toCamera = 2.0;
  ObjectModel servoed;  // the object of this run, which an ohpn controller reads with s*

  IntegratedModel(const std::string& controllerModel, const std::string& observerModel, const ObjectModel& object,
                  const CameraModel& cam)
      : camera(cam), servoed(object) {
    controllerFile = ModelFile::load(controllerModel);
    NeuralNetwork::fromModel(controllerFile, &object);  // same object and keypoint order, valid tensors
    controller = ControllerNet(NeuralNetwork::specFromMetadata(controllerFile.metadata, controllerModel));
    controller->importFrom(controllerFile);
    observerFile = ModelFile::load(observerModel);
    spec = observerSpecFromMetadata(observerFile.metadata, observerModel);
    if (spec.keypoints != static_cast<int>(object.size())) {
      throw InputError(observerModel + ": the observer finds " + std::to_string(spec.keypoints) +
                       " keypoints, the object has " + std::to_string(object.size()));
    }
    observer = ObserverNet(spec);
    observer->importFrom(observerFile);
    toCamera = static_cast<double>(camera.width) / spec.inputWidth;
  }

  // [B,3,H,W] images -> [B, 2n] normalized keypoints (x = (u - cx) / fx, ...),
  // through the refined heatmap peaks, differentiable in the heatmap values.
  torch::Tensor keypoints(const torch::Tensor& images) {
    const torch::Tensor peaks = heatmapPeakPositions(observer->forward(images), spec.stride);  // input pixels
    const torch::Tensor pixelU = toCameraPixel(peaks.select(2, 0), toCamera),
                        pixelV = toCameraPixel(peaks.select(2, 1), toCamera);
    return torch::stack({(pixelU - camera.cx) / camera.fx, (pixelV - camera.cy) / camera.fy}, 2).flatten(1);
  }

  // What the neural observer finds in one input-size image (its decoding and
  // rigid check), tracking from `previous` where given.
  Observation observe(const cv::Mat& inputImage, const ObjectModel& object,
                      const std::optional<Eigen::VectorXd>& previous);

  // What an ohpn controller reads besides the normalized desired keypoints
  // [B, 2n]: the rest of its condition, the object as each desired view shows it
  // (PnP, outside the gradient: s* itself stays differentiable). [B, 48 - 2n].
  torch::Tensor desiredGeometry(const torch::Tensor& desired) const {
    const ArchitectureSpec& net = controller->spec();
    const int64_t batch = desired.size(0), count = desired.size(1), width = net.conditionSize();
    const torch::Tensor seen = desired.detach().to(torch::kDouble).contiguous();
    const std::vector<Eigen::Vector3d> points = servoed.points();
    torch::Tensor geometry = torch::zeros({batch, width - count}, torch::kFloat32);
    for (int64_t b = 0; b < batch; ++b) {
      const Eigen::VectorXd pixels =
          pixelsOf(camera, Eigen::Map<const Eigen::VectorXd>(seen[b].data_ptr<double>(), count));
      const std::optional<Eigen::VectorXf> condition = objectConditionForView(net, camera, points, pixels);
      if (condition)
        std::memcpy(geometry[b].data_ptr<float>(), condition->data() + count, (width - count) * sizeof(float));
    }
    return geometry;
  }
  // V for normalized desired and current keypoints, [B, 2n] each (`geometry`:
  // desiredGeometry(desired), for ohpn, found by the caller when known), which
  // an ohpn controller reads padded to its slots.
  torch::Tensor controllerVelocity(const torch::Tensor& desired, const torch::Tensor& current,
                                   torch::Tensor geometry = {}) {
    const ArchitectureSpec& net = controller->spec();
    if (net.architecture != Architecture::ObjectHpn) return controller->forward(desired, current);
    if (!geometry.defined()) geometry = desiredGeometry(desired);
    const torch::Tensor padding = torch::zeros({current.size(0), net.inputSize() - current.size(1)}, torch::kFloat32);
    return controller->forward(torch::cat({desired, geometry}, 1), torch::cat({current, padding}, 1));
  }
  // V for (current, desired) image pairs: [B,3,H,W] each -> [B, 6].
  torch::Tensor velocity(const torch::Tensor& current, const torch::Tensor& desired) {
    const torch::Tensor both = keypoints(torch::cat({current, desired}, 0));
    const int64_t batch = current.size(0);
    return controllerVelocity(both.slice(0, batch, 2 * batch), both.slice(0, 0, batch));
  }
  // V for current images toward one desired image's keypoints ([1, 2n], from
  // keypoints()), so an episode finds its desired keypoints once, not per step.
  torch::Tensor velocityToward(const torch::Tensor& current, const torch::Tensor& desiredKeypoints) {
    const int64_t batch = current.size(0);
    // One PnP for the one desired view, not one per current image.
    torch::Tensor geometry;
    if (controller->spec().architecture == Architecture::ObjectHpn)
      geometry = desiredGeometry(desiredKeypoints).expand({batch, -1});
    return controllerVelocity(desiredKeypoints.expand({batch, -1}), keypoints(current), geometry);
  }

  // Each file carries stage 3's metrics as its own; what it started from
  // keeps its figures under "initial_metrics".
  void save(const std::string& controllerPath, const std::string& observerPath, const nlohmann::json& e2e) {
    auto stamp = [&](ModelFile& file) {
      if (file.metadata.contains("metrics")) file.metadata["initial_metrics"] = file.metadata["metrics"];
      nlohmann::json metrics = e2e;
      metrics.erase("command");
      metrics.erase("hyperservo");
      metrics["stage"] = "e2e";
      file.metadata["metrics"] = metrics;
      file.metadata["e2e_training"] = e2e;
    };
    ModelFile controllerOut = controllerFile;
    controller->exportTo(controllerOut);
    stamp(controllerOut);
    // An any-object controller fine-tuned here is this object's now.
    controllerOut.metadata["object"] = servoed.toJson();
    nlohmann::json names = nlohmann::json::array();
    for (const Keypoint& keypoint : servoed.keypoints) names.push_back(keypoint.name);
    controllerOut.metadata["keypoint_names"] = names;
    controllerOut.save(controllerPath);
    ModelFile observerOut = observerFile;
    observer->exportTo(observerOut);
    stamp(observerOut);
    observerOut.save(observerPath);
  }
  void load(const std::string& controllerPath, const std::string& observerPath) {
    controller->importFrom(ModelFile::load(controllerPath));
    observer->importFrom(ModelFile::load(observerPath));
  }
};

// An image as network input: resized, [1,3,H,W] in 0..1 (stored as uint8 HWC).
cv::Mat inputImage(const RgbImage& image, const ObserverSpec& spec) {
  cv::Mat small;
  cv::resize(toMat(image), small, cv::Size(spec.inputWidth, spec.inputHeight), 0, 0, cv::INTER_AREA);
  return small;
}
torch::Tensor toTensor(const std::vector<const cv::Mat*>& images) {
  const int64_t batch = static_cast<int64_t>(images.size()), rows = images[0]->rows, cols = images[0]->cols;
  torch::Tensor pixels = torch::empty({batch, rows, cols, 3}, torch::kUInt8);
  for (int64_t i = 0; i < batch; ++i)
    std::memcpy(pixels[i].data_ptr(), images[i]->data, static_cast<std::size_t>(rows * cols * 3));
  return pixels.permute({0, 3, 1, 2}).to(torch::kFloat32).div_(255.0);
}

torch::Tensor twistTensor(const Twist& twist) {
  return torch::tensor(
             {float(twist(0)), float(twist(1)), float(twist(2)), float(twist(3)), float(twist(4)), float(twist(5))})
      .view({1, 6});
}

struct E2ePair {
  std::size_t desired = 0;  // index into the desired images
  cv::Mat image;
  Twist label;
  bool validation = false;
};

Observation IntegratedModel::observe(const cv::Mat& inputImage, const ObjectModel& object,
                                     const std::optional<Eigen::VectorXd>& previous) {
  torch::NoGradGuard noGrad;
  return decodeHeatmaps(observer->forward(toTensor({&inputImage}))[0], spec.stride, toCamera, camera, object, previous);
}

// The DAgger policy: the teacher with probability beta per step, else the
// learner (the integrated model as the Eigen NC, on the observer's keypoints
// on the robot, on true keypoints in the rehearsal).
class RobotMixture : public Controller {
 public:
  RobotMixture(Controller& teacher, Controller& learner, double beta, SeededRandom& random)
      : teacher_(teacher), learner_(learner), beta_(beta), random_(random) {}
  std::string name() const override { return "dagger-mixture"; }
  void setDesired(const DesiredObservation&) override {}  // both were prepared by the trainer
  Twist velocity(const ServoState& state) override {
    return random_.uniform(0, 1) < beta_ ? teacher_.velocity(state) : learner_.velocity(state);
  }

 private:
  Controller& teacher_;
  Controller& learner_;
  double beta_;
  SeededRandom& random_;
};

// The observer of the collection loop: the neural observer, and where it
// finds nothing the keypoints projected at the robot's true camera pose (the
// labels come from the robot's poses anyway), so that the teacher can act and
// the states the learner cannot see yet are still collected.
class CollectionObserver : public Observer {
 public:
  CollectionObserver(std::unique_ptr<Observer> neural, std::unique_ptr<Observer> truth)
      : neural_(std::move(neural)), truth_(std::move(truth)) {}
  std::string name() const override { return "neural (truth where it finds nothing)"; }
  Observation observe(const ObserverInput& input) override {
    lastNeural_ = neural_->observe(input);
    if (!lastNeural_.found && input.oMc) return truth_->observe(input);
    return lastNeural_;
  }
  const Observation& lastNeural() const { return lastNeural_; }

 private:
  std::unique_ptr<Observer> neural_, truth_;
  Observation lastNeural_;
};

double gradientNorm(const std::vector<torch::Tensor>& parameters) {
  double sum = 0.0;
  for (const torch::Tensor& p : parameters)
    if (p.grad().defined()) sum += p.grad().pow(2).sum().item<double>();
  return std::sqrt(sum);
}

}  // namespace

E2eGradients e2eGradients(const std::string& controllerModel, const std::string& observerModel,
                          const ObjectModel& object, const CameraModel& camera, const RgbImage& current,
                          const RgbImage& desired, const Twist& target) {
  IntegratedModel model(controllerModel, observerModel, object, camera);
  model.observer->eval();
  const cv::Mat currentInput = inputImage(current, model.spec), Istar = inputImage(desired, model.spec);
  const torch::Tensor loss =
      torch::mse_loss(model.velocity(toTensor({&currentInput}), toTensor({&Istar})), twistTensor(target));
  loss.backward();
  E2eGradients gradients;
  gradients.loss = loss.item<double>();
  gradients.observerGradientNorm = gradientNorm(model.observer->parameters());
  gradients.controllerGradientNorm = gradientNorm(model.controller->controllerParameters());
  return gradients;
}

namespace {

// Stage 3 as named phases: start or resume, then per epoch collect (on the
// robot or the simulated camera, plus the stage-1 rehearsal), train, validate
// and checkpoint. The order of the random draws is the run's seed's.
class EndToEndTrainer {
 public:
  EndToEndTrainer(const E2eTrainConfig& config, const std::atomic<bool>* stop);
  E2eTrainResult run(const std::function<bool(const E2eEpochLog&)>& onEpoch);

 private:
  // One epoch's tallies of the labels from motion.
  struct MotionLabelTally {
    double labelErrorSum = 0.0, observerErrorSum = 0.0;
    long labelErrorCount = 0, observerErrorCount = 0;
  };
  // One collection episode: its desired view and its frames for labels from motion.
  struct CollectionEpisode {
    EpisodeSpec spec;
    Projection desired;
    std::size_t desiredIndex = 0;
    bool validation = false;
    bool labelFromMotion = false;
    Eigen::VectorXf sStar;
    std::unique_ptr<Controller> teacher;
    std::vector<MotionLabelFrame> motionFrames;
    std::vector<cv::Mat> motionImages;
    std::vector<Eigen::VectorXd> truePixels;
  };

  void startOrResume();
  void connectRobot();
  void collect(E2eEpochLog& entry, int epoch);
  CollectionEpisode beginEpisode();
  void recordStep(CollectionEpisode& episode, const Eigen::VectorXd& pixels, const cv::Mat& image, const Twist& label);
  static void addMotionFrame(CollectionEpisode& episode, const Pose& oMc, const Observation& seen, const cv::Mat& image,
                             const Eigen::VectorXd& truth);
  void labelEpisodeFromMotion(const CollectionEpisode& episode, E2eEpochLog& entry, MotionLabelTally& tally);
  bool collectOnRobot(CollectionEpisode& episode, double beta);  // true when it converged
  bool collectInSimulation(CollectionEpisode& episode, double beta);
  void rehearse(int epoch, double beta);
  void addControllerSample(const Eigen::VectorXf& sStar, const Eigen::VectorXd& pixels, const Twist& label);
  void splitPairs(E2eEpochLog& entry);
  bool train(E2eEpochLog& entry, int epoch);  // false when stopped within the epoch
  double validationLoss();
  void validateAndCheckpoint(E2eEpochLog& entry);
  void appendLog(const E2eEpochLog& entry);
  bool stopRequested() const { return stop_ && stop_->load(); }
  void reportPhase(int epoch, const char* phase, long done, long total, const char* unit) const {
    if (config_.onPhase) config_.onPhase({epoch + 1, config_.epochs, phase, done, total, unit});
  }

  const E2eTrainConfig& config_;
  const std::atomic<bool>* stop_;
  Stopwatch wall_;
  std::unique_ptr<IntegratedModel> model_;
  double occludedPeak_ = 1.0;  // where the observer learnt to put hidden keypoints' peaks
  std::string teacherName_, ncLoss_;
  double relativeFloor_ = 0.01;
  std::vector<ObserverSample> labelled_;  // D_NO trains on all labels
  fs::path dir_;
  std::string bestController_, bestObserver_, lastController_, lastObserver_;
  std::vector<torch::Tensor> controllerParameters_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  BackgroundPhotos photos_;
  E2eTrainResult result_;
  int firstEpoch_ = 0;
  long episodeCursor_ = 0;
  std::string log_;

  // The aggregates: D_NC as flat arrays, D_E2E as pairs, and D_NO's frames labelled from motion.
  std::vector<float> ncStar_, ncCurrent_, ncLabel_;
  std::vector<cv::Mat> desiredImages_;
  std::deque<E2ePair> pairs_;
  std::deque<ObserverSample> motionLabelled_;
  std::vector<std::size_t> trainPairs_, validationPairs_;
  long collected_ = 0;          // this epoch's steps
  int emptyRobotEpisodes_ = 0;  // robot episodes in a row that gave no step

  int inputs_ = 0;
  EpisodeSampler sampler_;
  ControllerContext teacherContext_;
  Renderer renderer_;
  SeededRandom random_;
  Workcell cell_ = Workcell::standard();
  std::shared_ptr<Robot> robot_;
  SimRobot* simulatedRobot_ = nullptr;  // robot_, when it is the simulated UR5
};

EndToEndTrainer::EndToEndTrainer(const E2eTrainConfig& config, const std::atomic<bool>* stop)
    : config_(config),
      stop_(stop),
      sampler_(config.object, config.camera, config.protocol, config.seed),
      teacherContext_{config.camera, config.object, config.teacherLambda, config.protocol.velocityLimit},
      renderer_(config.camera),
      random_(streamSeed(config.seed, 0, 97)) {
  setTensorThreads(config.threads);
  torch::manual_seed(config.seed);
  model_ =
      std::make_unique<IntegratedModel>(config.controllerModel, config.observerModel, config.object, config.camera);
  occludedPeak_ = learntOccludedPeak(model_->observerFile.metadata);
  // Unset choices follow the controller's stage 1 (its metadata).
  const nlohmann::json stage1 = model_->controllerFile.metadata.value("training", nlohmann::json::object());
  teacherName_ = !config.teacher.empty() ? config.teacher : stage1.value("teacher", "pbvs");
  ncLoss_ = !config.ncLoss.empty() ? config.ncLoss : stage1.value("loss", "mse");
  relativeFloor_ = stage1.value("relative_floor", 0.01);
  checkImitationLossName(ncLoss_, config.ncLoss.empty() ? config.controllerModel + ": training.loss" : "nc_loss");
  checkTeacherName(teacherName_, config.teacher.empty() ? config.controllerModel + ": training.teacher" : "teacher");
  std::vector<ObserverSample> validation;
  loadObserverSamples(config.annotationsFile, config.imagesDir, config.object, config.camera, model_->spec,
                      config.annotationCount, labelled_, validation);
  labelled_.insert(labelled_.end(), validation.begin(), validation.end());

  dir_ = fs::path(config.outDir);
  fs::create_directories(dir_);
  bestController_ = (dir_ / "best_controller.hsm").string();
  bestObserver_ = (dir_ / "best_observer.hsm").string();
  lastController_ = (dir_ / "last_controller.hsm").string();
  lastObserver_ = (dir_ / "last_observer.hsm").string();
  controllerParameters_ = model_->controller->controllerParameters();
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(model_->observer->parameters(), std::make_unique<torch::optim::AdamOptions>(config.learningRate));
  groups.emplace_back(controllerParameters_,
                      std::make_unique<torch::optim::AdamOptions>(config.controllerLearningRate));
  optimizer_ = std::make_unique<torch::optim::Adam>(std::move(groups), torch::optim::AdamOptions(config.learningRate));
  photos_ = BackgroundPhotos(config.backgroundPhotos);
  inputs_ = 2 * static_cast<int>(config.object.size());
}

void EndToEndTrainer::startOrResume() {
  result_.bestValidationE2e = std::numeric_limits<double>::infinity();
  if (config_.resume) {
    if (!fs::exists(dir_ / "state.json")) throw InputError(config_.outDir + ": nothing to resume (no state.json)");
    const auto state = JsonDocument::load((dir_ / "state.json").string()).root().raw();
    firstEpoch_ = state.at("epochs_done").get<int>();
    episodeCursor_ = state.at("episode_cursor").get<long>();
    result_.bestValidationE2e = state.at("best_validation_e2e").get<double>();
    model_->load(bestController_, bestObserver_);  // the best model goes on
    loadOptimizer(*optimizer_, dir_ / "optimizer.pt");
    std::ifstream oldLog(dir_ / "log.jsonl");
    log_.assign(std::istreambuf_iterator<char>(oldLog), std::istreambuf_iterator<char>());
    return;
  }
  const nlohmann::json configJson = {
      {"controller_model", config_.controllerModel},
      {"observer_model", config_.observerModel},
      {"annotations", config_.annotationsFile},
      {"images", config_.imagesDir},
      {"annotation_count", config_.annotationCount},
      {"object", config_.object.name},
      {"scene", sceneKindName(config_.scene)},
      {"epochs", config_.epochs},
      {"steps_per_epoch", config_.stepsPerEpoch},
      {"iterations_per_epoch", config_.iterationsPerEpoch},
      {"batches", {{"nc", config_.ncBatch}, {"no", config_.noBatch}, {"e2e", config_.e2eBatch}}},
      {"weights", {{"nc", config_.weightNc}, {"no", config_.weightNo}, {"e2e", config_.weightE2e}}},
      {"e2e_controller_share", config_.e2eControllerShare},
      {"learning_rate", config_.learningRate},
      {"controller_learning_rate", config_.controllerLearningRate},
      {"beta0", config_.beta0},
      {"beta_decay", config_.betaDecay},
      {"teacher", teacherName_},
      {"nc_rehearsal_steps", config_.ncRehearsalSteps},
      {"nc_loss", ncLoss_},
      {"background_photos", config_.backgroundPhotos.size()},
      {"motion_label_batch", config_.motionLabelBatch},
      {"seed", config_.seed},
      {"command", config_.command},
      {"hyperservo", buildInfoJson()}};
  writeFileAtomically((dir_ / "config.json").string(), configJson.dump(2) + "\n");
}

// Collection on a robot (the simulated UR5 or a UR) goes through the servo loop.
void EndToEndTrainer::connectRobot() {
  if (config_.robot == "sim") return;  // the protocol's free camera
  RobotRequest request;
  request.spec = config_.robot;
  request.cell = cell_;
  request.object = config_.object;
  request.scriptPort = config_.scriptPort;
  RobotConnection connection = makeRobot(request);
  robot_ = connection.robot;
  simulatedRobot_ = connection.simulated;
  robot_->connect();
}

E2eTrainResult EndToEndTrainer::run(const std::function<bool(const E2eEpochLog&)>& onEpoch) {
  startOrResume();
  connectRobot();
  for (int epoch = firstEpoch_; epoch < config_.epochs; ++epoch) {
    E2eEpochLog entry;
    entry.epoch = epoch + 1;
    entry.epochs = config_.epochs;
    entry.beta = config_.beta0 * std::pow(config_.betaDecay, epoch);
    collect(entry, epoch);
    if (stopRequested()) {
      result_.stopped = true;
      break;
    }
    const bool finished = train(entry, epoch);
    validateAndCheckpoint(entry);
    if (!finished) {
      result_.stopped = true;
      break;
    }
    if (onEpoch && !onEpoch(entry)) {
      result_.stopped = entry.epoch < config_.epochs;
      break;
    }
  }
  if (fs::exists(bestController_)) {
    result_.bestControllerPath = bestController_;
    result_.bestObserverPath = bestObserver_;
  }
  return result_;
}

// Collect: the mixture acts; PBVS labels every visited state from the true poses.
void EndToEndTrainer::collect(E2eEpochLog& entry, int epoch) {
  const Stopwatch collectTime;
  model_->observer->eval();
  int episodes = 0, successes = 0;
  MotionLabelTally tally;
  collected_ = 0;
  emptyRobotEpisodes_ = 0;
  while (collected_ < config_.stepsPerEpoch) {
    reportPhase(epoch, "collect", collected_, config_.stepsPerEpoch, "steps");
    if (stopRequested()) break;
    CollectionEpisode episode = beginEpisode();
    ++episodes;
    const bool converged = robot_ ? collectOnRobot(episode, entry.beta) : collectInSimulation(episode, entry.beta);
    if (converged) ++successes;
    if (episode.labelFromMotion) labelEpisodeFromMotion(episode, entry, tally);
  }
  while (static_cast<int>(pairs_.size()) > config_.maxPairs) pairs_.pop_front();
  if (config_.ncRehearsalSteps > 0 && !stopRequested()) rehearse(epoch, entry.beta);
  entry.collectSeconds = collectTime.seconds();
  entry.motionLabelledFrames = static_cast<long>(motionLabelled_.size());
  entry.motionLabelErrorPx = tally.labelErrorCount ? tally.labelErrorSum / tally.labelErrorCount : 0.0;
  entry.motionLabelObserverErrorPx = tally.observerErrorCount ? tally.observerErrorSum / tally.observerErrorCount : 0.0;
  entry.collectSuccessRate = episodes ? double(successes) / episodes : 0.0;
  splitPairs(entry);
  entry.ncSamples = static_cast<long>(ncLabel_.size() / 6);
}

EndToEndTrainer::CollectionEpisode EndToEndTrainer::beginEpisode() {
  CollectionEpisode episode;
  episode.spec = sampler_.episode(static_cast<int>(episodeCursor_++));
  renderer_.setScene(buildScene(
      config_.object,
      SceneStyle{config_.scene, streamSeed(config_.seed, episode.spec.index, 41), config_.backgroundImages}));
  episode.desired = projectPoints(config_.camera, episode.spec.oMd, config_.object.points());
  episode.teacher = makeController(teacherName_, teacherContext_);
  episode.teacher->setDesired({episode.desired.pixels, episode.desired.depths, episode.spec.oMd});
  desiredImages_.push_back(inputImage(renderer_.render(episode.spec.oMd), model_->spec));
  episode.desiredIndex = desiredImages_.size() - 1;
  const std::string key = std::to_string(episode.spec.index);
  episode.validation = fnv1a(key.data(), key.size()) % 5 == 0;
  episode.sStar = normalizeKeypoints(config_.camera, episode.desired.pixels);
  // The episode's frames for labels from motion: the desired view first.
  episode.labelFromMotion = config_.motionLabelBatch > 0 && !episode.validation;
  if (episode.labelFromMotion) {
    const cv::Mat& desiredImage = desiredImages_[episode.desiredIndex];
    addMotionFrame(episode, episode.spec.oMd, model_->observe(desiredImage, config_.object, std::nullopt), desiredImage,
                   episode.desired.pixels);
  }
  return episode;
}

void EndToEndTrainer::addControllerSample(const Eigen::VectorXf& sStar, const Eigen::VectorXd& pixels,
                                          const Twist& label) {
  const Eigen::VectorXf current = normalizeKeypoints(config_.camera, pixels);
  ncStar_.insert(ncStar_.end(), sStar.data(), sStar.data() + inputs_);
  ncCurrent_.insert(ncCurrent_.end(), current.data(), current.data() + inputs_);
  for (int i = 0; i < 6; ++i) ncLabel_.push_back(static_cast<float>(label(i)));
}

void EndToEndTrainer::recordStep(CollectionEpisode& episode, const Eigen::VectorXd& pixels, const cv::Mat& image,
                                 const Twist& label) {
  addControllerSample(episode.sStar, pixels, label);
  E2ePair pair;
  pair.desired = episode.desiredIndex;
  pair.image = image;
  pair.label = label;
  pair.validation = episode.validation;
  pairs_.push_back(std::move(pair));
  ++collected_;
}

void EndToEndTrainer::addMotionFrame(CollectionEpisode& episode, const Pose& oMc, const Observation& seen,
                                     const cv::Mat& image, const Eigen::VectorXd& truth) {
  episode.motionFrames.push_back({oMc, seen.found ? std::optional<Eigen::VectorXd>(seen.pixels) : std::nullopt});
  episode.motionImages.push_back(image);
  episode.truePixels.push_back(truth);
}

// Labels from motion for one episode's frames (truth: the keypoints at the
// true poses, only to report how good the labels are).
void EndToEndTrainer::labelEpisodeFromMotion(const CollectionEpisode& episode, E2eEpochLog& entry,
                                             MotionLabelTally& tally) {
  ++entry.motionLabelTries;
  const StageTimer timer("e2e_motion_labels");
  const std::vector<MotionLabelFrame>& frames = episode.motionFrames;
  const MotionLabels labels = labelFromMotion(config_.camera, config_.object, frames);
  if (!labels.found) return;
  ++entry.motionLabelledEpisodes;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Eigen::VectorXd& label = labels.pixels[i];
    const Eigen::VectorXd& truth = episode.truePixels[i];
    const bool truthKnown = truth.size() == label.size() && truth.allFinite();
    for (Eigen::Index k = 0; truthKnown && 2 * k + 1 < label.size(); ++k) {
      if (std::isfinite(label(2 * k))) {
        tally.labelErrorSum += (label.segment<2>(2 * k) - truth.segment<2>(2 * k)).norm();
        ++tally.labelErrorCount;
      }
      if (frames[i].observed) {
        tally.observerErrorSum += (frames[i].observed->segment<2>(2 * k) - truth.segment<2>(2 * k)).norm();
        ++tally.observerErrorCount;
      }
    }
    if (!label.array().isFinite().any()) continue;
    motionLabelled_.push_back(labelledSample(episode.motionImages[i], label, config_.camera, config_.object));
  }
  while (static_cast<int>(motionLabelled_.size()) > config_.maxPairs) motionLabelled_.pop_front();
}

// Through the robot's own servo loop at its rate: the simulated UR5 or a UR
// (the emulator), the camera rendered at the robot's pose.
bool EndToEndTrainer::collectOnRobot(CollectionEpisode& episode, double beta) {
  if (SimRobot* sim = simulatedRobot_) {
    sim->arm().unlockProtectiveStop();
    sim->arm().moveFlangeTo(cell_.flangeFor(episode.spec.oMc0));
  }
  robot_->resume();
  model_->save(lastController_, lastObserver_, nlohmann::json::object());
  CollectionObserver observer(makeObserver("neural", config_.object, config_.camera, lastObserver_),
                              makeObserver("gt", config_.object, config_.camera));
  NeuralController learner(NeuralNetwork::fromModel(ModelFile::load(lastController_), &config_.object), config_.camera,
                           config_.object.points());
  // The learner acts toward the keypoints the observer finds in the desired image.
  Eigen::VectorXd sStarSeen(inputs_);
  {
    torch::NoGradGuard noGrad;
    const torch::Tensor found = model_->keypoints(toTensor({&desiredImages_[episode.desiredIndex]}));
    const torch::Tensor normalized = found[0].to(torch::kDouble).contiguous();
    sStarSeen = pixelsOf(config_.camera, Eigen::Map<const Eigen::VectorXd>(normalized.data_ptr<double>(), inputs_));
  }
  DesiredObservation learnerDesired{sStarSeen, episode.desired.depths, episode.spec.oMd};
  learner.setDesired(learnerDesired);
  RobotMixture policy(*episode.teacher, learner, beta, random_);
  auto source = makeCameraSource(
      "sim", config_.camera,
      SimulatedCameraSetup{
          robot_.get(), config_.object, cell_,
          SceneStyle{config_.scene, streamSeed(config_.seed, episode.spec.index, 41), config_.backgroundImages}});
  ServoLoop loop(*robot_, *source, observer, policy, config_.object, config_.camera);
  cv::Mat lastFrame;
  loop.setFrameCallback([&](const RgbImage& frame) { lastFrame = inputImage(frame, model_->spec); });
  ServoLoopOptions options;
  options.maxSteps = config_.maxEpisodeSteps;
  options.keypointTolerancePx = config_.protocol.keypointTolerancePx;
  const ServoLoopResult result = loop.run(
      learnerDesired, options,
      [&](const StepRecord& step) {
        const Twist label =
            clipTwist(episode.teacher->velocity({step.s, step.Z, step.oMc}), config_.protocol.velocityLimit);
        const cv::Mat frame = lastFrame.clone();
        recordStep(episode, step.s, frame, label);
        // The robot's pose of its camera (its kinematics; here in the object's frame).
        if (episode.labelFromMotion) addMotionFrame(episode, step.oMc, observer.lastNeural(), frame, step.s);
        return collected_ < config_.stepsPerEpoch && !stopRequested();
      },
      stop_);
  if (result.endReason == "robot" && !simulatedRobot_) {
    throw RobotError("stage 3 collection: " + result.message);
  }
  emptyRobotEpisodes_ = result.trajectory.empty() ? emptyRobotEpisodes_ + 1 : 0;
  if (emptyRobotEpisodes_ >= 20) {
    throw RobotError("stage 3 collection: 20 episodes in a row gave no step (last: " + result.endReason + ": " +
                     result.message + ")");
  }
  return result.converged;
}

// The protocol's free camera, rendered at each pose; the learner acts on the
// integrated model's velocity from the image.
bool EndToEndTrainer::collectInSimulation(CollectionEpisode& episode, double beta) {
  Pose oMc = episode.spec.oMc0;
  std::optional<Eigen::VectorXd> lastSeen;
  std::optional<torch::Tensor> desiredKeypoints;  // found the first time the learner acts
  for (int step = 0; step < config_.maxEpisodeSteps && collected_ < config_.stepsPerEpoch; ++step) {
    const Projection now = projectPoints(config_.camera, oMc, config_.object.points());
    if (!now.allInImage || !config_.protocol.insideWorkspace(oMc.translation())) break;
    if (EpisodeRunner::keypointError(now.pixels, episode.desired.pixels) <= config_.protocol.keypointTolerancePx) {
      return true;
    }
    const Twist label =
        clipTwist(episode.teacher->velocity({now.pixels, now.depths, oMc}), config_.protocol.velocityLimit);
    const cv::Mat image = inputImage(renderer_.render(oMc), model_->spec);
    const StageTimer stepTimer("e2e_collect_step_after_render");
    Twist act = label;
    if (random_.uniform(0, 1) >= beta) {
      torch::NoGradGuard noGrad;
      if (!desiredKeypoints) desiredKeypoints = model_->keypoints(toTensor({&desiredImages_[episode.desiredIndex]}));
      const StageTimer timer("e2e_learner_pass");
      const torch::Tensor velocity = model_->velocityToward(toTensor({&image}), *desiredKeypoints);
      for (int i = 0; i < 6; ++i) act(i) = velocity[0][i].item<double>();
      act = clipTwist(act, config_.protocol.velocityLimit);
    }
    recordStep(episode, now.pixels, image, label);
    if (episode.labelFromMotion) {
      const StageTimer timer("e2e_observe_for_motion_labels");
      const Observation seen = model_->observe(image, config_.object, lastSeen);
      if (seen.found) lastSeen = seen.pixels;
      addMotionFrame(episode, oMc, seen, image, now.pixels);
    }
    oMc = oMc * se3Exp(act, config_.protocol.stepSeconds);
  }
  return false;
}

// Rehearsal for D_NC (see the config): stage 1's DAgger step, on true keypoints.
void EndToEndTrainer::rehearse(int epoch, double beta) {
  const StageTimer timer("e2e_rehearsal");
  ModelFile current = model_->controllerFile;
  model_->controller->exportTo(current);
  NeuralController learner(NeuralNetwork::fromModel(current, &config_.object), config_.camera, config_.object.points());
  std::unique_ptr<Controller> teacher = makeController(teacherName_, teacherContext_);
  ProtocolConfig rehearsalProtocol = config_.protocol;
  rehearsalProtocol.keypointTolerancePx = 1.0;  // as stage 1: near-goal states too
  const EpisodeRunner runner(config_.object, config_.camera, rehearsalProtocol);
  EpisodeSampler rehearsalSampler(config_.object, config_.camera, config_.protocol,
                                  streamSeed(config_.seed, epoch, 53));
  long rehearsed = 0;
  for (int index = 0; rehearsed < config_.ncRehearsalSteps; ++index) {
    const EpisodeSpec episode = rehearsalSampler.episode(index);
    const Projection desired = projectPoints(config_.camera, episode.oMd, config_.object.points());
    const DesiredObservation observed{desired.pixels, desired.depths, episode.oMd};
    teacher->setDesired(observed);
    learner.setDesired(observed);
    RobotMixture policy(*teacher, learner, beta, random_);
    EpisodeOptions options;
    options.recordTrajectory = true;
    const EpisodeResult rollout = runner.run(episode, policy, options);
    const Eigen::VectorXf sStar = normalizeKeypoints(config_.camera, desired.pixels);
    for (const StepRecord& step : rollout.trajectory) {
      if (!step.s.allFinite()) continue;
      const Twist label = clipTwist(teacher->velocity({step.s, step.Z, step.oMc}), config_.protocol.velocityLimit);
      addControllerSample(sStar, step.s, label);
      if (++rehearsed >= config_.ncRehearsalSteps) break;
    }
  }
}

// 20 % of the episodes validate; with too few episodes for a split, the last pair does.
void EndToEndTrainer::splitPairs(E2eEpochLog& entry) {
  trainPairs_.clear();
  validationPairs_.clear();
  for (std::size_t i = 0; i < pairs_.size(); ++i) (pairs_[i].validation ? validationPairs_ : trainPairs_).push_back(i);
  if (trainPairs_.empty() || validationPairs_.empty()) {
    trainPairs_.clear();
    validationPairs_.clear();
    for (std::size_t i = 0; i + 1 < pairs_.size(); ++i) trainPairs_.push_back(i);
    if (!pairs_.empty()) validationPairs_.push_back(pairs_.size() - 1);
    if (trainPairs_.empty() && !pairs_.empty()) trainPairs_.push_back(0);
  }
  entry.pairs = static_cast<long>(pairs_.size());
  entry.validationPairs = static_cast<long>(validationPairs_.size());
}

// Train: L = L_NC + L_NO + L_E2E on batches of 512, 2 and 1. Batch norm keeps
// its running statistics (batches of 1 and 2 would not estimate them).
bool EndToEndTrainer::train(E2eEpochLog& entry, int epoch) {
  const Stopwatch trainTime;
  IntegratedModel& model = *model_;
  model.observer->eval();
  const long ncCount = entry.ncSamples;
  const torch::Tensor starAll = torch::from_blob(ncStar_.data(), {ncCount, inputs_}, torch::kFloat32);
  const torch::Tensor currentAll = torch::from_blob(ncCurrent_.data(), {ncCount, inputs_}, torch::kFloat32);
  const torch::Tensor labelAll = torch::from_blob(ncLabel_.data(), {ncCount, 6}, torch::kFloat32);
  auto pick = [this](std::size_t size) { return static_cast<std::size_t>(random_.uniform(0, 1) * size) % size; };
  double sumNc = 0, sumNo = 0, sumE2e = 0;
  int iterations = 0;
  for (; iterations < config_.iterationsPerEpoch; ++iterations) {
    reportPhase(epoch, "train", iterations, config_.iterationsPerEpoch, "iterations");
    if (stopRequested()) break;
    const StageTimer timer("e2e_train_iteration");
    const torch::Tensor index = torch::randint(ncCount, {config_.ncBatch}, torch::kLong);
    const torch::Tensor ncTarget = labelAll.index_select(0, index);
    const torch::Tensor ncPrediction =
        model.controllerVelocity(starAll.index_select(0, index), currentAll.index_select(0, index));
    const torch::Tensor lossNc = controllerImitationLoss(ncPrediction, ncTarget, ncLoss_, relativeFloor_);
    std::vector<ObserverSample> noSamples;
    for (int i = 0; i < config_.noBatch; ++i) {
      noSamples.push_back(augmentSample(labelled_[pick(labelled_.size())], random_, &photos_));
    }
    for (int i = 0; i < config_.motionLabelBatch && !motionLabelled_.empty(); ++i) {
      noSamples.push_back(motionLabelled_[pick(motionLabelled_.size())]);
    }
    const ObserverBatch noBatch = makeObserverBatch(noSamples, occludedPeak_);
    const torch::Tensor lossNo = observerLoss(model.observer->forward(noBatch.images), noBatch, model.spec, 10.0, 1e-5,
                                              kHeatmapSigmaPx, model.toCamera)
                                     .total;
    std::vector<const cv::Mat*> current, desiredBatch;
    std::vector<torch::Tensor> labels;
    for (int i = 0; i < config_.e2eBatch; ++i) {
      const E2ePair& pair = pairs_[trainPairs_[pick(trainPairs_.size())]];
      current.push_back(&pair.image);
      desiredBatch.push_back(&desiredImages_[pair.desired]);
      labels.push_back(twistTensor(pair.label));
    }
    const torch::Tensor lossE2e =
        torch::mse_loss(model.velocity(toTensor(current), toTensor(desiredBatch)), torch::cat(labels, 0));
    optimizer_->zero_grad();
    // L_E2E first, so that the controller's share of its gradient can be
    // scaled before L_NC and L_NO add theirs.
    (config_.weightE2e * lossE2e).backward();
    if (config_.e2eControllerShare != 1.0) {
      for (torch::Tensor& p : controllerParameters_)
        if (p.grad().defined()) p.grad().mul_(config_.e2eControllerShare);
    }
    (config_.weightNc * lossNc + config_.weightNo * lossNo).backward();
    optimizer_->step();
    sumNc += lossNc.item<double>();
    sumNo += lossNo.item<double>();
    sumE2e += lossE2e.item<double>();
  }
  entry.lossNc = iterations ? sumNc / iterations : 0.0;
  entry.lossNo = iterations ? sumNo / iterations : 0.0;
  entry.lossE2e = iterations ? sumE2e / iterations : 0.0;
  entry.trainSeconds = trainTime.seconds();
  return iterations == config_.iterationsPerEpoch;
}

// The mean E2E loss on the held-out episodes' pairs.
double EndToEndTrainer::validationLoss() {
  const StageTimer timer("e2e_validation");
  torch::NoGradGuard noGrad;
  std::map<std::size_t, torch::Tensor> desiredKeypoints;  // each desired image's keypoints, found once
  double sum = 0;
  for (std::size_t i : validationPairs_) {
    const E2ePair& pair = pairs_[i];
    auto desired = desiredKeypoints.find(pair.desired);
    if (desired == desiredKeypoints.end()) {
      desired =
          desiredKeypoints.emplace(pair.desired, model_->keypoints(toTensor({&desiredImages_[pair.desired]}))).first;
    }
    sum += torch::mse_loss(model_->velocityToward(toTensor({&pair.image}), desired->second), twistTensor(pair.label))
               .item<double>();
  }
  return validationPairs_.empty() ? 0.0 : sum / validationPairs_.size();
}

// The validation set grows with every epoch (and holds harder states once the
// learner acts), so the best model so far is scored again on this epoch's set
// before the two are compared. The paper's rule: the model with the smallest
// E2E validation loss starts the next epoch.
void EndToEndTrainer::validateAndCheckpoint(E2eEpochLog& entry) {
  entry.validationE2e = validationLoss();
  entry.wallSeconds = wall_.seconds();
  const nlohmann::json e2eMetadata = {{"command", config_.command},
                                      {"hyperservo", buildInfoJson()},
                                      {"epoch", entry.epoch},
                                      {"validation_e2e", entry.validationE2e},
                                      {"validation_pairs", entry.validationPairs},
                                      {"collect_success_rate", entry.collectSuccessRate},
                                      {"wall_seconds", entry.wallSeconds},
                                      {"scene", sceneKindName(config_.scene)}};
  model_->save(lastController_, lastObserver_, e2eMetadata);
  double bestOnThisSet = std::numeric_limits<double>::infinity();
  if (fs::exists(bestController_)) {
    model_->load(bestController_, bestObserver_);
    bestOnThisSet = validationLoss();
    model_->load(lastController_, lastObserver_);
  }
  entry.bestValidationE2e = std::min(bestOnThisSet, entry.validationE2e);
  if (entry.validationE2e < bestOnThisSet) {
    entry.best = true;
    result_.bestValidationE2e = entry.validationE2e;
    model_->save(bestController_, bestObserver_, e2eMetadata);
    const nlohmann::json metrics = {
        {"epoch", entry.epoch}, {"validation_e2e", entry.validationE2e}, {"wall_seconds", entry.wallSeconds}};
    writeFileAtomically((dir_ / "metrics.json").string(), metrics.dump(2) + "\n");
  } else {
    result_.bestValidationE2e = bestOnThisSet;
  }
  appendLog(entry);
  saveOptimizer(*optimizer_, dir_ / "optimizer.pt");
  const nlohmann::json state = {{"epochs_done", entry.epoch},
                                {"episode_cursor", episodeCursor_},
                                {"best_validation_e2e", result_.bestValidationE2e}};
  writeFileAtomically((dir_ / "state.json").string(), state.dump(2));
  result_.epochsDone = entry.epoch;
  if (!entry.best) model_->load(bestController_, bestObserver_);
}

void EndToEndTrainer::appendLog(const E2eEpochLog& entry) {
  const nlohmann::json line = {{"epoch", entry.epoch},
                               {"loss_nc", entry.lossNc},
                               {"loss_no", entry.lossNo},
                               {"loss_e2e", entry.lossE2e},
                               {"validation_e2e", entry.validationE2e},
                               {"best_on_this_set", entry.bestValidationE2e},
                               {"collect_success_rate", entry.collectSuccessRate},
                               {"motion_labels",
                                {{"episodes", entry.motionLabelledEpisodes},
                                 {"tried", entry.motionLabelTries},
                                 {"frames", entry.motionLabelledFrames},
                                 {"error_px", entry.motionLabelErrorPx},
                                 {"observer_error_px", entry.motionLabelObserverErrorPx}}},
                               {"beta", entry.beta},
                               {"pairs", entry.pairs},
                               {"validation_pairs", entry.validationPairs},
                               {"collect_s", entry.collectSeconds},
                               {"train_s", entry.trainSeconds},
                               {"wall_s", entry.wallSeconds},
                               {"best", entry.best}};
  log_ += line.dump() + "\n";
  writeFileAtomically((dir_ / "log.jsonl").string(), log_);
}

}  // namespace

E2eTrainResult trainEndToEnd(const E2eTrainConfig& config, const std::function<bool(const E2eEpochLog&)>& onEpoch,
                             const std::atomic<bool>* stop) {
  return EndToEndTrainer(config, stop).run(onEpoch);
}

}  // namespace hyperservo
