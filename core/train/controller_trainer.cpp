#include "train/controller_trainer.h"
#include "util/build_info.h"

#include "control/controller.h"
#include "eval/evaluation.h"
#include "eval/procedural_evaluation.h"
#include "nn/neural_controller.h"
#include "nn/tensor_threads.h"
#include "nn/torch_networks.h"
#include "observe/unsupervised_observer.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "train/optimizer_checkpoint.h"
#include "util/errors.h"
#include "util/json_io.h"
#include "util/seeded_random.h"
#include "util/stage_clock.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <thread>

namespace hyperservo {

namespace {

namespace fs = std::filesystem;

// D_NC: (s*, s, V_teacher) triples in normalized coordinates, aggregated over
// epochs. An s* row is what fixes the controller (ohpn: s* and the object's
// keypoints, `conditionSize` wide); an s row is the network's input.
struct Dataset {
  int conditionSize = 0, inputSize = 0;
  std::vector<float> sStar, s, v;

  long size() const { return inputSize ? static_cast<long>(s.size() / inputSize) : 0; }
  void add(const Eigen::VectorXf& desired, const Eigen::VectorXf& current, const Twist& label) {
    sStar.insert(sStar.end(), desired.data(), desired.data() + conditionSize);
    s.insert(s.end(), current.data(), current.data() + inputSize);
    for (int i = 0; i < 6; ++i) v.push_back(static_cast<float>(label(i)));
  }
  void keepNewest(long maxSize) {
    const long excess = size() - maxSize;
    if (excess <= 0) return;
    sStar.erase(sStar.begin(), sStar.begin() + excess * conditionSize);
    s.erase(s.begin(), s.begin() + excess * inputSize);
    v.erase(v.begin(), v.begin() + excess * 6);
  }
  void save(const std::string& path) const {
    std::string bytes;
    const std::int64_t header[2] = {inputSize, size()};
    bytes.append(reinterpret_cast<const char*>(header), sizeof header);
    for (const auto* part : {&sStar, &s, &v})
      bytes.append(reinterpret_cast<const char*>(part->data()), part->size() * sizeof(float));
    writeFileAtomically(path, bytes);
  }
  // The header holds the input width and the row count; the condition width is the run's.
  void load(const std::string& path, int expectedConditionSize, int expectedInputSize) {
    std::ifstream in(path, std::ios::binary);
    std::int64_t header[2] = {0, 0};
    if (!in.read(reinterpret_cast<char*>(header), sizeof header) || header[0] != expectedInputSize || header[1] < 0) {
      throw InputError(path + ": not a dataset of this run");
    }
    conditionSize = expectedConditionSize;
    inputSize = expectedInputSize;
    sStar.resize(header[1] * conditionSize);
    s.resize(header[1] * inputSize);
    v.resize(header[1] * 6);
    for (auto* part : {&sStar, &s, &v}) {
      if (!in.read(reinterpret_cast<char*>(part->data()), part->size() * sizeof(float))) {
        throw InputError(path + ": dataset is truncated");
      }
    }
  }
};

// The DAgger policy: the teacher with probability beta at each step, else the learner.
class MixtureController : public Controller {
 public:
  MixtureController(Controller& learner, Controller& teacher, double beta, std::uint64_t seed)
      : learner_(learner), teacher_(teacher), beta_(beta), random_(seed) {}
  std::string name() const override { return "dagger-mixture"; }
  void setDesired(const DesiredObservation& desired) override {
    learner_.setDesired(desired);
    teacher_.setDesired(desired);
  }
  Twist velocity(const ServoState& state) override {
    if (beta_ >= 1.0 || random_.uniform(0.0, 1.0) < beta_) return teacher_.velocity(state);
    return learner_.velocity(state);
  }

 private:
  Controller& learner_;
  Controller& teacher_;
  double beta_;
  SeededRandom random_;
};

nlohmann::json configJson(const ControllerTrainConfig& config) {
  nlohmann::json document = {{"architecture", architectureName(config.architecture)},
                             {"object", config.object.name},
                             {"keypoints", config.object.size()},
                             {"teacher", config.teacher},
                             {"teacher_lambda", config.teacherLambda},
                             {"epochs", config.epochs},
                             {"steps_per_epoch", config.stepsPerEpoch},
                             {"batches_per_epoch", config.batchesPerEpoch},
                             {"batch_size", config.batchSize},
                             {"learning_rate", config.learningRate},
                             {"final_learning_rate_ratio", config.finalLearningRateRatio},
                             {"collect_tolerance_px", config.collectTolerancePx},
                             {"keypoint_noise_px", config.keypointNoisePx},
                             {"loss", config.loss},
                             {"relative_floor", config.relativeFloor},
                             {"beta0", config.beta0},
                             {"beta_decay", config.betaDecay},
                             {"max_dataset_size", config.maxDatasetSize},
                             {"failure_steps_per_epoch", config.failureStepsPerEpoch},
                             {"failure_episodes_max", config.failureEpisodesMax},
                             {"autoencoder_batches", config.autoEncoderBatches},
                             {"eval_every", config.evalEvery},
                             {"eval_trials", config.evalTrials},
                             {"seed", config.seed},
                             {"validation_seed", config.validationSeed},
                             {"init_model", config.initModel},
                             {"held_desired_poses", config.heldDesiredPoses.size()},
                             {"command", config.command},
                             {"hyperservo", buildInfoJson()},
                             {"camera", config.camera.toJsonObject()},
                             {"protocol", config.protocol.toJsonObject()}};
  if (!config.keypointObserverModel.empty()) {
    document["keypoint_observer"] = {{"model", config.keypointObserverModel},
                                     {"scene", sceneKindName(config.keypointObserverScene)}};
  }
  if (config.proceduralObjects) {
    document["procedural_objects"] = {{"options", proceduralOptionsJson(config.proceduralOptions)},
                                      {"train_object_seed", config.trainObjectSeed},
                                      {"validation_object_seed", config.validationObjectSeed}};
  }
  return document;
}

// What a model trained on procedural objects records as its object: no names, the rules of the family.
nlohmann::json objectMetadata(const ControllerTrainConfig& config) {
  if (!config.proceduralObjects) return config.object.toJson();
  return {{"name", config.object.name}, {"procedural", proceduralOptionsJson(config.proceduralOptions)}};
}

ModelFile toModelFile(const ControllerNet& net, const ControllerTrainConfig& config, const nlohmann::json& metrics) {
  ModelFile file;
  const ArchitectureSpec& spec = net->spec();
  const ParameterCounts counts = countParameters(spec);
  nlohmann::json names = nlohmann::json::array();
  const bool learntKeypoints = !config.keypointObserverModel.empty();
  if (learntKeypoints) {
    for (int k = 0; k < spec.keypoints; ++k) names.push_back("kp" + std::to_string(k));
  } else {
    for (const Keypoint& k : config.object.keypoints) names.push_back(k.name);
  }
  file.metadata = {
      {"format", "hyperservo-controller"},
      {"architecture", architectureName(spec.architecture)},
      {"keypoints", spec.keypoints},
      {"hidden", spec.hidden},
      {"dense_growth", spec.denseGrowth},
      {"dense_layers", spec.denseLayers},
      {"latent", spec.latent},
      {"ae_hidden", spec.aeHidden},
      {"ibvs_interaction", ibvsInteractionName(spec.ibvsInteraction)},
      {"object", objectMetadata(config)},
      {"keypoint_names", names},
      {"camera", config.camera.toJsonObject()},
      {"normalization",
       "inputs are normalized image coordinates x = (u - cx) / fx, y = (v - cy) / fy of "
       "each keypoint; HPN and FCN read e = s* - s, DenseNet concat(s*, s), AE "
       "concat(encoder(s*), s* - s); OHPN pads s and s* to 8 slots, reads e = s* - s, and its hyper "
       "network reads per slot x*, y*, the keypoint in the desired camera's frame (PnP) in dm and a mask flag; "
       "its IBVS step uses the interaction matrix that ibvs_interaction names"},
      {"output", "0.15 * tanh: camera twist [vx, vy, vz, wx, wy, wz] in m/s and rad/s, current camera frame"},
      {"parameters", {{"trainable", counts.trainable}, {"in_loop", counts.inLoop}, {"frozen", counts.frozen}}},
      {"training", configJson(config)},
      {"metrics", metrics}};
  if (learntKeypoints) {
    file.metadata["keypoint_observer"] = {
        {"format", "unsupervised"}, {"model", config.keypointObserverModel}, {"keypoints", spec.keypoints}};
  }
  net->exportTo(file);
  return file;
}

// The current weights as the Eigen network that the servo loop runs.
NeuralNetwork eigenNetwork(const ControllerNet& net, const ControllerTrainConfig& config) {
  ModelFile file = toModelFile(net, config, nlohmann::json::object());
  file.sourceFile = "(training weights)";
  const bool objectKeypoints = !config.proceduralObjects && config.keypointObserverModel.empty();
  return NeuralNetwork::fromModel(file, objectKeypoints ? &config.object : nullptr);
}

// The learner servoing `object` (which ohpn reads).
std::unique_ptr<Controller> learnerFor(const NeuralNetwork& network, const ControllerTrainConfig& config,
                                       const ObjectModel& object) {
  return std::make_unique<NeuralController>(network, config.camera, object.points());
}

// One training episode: its object (the run's, or a procedural one) and poses.
struct TrainingEpisode {
  ObjectModel object;
  EpisodeSpec spec;
};

// AE-NC: the auto-encoder learns to reconstruct desired keypoints, then stays frozen.
void pretrainAutoEncoder(ControllerNet& net, const ControllerTrainConfig& config) {
  EpisodeSampler sampler(config.object, config.camera, config.protocol, config.seed ^ 0xae);
  std::vector<float> samples;
  const int count = 20000;
  SeededRandom random(config.seed ^ 0xae);
  for (int i = 0; i < count; ++i) {
    const Pose oMd =
        sampler.samplePose(random, config.protocol.desiredXY, config.protocol.desiredZ, config.protocol.desiredZSpread);
    const Eigen::VectorXf normalized =
        normalizeKeypoints(config.camera, projectPoints(config.camera, oMd, config.object.points()).pixels);
    samples.insert(samples.end(), normalized.data(), normalized.data() + normalized.size());
  }
  const torch::Tensor data =
      torch::from_blob(samples.data(), {count, config.spec.inputSize()}, torch::kFloat32).clone();
  torch::optim::Adam optimizer(net->autoEncoderParameters(), torch::optim::AdamOptions(1e-3));
  for (int b = 0; b < config.autoEncoderBatches; ++b) {
    const torch::Tensor batch = data.index_select(0, torch::randint(count, {config.batchSize}, torch::kLong));
    const torch::Tensor loss = torch::mse_loss(net->reconstruct(batch), batch);
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
  }
}

// Stage 1 as named phases: start or resume, then per epoch collect (DAgger
// roll-outs and failure mining), train, validate and checkpoint.
class ControllerTrainer {
 public:
  ControllerTrainer(ControllerTrainConfig config, const std::atomic<bool>* stop);
  ControllerTrainResult run(const EpochCallback& onEpoch);

 private:
  void startOrResume();
  void collect(EpochLog& entry, int epoch);
  TrainingEpisode drawEpisode();
  long aggregate(Controller& labeler, const TrainingEpisode& drawn, const EpisodeResult& episode, long limit);
  int train(EpochLog& entry, int epoch, double learningRate);  // the batches it ran
  double learningRate(int epoch) const;
  void validate(EpochLog& entry, int epoch);
  EvalSummary validateOnObject(const NeuralNetwork& network, const ProgressCallback& report) const;
  void appendLog(const EpochLog& entry, int batches, double learningRate);
  void checkpoint(int epochsDone);
  bool stopRequested() const { return stop_ && stop_->load(); }
  void reportPhase(int epoch, const char* phase, long done, long total, const char* unit) const {
    if (config_.onPhase) config_.onPhase({epoch + 1, config_.epochs, phase, done, total, unit});
  }

  ControllerTrainConfig config_;
  const std::atomic<bool>* stop_;
  Stopwatch wall_;
  fs::path dir_, statePath_;
  std::optional<ModelFile> init_;
  ControllerNet net_{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer_;
  Dataset dataset_;
  ControllerTrainResult result_;
  int firstEpoch_ = 0;
  long episodeCursor_ = 0;
  std::string log_;
  nlohmann::json bestMetrics_;
  std::optional<EpisodeSampler> sampler_;  // the run's object's episodes
  // With a keypoint observer: collection's renderer and observer.
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<Observer> keypointObserver_;
  ProtocolConfig collectProtocol_;  // collection's rules; failure mining judges by the protocol's
};

ControllerTrainer::ControllerTrainer(ControllerTrainConfig config, const std::atomic<bool>* stop)
    : config_(std::move(config)), stop_(stop), dir_(config_.outDir), statePath_(dir_ / "state.json") {
  setTensorThreads(config_.threads);
  torch::manual_seed(config_.seed);
  checkImitationLossName(config_.loss, "loss");
  checkTeacherName(config_.teacher, "teacher");
  std::error_code error;
  fs::create_directories(dir_, error);
  if (error) throw std::runtime_error(config_.outDir + ": cannot create folder: " + error.message());
  // The network: fresh, from --init, or from the run being resumed.
  const bool learntKeypoints = !config_.keypointObserverModel.empty();
  const int learntCount = learntKeypoints ? unsupervisedObserverKeypoints(config_.keypointObserverModel) : 0;
  if (!config_.initModel.empty()) {
    init_ = ModelFile::load(config_.initModel);
    // Validates keypoints and tensors.
    NeuralNetwork::fromModel(*init_, learntKeypoints ? nullptr : &config_.object);
    config_.spec = NeuralNetwork::specFromMetadata(init_->metadata, config_.initModel);
    config_.architecture = config_.spec.architecture;
    if (learntKeypoints != init_->metadata.contains("keypoint_observer") ||
        (learntKeypoints && config_.spec.keypoints != learntCount)) {
      throw InputError::ofField("init", " " + config_.initModel +
                                            ": the model must read the keypoints the run's learner reads (" +
                                            (learntKeypoints ? "--keypoint-observer's" : "the object's") + ")");
    }
  } else {
    config_.spec.architecture = config_.architecture;
    config_.spec.keypoints = config_.architecture == Architecture::ObjectHpn ? kObjectKeypointSlots
                             : learntKeypoints                               ? learntCount
                                                                             : static_cast<int>(config_.object.size());
  }
  if (learntKeypoints) {
    if (config_.proceduralObjects || config_.spec.architecture == Architecture::ObjectHpn) {
      throw InputError::ofField("keypoint-observer",
                                ": learnt keypoints are not the object's, which ohpn and --object any read");
    }
    keypointObserver_ = makeObserver("unsupervised", config_.object, config_.camera, config_.keypointObserverModel);
    renderer_ = std::make_unique<Renderer>(config_.camera);
  }
  if (config_.proceduralObjects) {
    if (config_.spec.architecture != Architecture::ObjectHpn) {
      throw InputError::ofField("object",
                                " any: only ohpn reads the object, so only ohpn trains on procedural objects, not " +
                                    architectureName(config_.spec.architecture));
    }
    if (!config_.heldDesiredPoses.empty())
      throw InputError::ofField("desired-poses", ": desired poses belong to one object, not to --object any");
    if (config_.validationObjectSeed + static_cast<std::uint64_t>(config_.evalTrials) > config_.trainObjectSeed) {
      throw InputError::ofField("validation-object-seed",
                                " " + std::to_string(config_.validationObjectSeed) + ": the " +
                                    std::to_string(config_.evalTrials) +
                                    " validation objects must lie below the training objects, which count up from " +
                                    std::to_string(config_.trainObjectSeed));
    }
    proceduralObject(config_.trainObjectSeed, config_.proceduralOptions);  // options no object meets fail here
    config_.object = ObjectModel();
    config_.object.name = "procedural";
  } else if (config_.spec.architecture == Architecture::ObjectHpn &&
             config_.object.size() > static_cast<std::size_t>(kObjectKeypointSlots)) {
    throw InputError::ofField("object", " " + config_.object.name + ": ohpn takes up to " +
                                            std::to_string(kObjectKeypointSlots) + " keypoints, the object has " +
                                            std::to_string(config_.object.size()));
  }
  net_ = ControllerNet(config_.spec);
  optimizer_ = std::make_unique<torch::optim::Adam>(net_->controllerParameters(),
                                                    torch::optim::AdamOptions(config_.learningRate));
  dataset_.conditionSize = config_.spec.conditionSize();
  dataset_.inputSize = config_.spec.inputSize();
}

void ControllerTrainer::startOrResume() {
  if (config_.resume) {
    if (!fs::exists(statePath_)) throw InputError(config_.outDir + ": nothing to resume (no state.json)");
    const auto state = JsonDocument::load(statePath_.string()).root().raw();
    // Runs from before the field used the desired interaction.
    const std::string interaction = state.value("ibvs_interaction", "desired");
    if (config_.spec.architecture == Architecture::ObjectHpn &&
        interaction != ibvsInteractionName(config_.spec.ibvsInteraction)) {
      throw InputError(config_.outDir + ": the run being resumed uses the " + interaction +
                       " IBVS interaction, not the " + ibvsInteractionName(config_.spec.ibvsInteraction) +
                       " one (--ibvs-interaction)");
    }
    if (state.value("keypoint_observer", "") != config_.keypointObserverModel) {
      throw InputError(
          config_.outDir + ": the run being resumed reads " +
          (state.value("keypoint_observer", "").empty() ? std::string("the object's keypoints")
                                                        : "the keypoints of " + state.value("keypoint_observer", "")) +
          ", not those of " +
          (config_.keypointObserverModel.empty() ? std::string("the object") : config_.keypointObserverModel) +
          " (--keypoint-observer)");
    }
    if (state.value("architecture", "") != architectureName(config_.architecture) ||
        state.value("object", "") != config_.object.name) {
      throw InputError(config_.outDir + ": the run being resumed trains " + state.value("architecture", "?") + " on " +
                       state.value("object", "?") + ", not " + architectureName(config_.architecture) + " on " +
                       config_.object.name);
    }
    net_->importFrom(ModelFile::load((dir_ / "last.hsm").string()));
    loadOptimizer(*optimizer_, dir_ / "optimizer.pt");
    dataset_.load((dir_ / "dataset.bin").string(), dataset_.conditionSize, dataset_.inputSize);
    firstEpoch_ = state.at("epochs_done").get<int>();
    episodeCursor_ = state.at("episode_cursor").get<long>();
    result_.bestSuccessRate = state.at("best_success_rate").get<double>();
    result_.bestTsMean = state.at("best_ts_mean").get<double>();
    if (fs::exists(dir_ / "metrics.json")) {
      bestMetrics_ = JsonDocument::load((dir_ / "metrics.json").string()).root().raw();
    }
    std::ifstream oldLog(dir_ / "log.jsonl");
    log_.assign(std::istreambuf_iterator<char>(oldLog), std::istreambuf_iterator<char>());
  } else {
    if (init_) {
      net_->importFrom(*init_);
    } else if (config_.architecture == Architecture::Ae) {
      pretrainAutoEncoder(net_, config_);
    }
    writeFileAtomically((dir_ / "config.json").string(), configJson(config_).dump(2) + "\n");
  }
  if (!config_.proceduralObjects) {
    sampler_.emplace(config_.object, config_.camera, config_.protocol, config_.seed);
    sampler_->holdDesiredPoses(config_.heldDesiredPoses);
  }
  collectProtocol_ = config_.protocol;
  collectProtocol_.keypointTolerancePx = config_.collectTolerancePx;
}

// The next episode of the run: the run's object, or episode k's own procedural object.
TrainingEpisode ControllerTrainer::drawEpisode() {
  const auto index = static_cast<int>(episodeCursor_++);
  if (!config_.proceduralObjects) return {config_.object, sampler_->episode(index)};
  ObjectModel object =
      proceduralObject(config_.trainObjectSeed + static_cast<std::uint64_t>(index), config_.proceduralOptions);
  const EpisodeSampler sampler(object, config_.camera, config_.protocol, config_.seed);
  EpisodeSpec spec = sampler.episode(index);
  return {std::move(object), spec};
}

ControllerTrainResult ControllerTrainer::run(const EpochCallback& onEpoch) {
  startOrResume();
  for (int epoch = firstEpoch_; epoch < config_.epochs; ++epoch) {
    EpochLog entry;
    entry.epoch = epoch + 1;
    entry.epochs = config_.epochs;
    entry.beta = config_.beta0 * std::pow(config_.betaDecay, epoch);
    collect(entry, epoch);
    const double lr = learningRate(epoch);
    const int batches = train(entry, epoch, lr);
    const bool stopping = stopRequested();
    const bool lastEpoch = epoch + 1 == config_.epochs;
    if (!stopping && ((epoch + 1) % config_.evalEvery == 0 || lastEpoch)) validate(entry, epoch);
    entry.wallSeconds = wall_.seconds();
    // An epoch cut short by a stop is not logged or counted: resuming runs it again.
    if (!stopping) appendLog(entry, batches, lr);
    result_.epochsDone = epoch + 1;
    checkpoint(stopping ? epoch : epoch + 1);
    if (stopping) {
      result_.epochsDone = epoch;
      result_.stopped = true;
      break;
    }
    if (onEpoch && !onEpoch(entry)) {
      result_.stopped = epoch + 1 < config_.epochs;
      break;
    }
  }
  if (fs::exists(dir_ / "best.hsm")) result_.bestModelPath = (dir_ / "best.hsm").string();
  return result_;
}

// Labels every visited state of an episode with the teacher, up to `limit` states.
long ControllerTrainer::aggregate(Controller& labeler, const TrainingEpisode& drawn, const EpisodeResult& episode,
                                  long limit) {
  const std::vector<Eigen::Vector3d> points = drawn.object.points();
  const Projection desired = projectPoints(config_.camera, drawn.spec.oMd, points);
  labeler.setDesired({desired.pixels, desired.depths, drawn.spec.oMd});
  const bool slotted = config_.spec.architecture == Architecture::ObjectHpn;
  // ohpn's condition: one per episode, from the desired keypoints the learner read (see objectConditionForView).
  std::optional<Eigen::VectorXf> condition;
  if (slotted && !episode.trajectory.empty()) {
    condition = objectConditionForView(config_.spec, config_.camera, points, episode.trajectory.front().sStarObserved);
    if (!condition) return 0;  // the learner stood still: nothing to learn from
  }
  // The learner is trained on what it read (the true pixels unless
  // keypointNoisePx), the teacher labels the true state.
  long added = 0;
  for (const StepRecord& r : episode.trajectory) {
    if (added >= limit) break;
    if (!r.s.allFinite()) continue;  // a keypoint behind the camera has no pixel
    // The last record read nothing (its s is the true one): with noise, it is not what the learner sees.
    if ((config_.keypointNoisePx > 0.0 || keypointObserver_) && !r.hasCommand) continue;
    const Twist label = clipTwist(labeler.velocity({r.s, r.Z, r.oMc}), config_.protocol.velocityLimit);
    const Eigen::VectorXf current = normalizeKeypoints(config_.camera, r.sObserved);
    if (slotted) {
      dataset_.add(*condition, paddedKeypoints(config_.spec, current), label);
    } else {
      dataset_.add(normalizeKeypoints(config_.camera, r.sStarObserved), current, label);
    }
    ++added;
  }
  return added;
}

// Collect: roll out the mixture, label every visited state with the teacher;
// then the learner alone, keeping the states of the episodes it fails.
void ControllerTrainer::collect(EpochLog& entry, int epoch) {
  const Stopwatch collectTime;
  const NeuralNetwork network = eigenNetwork(net_, config_);
  EpisodeOptions options;
  options.recordTrajectory = true;
  options.noisePx = config_.keypointNoisePx;
  // Each episode's learner and teachers see its own object.
  auto teacherFor = [&](const ObjectModel& object) {
    return makeController(config_.teacher, ControllerContext{config_.camera, object, config_.teacherLambda,
                                                             config_.protocol.velocityLimit});
  };
  if (keypointObserver_) observeRenderedImages(options, *renderer_, *keypointObserver_);
  // Each episode its own table and light, when the learner reads images.
  auto setScene = [&](const TrainingEpisode& drawn) {
    if (!renderer_) return;
    renderer_->setScene(
        buildScene(drawn.object, {config_.keypointObserverScene,
                                  streamSeed(config_.seed, static_cast<std::uint64_t>(drawn.spec.index), 41),
                                  {}}));
  };
  long collected = 0;
  // A stop cuts collection short too (an epoch cut short is not logged):
  // with images in the loop, collecting is most of an epoch.
  while (collected < config_.stepsPerEpoch && !stopRequested()) {
    const TrainingEpisode drawn = drawEpisode();
    setScene(drawn);
    const std::unique_ptr<Controller> learner = learnerFor(network, config_, drawn.object);
    const std::unique_ptr<Controller> policyTeacher = teacherFor(drawn.object);
    const std::unique_ptr<Controller> labeler = teacherFor(drawn.object);
    MixtureController policy(*learner, *policyTeacher, entry.beta, drawn.spec.noiseSeed);
    const EpisodeRunner runner(drawn.object, config_.camera, collectProtocol_);
    collected += aggregate(*labeler, drawn, runner.run(drawn.spec, policy, options), config_.stepsPerEpoch - collected);
    reportPhase(epoch, "collect", collected, config_.stepsPerEpoch, "steps");
  }
  for (int tried = 0;
       entry.failureSteps < config_.failureStepsPerEpoch && tried < config_.failureEpisodesMax && !stopRequested();
       ++tried) {
    const TrainingEpisode drawn = drawEpisode();
    setScene(drawn);
    const std::unique_ptr<Controller> learner = learnerFor(network, config_, drawn.object);
    const EpisodeResult episode =
        EpisodeRunner(drawn.object, config_.camera, config_.protocol).run(drawn.spec, *learner, options);
    if (episode.success) continue;
    ++entry.failureEpisodes;
    const std::unique_ptr<Controller> labeler = teacherFor(drawn.object);
    entry.failureSteps +=
        static_cast<int>(aggregate(*labeler, drawn, episode, config_.failureStepsPerEpoch - entry.failureSteps));
    reportPhase(epoch, "mine failures", entry.failureSteps, config_.failureStepsPerEpoch, "steps");
  }
  dataset_.keepNewest(config_.maxDatasetSize);
  entry.collectSeconds = collectTime.seconds();
  entry.datasetSize = dataset_.size();
}

// A cosine from the learning rate down to its final ratio over the epochs.
double ControllerTrainer::learningRate(int epoch) const {
  const double progress = config_.epochs > 1 ? static_cast<double>(epoch) / (config_.epochs - 1) : 1.0;
  return config_.learningRate * (config_.finalLearningRateRatio +
                                 (1.0 - config_.finalLearningRateRatio) * 0.5 * (1.0 + std::cos(M_PI * progress)));
}

// Train: batches drawn uniformly from the aggregate.
int ControllerTrainer::train(EpochLog& entry, int epoch, double learningRate) {
  const Stopwatch trainTime;
  for (auto& group : optimizer_->param_groups()) {
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(learningRate);
  }
  const long count = dataset_.size();
  const torch::Tensor sStarAll =
      torch::from_blob(dataset_.sStar.data(), {count, dataset_.conditionSize}, torch::kFloat32);
  const torch::Tensor sAll = torch::from_blob(dataset_.s.data(), {count, dataset_.inputSize}, torch::kFloat32);
  const torch::Tensor vAll = torch::from_blob(dataset_.v.data(), {count, 6}, torch::kFloat32);
  double lossSum = 0.0;
  int batches = 0;
  for (; batches < config_.batchesPerEpoch; ++batches) {
    if (stopRequested()) break;
    const torch::Tensor index = torch::randint(count, {config_.batchSize}, torch::kLong);
    const torch::Tensor prediction = net_->forward(sStarAll.index_select(0, index), sAll.index_select(0, index));
    const torch::Tensor target = vAll.index_select(0, index);
    const torch::Tensor loss = controllerImitationLoss(prediction, target, config_.loss, config_.relativeFloor);
    optimizer_->zero_grad();
    loss.backward();
    optimizer_->step();
    lossSum += loss.item<double>();
    reportPhase(epoch, "train", batches + 1, config_.batchesPerEpoch, "batches");
  }
  entry.loss = batches > 0 ? lossSum / batches : 0.0;
  entry.trainSeconds = trainTime.seconds();
  return batches;
}

// Validate on the fixed held-out episodes (procedural: one on each held-out
// object); keep the best model (SR, then TS).
void ControllerTrainer::validate(EpochLog& entry, int epoch) {
  const NeuralNetwork network = eigenNetwork(net_, config_);
  auto report = [&](const EvalProgress& progress) {
    reportPhase(epoch, "validate", progress.done, progress.total, "episodes");
    return true;
  };
  EvalSummary summary;
  if (config_.proceduralObjects) {
    ProceduralEvalRequest request;
    request.firstObjectSeed = config_.validationObjectSeed;
    request.objects = config_.evalTrials;
    request.episodesPerObject = 1;
    request.objectOptions = config_.proceduralOptions;
    request.camera = config_.camera;
    request.protocol = config_.protocol;
    request.controllerName = architectureName(config_.architecture);
    request.seed = config_.validationSeed;
    request.noisePx = config_.keypointNoisePx;
    summary = evaluateProceduralObjects(
                  request, [&](const ObjectModel& object) { return learnerFor(network, config_, object); }, report)
                  .all;
  } else {
    summary = validateOnObject(network, report);
  }
  entry.successRate = summary.successRate;
  entry.tsMean = summary.tsMean;
  const bool better = summary.successRate > result_.bestSuccessRate ||
                      (summary.successRate == result_.bestSuccessRate && summary.tsMean < result_.bestTsMean);
  if (!better) return;
  result_.bestSuccessRate = summary.successRate;
  result_.bestTsMean = summary.tsMean;
  bestMetrics_ = {{"validation", summary.toJson()}, {"epoch", epoch + 1}, {"wall_seconds", wall_.seconds()}};
  toModelFile(net_, config_, bestMetrics_).save((dir_ / "best.hsm").string());
  writeFileAtomically((dir_ / "metrics.json").string(), bestMetrics_.dump(2) + "\n");
  entry.best = true;
}

EvalSummary ControllerTrainer::validateOnObject(const NeuralNetwork& network, const ProgressCallback& report) const {
  EvalRequest request;
  request.object = config_.object;
  request.camera = config_.camera;
  request.protocol = config_.protocol;
  request.controllerName = architectureName(config_.architecture);
  request.trials = config_.evalTrials;
  request.seed = config_.validationSeed;
  request.heldDesiredPoses = config_.heldDesiredPoses;
  request.noisePx = config_.keypointNoisePx;
  if (keypointObserver_) {
    request.observer = "unsupervised";
    request.observerModel = config_.keypointObserverModel;
    request.scene = config_.keypointObserverScene;
  }
  return evaluate(
             request, [&] { return learnerFor(network, config_, config_.object); }, report)
      .summary;
}

void ControllerTrainer::appendLog(const EpochLog& entry, int batches, double learningRate) {
  nlohmann::json line = {{"epoch", entry.epoch},
                         {"loss", entry.loss},
                         {"beta", entry.beta},
                         {"dataset_size", entry.datasetSize},
                         {"collect_s", entry.collectSeconds},
                         {"train_s", entry.trainSeconds},
                         {"wall_s", entry.wallSeconds},
                         {"batches", batches},
                         {"learning_rate", learningRate}};
  if (config_.failureStepsPerEpoch > 0) {
    line["failure_episodes"] = entry.failureEpisodes;
    line["failure_steps"] = entry.failureSteps;
  }
  if (entry.successRate) {
    line["success_rate"] = *entry.successRate;
    // TS is over the successful episodes: none, no figure.
    line["ts_mean"] = *entry.successRate > 0.0 ? nlohmann::json(*entry.tsMean) : nlohmann::json(nullptr);
    line["best"] = entry.best;
  }
  log_ += line.dump() + "\n";
  writeFileAtomically((dir_ / "log.jsonl").string(), log_);
}

void ControllerTrainer::checkpoint(int epochsDone) {
  toModelFile(net_, config_, bestMetrics_).save((dir_ / "last.hsm").string());
  saveOptimizer(*optimizer_, dir_ / "optimizer.pt");
  dataset_.save((dir_ / "dataset.bin").string());
  const nlohmann::json state = {{"architecture", architectureName(config_.architecture)},
                                {"ibvs_interaction", ibvsInteractionName(config_.spec.ibvsInteraction)},
                                {"object", config_.object.name},
                                {"keypoint_observer", config_.keypointObserverModel},
                                {"epochs_done", epochsDone},
                                {"episode_cursor", episodeCursor_},
                                {"best_success_rate", result_.bestSuccessRate},
                                {"best_ts_mean", result_.bestTsMean}};
  writeFileAtomically(statePath_.string(), state.dump(2));
}

}  // namespace

ControllerTrainResult trainController(ControllerTrainConfig config, const EpochCallback& onEpoch,
                                      const std::atomic<bool>* stop) {
  return ControllerTrainer(std::move(config), stop).run(onEpoch);
}

}  // namespace hyperservo
