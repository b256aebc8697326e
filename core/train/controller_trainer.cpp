#include "train/controller_trainer.h"
#include "util/build_info.h"

#include "control/controller.h"
#include "eval/evaluation.h"
#include "nn/neural_controller.h"
#include "nn/torch_networks.h"
#include "train/optimizer_checkpoint.h"
#include "util/errors.h"
#include "util/json_io.h"

#include <chrono>
#include <cmath>
#include <optional>
#include <filesystem>
#include <fstream>
#include <thread>

namespace hyperservo {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// D_NC: (s*, s, V_teacher) triples in normalized coordinates, aggregated over epochs.
struct Dataset {
  int inputSize = 0;
  std::vector<float> sStar, s, v;

  long size() const { return inputSize ? static_cast<long>(sStar.size() / inputSize) : 0; }
  void add(const Eigen::VectorXf& desired, const Eigen::VectorXf& current, const Twist& label) {
    sStar.insert(sStar.end(), desired.data(), desired.data() + inputSize);
    s.insert(s.end(), current.data(), current.data() + inputSize);
    for (int i = 0; i < 6; ++i) v.push_back(static_cast<float>(label(i)));
  }
  void keepNewest(long maxSize) {
    const long excess = size() - maxSize;
    if (excess <= 0) return;
    sStar.erase(sStar.begin(), sStar.begin() + excess * inputSize);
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
  void load(const std::string& path, int expectedInputSize) {
    std::ifstream in(path, std::ios::binary);
    std::int64_t header[2] = {0, 0};
    if (!in.read(reinterpret_cast<char*>(header), sizeof header) || header[0] != expectedInputSize ||
        header[1] < 0) {
      throw InputError(path + ": not a dataset of this run");
    }
    inputSize = expectedInputSize;
    sStar.resize(header[1] * inputSize);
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
  void setDesired(const DesiredObservation& d) override {
    learner_.setDesired(d);
    teacher_.setDesired(d);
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

nlohmann::json configJson(const ControllerTrainConfig& c) {
  return {{"architecture", architectureName(c.architecture)},
          {"object", c.object.name},
          {"keypoints", c.object.size()},
          {"teacher", c.teacher},
          {"teacher_lambda", c.teacherLambda},
          {"epochs", c.epochs},
          {"steps_per_epoch", c.stepsPerEpoch},
          {"batches_per_epoch", c.batchesPerEpoch},
          {"batch_size", c.batchSize},
          {"learning_rate", c.learningRate},
          {"final_learning_rate_ratio", c.finalLearningRateRatio},
          {"collect_tolerance_px", c.collectTolerancePx},
          {"keypoint_noise_px", c.keypointNoisePx},
          {"loss", c.loss},
          {"relative_floor", c.relativeFloor},
          {"beta0", c.beta0},
          {"beta_decay", c.betaDecay},
          {"max_dataset_size", c.maxDatasetSize},
          {"failure_steps_per_epoch", c.failureStepsPerEpoch},
          {"failure_episodes_max", c.failureEpisodesMax},
          {"autoencoder_batches", c.autoEncoderBatches},
          {"eval_every", c.evalEvery},
          {"eval_trials", c.evalTrials},
          {"seed", c.seed},
          {"validation_seed", c.validationSeed},
          {"init_model", c.initModel},
          {"held_desired_poses", c.heldDesiredPoses.size()},
          {"command", c.command},
          {"hyperservo", buildInfoJson()},
          {"camera", c.camera.toJsonObject()},
          {"protocol", c.protocol.toJsonObject()}};
}

ModelFile toModelFile(const ControllerNet& net, const ControllerTrainConfig& c, const nlohmann::json& metrics) {
  ModelFile file;
  const ArchitectureSpec& spec = net->spec();
  const ParameterCounts counts = countParameters(spec);
  nlohmann::json names = nlohmann::json::array();
  for (const Keypoint& k : c.object.keypoints) names.push_back(k.name);
  file.metadata = {
      {"format", "hyperservo-controller"},
      {"architecture", architectureName(spec.architecture)},
      {"keypoints", spec.keypoints},
      {"hidden", spec.hidden},
      {"dense_growth", spec.denseGrowth},
      {"dense_layers", spec.denseLayers},
      {"latent", spec.latent},
      {"ae_hidden", spec.aeHidden},
      {"object", c.object.toJson()},
      {"keypoint_names", names},
      {"camera", c.camera.toJsonObject()},
      {"normalization", "inputs are normalized image coordinates x = (u - cx) / fx, y = (v - cy) / fy of "
                        "each keypoint; HPN and FCN read e = s* - s, DenseNet concat(s*, s), AE "
                        "concat(encoder(s*), s* - s)"},
      {"output", "0.15 * tanh: camera twist [vx, vy, vz, wx, wy, wz] in m/s and rad/s, current camera frame"},
      {"parameters", {{"trainable", counts.trainable}, {"in_loop", counts.inLoop}, {"frozen", counts.frozen}}},
      {"training", configJson(c)},
      {"metrics", metrics}};
  net->exportTo(file);
  return file;
}

// The current weights as the Eigen controller that the servo loop runs.
std::unique_ptr<Controller> eigenController(const ControllerNet& net, const ControllerTrainConfig& c) {
  ModelFile file = toModelFile(net, c, nlohmann::json::object());
  file.sourceFile = "(training weights)";
  return std::make_unique<NeuralController>(NeuralNetwork::fromModel(file, &c.object), c.camera);
}

// AE-NC: the auto-encoder learns to reconstruct desired keypoints, then stays frozen.
void pretrainAutoEncoder(ControllerNet& net, const ControllerTrainConfig& c) {
  EpisodeSampler sampler(c.object, c.camera, c.protocol, c.seed ^ 0xae);
  std::vector<float> samples;
  const int count = 20000;
  SeededRandom random(c.seed ^ 0xae);
  for (int i = 0; i < count; ++i) {
    const Pose oMd = sampler.samplePose(random, c.protocol.desiredXY, c.protocol.desiredZ, c.protocol.desiredZSpread);
    const Eigen::VectorXf x = normalizeKeypoints(c.camera, projectPoints(c.camera, oMd, c.object.points()).pixels);
    samples.insert(samples.end(), x.data(), x.data() + x.size());
  }
  const torch::Tensor data = torch::from_blob(samples.data(), {count, c.spec.inputSize()}, torch::kFloat32).clone();
  torch::optim::Adam optimizer(net->autoEncoderParameters(), torch::optim::AdamOptions(1e-3));
  for (int b = 0; b < c.autoEncoderBatches; ++b) {
    const torch::Tensor batch = data.index_select(0, torch::randint(count, {c.batchSize}, torch::kLong));
    const torch::Tensor loss = torch::mse_loss(net->reconstruct(batch), batch);
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
  }
}

}  // namespace

ControllerTrainResult trainController(ControllerTrainConfig config, const EpochCallback& onEpoch,
                                      const std::atomic<bool>* stop) {
  const auto start = Clock::now();
  torch::set_num_threads(config.threads > 0 ? config.threads
                                            : static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  torch::manual_seed(config.seed);
  checkImitationLossName(config.loss, "--loss");
  checkTeacherName(config.teacher, "--teacher");
  const fs::path dir(config.outDir);
  std::error_code error;
  fs::create_directories(dir, error);
  if (error) throw std::runtime_error(config.outDir + ": cannot create folder: " + error.message());

  // The network: fresh, from --init, or from the run being resumed.
  std::optional<ModelFile> init;
  if (!config.initModel.empty()) {
    init = ModelFile::load(config.initModel);
    NeuralNetwork::fromModel(*init, &config.object);  // validates keypoints and tensors
    config.spec = NeuralNetwork::specFromMetadata(init->metadata, config.initModel);
    config.architecture = config.spec.architecture;
  } else {
    config.spec.architecture = config.architecture;
    config.spec.keypoints = static_cast<int>(config.object.size());
  }
  ControllerNet net(config.spec);
  torch::optim::Adam optimizer(net->controllerParameters(), torch::optim::AdamOptions(config.learningRate));

  Dataset dataset;
  dataset.inputSize = config.spec.inputSize();
  ControllerTrainResult result;
  int firstEpoch = 0;
  long episodeCursor = 0;
  std::string log;
  nlohmann::json bestMetrics;
  const fs::path statePath = dir / "state.json";
  if (config.resume) {
    if (!fs::exists(statePath)) throw InputError(config.outDir + ": nothing to resume (no state.json)");
    const auto state = JsonDocument::load(statePath.string()).root().raw();
    if (state.value("architecture", "") != architectureName(config.architecture) ||
        state.value("object", "") != config.object.name) {
      throw InputError(config.outDir + ": the run being resumed trains " + state.value("architecture", "?") +
                       " on " + state.value("object", "?") + ", not " + architectureName(config.architecture) +
                       " on " + config.object.name);
    }
    net->importFrom(ModelFile::load((dir / "last.hsm").string()));
    loadOptimizer(optimizer, dir / "optimizer.pt");
    dataset.load((dir / "dataset.bin").string(), dataset.inputSize);
    firstEpoch = state.at("epochs_done").get<int>();
    episodeCursor = state.at("episode_cursor").get<long>();
    result.bestSuccessRate = state.at("best_success_rate").get<double>();
    result.bestTsMean = state.at("best_ts_mean").get<double>();
    if (fs::exists(dir / "metrics.json")) {
      bestMetrics = JsonDocument::load((dir / "metrics.json").string()).root().raw();
    }
    std::ifstream oldLog(dir / "log.jsonl");
    log.assign(std::istreambuf_iterator<char>(oldLog), std::istreambuf_iterator<char>());
  } else {
    if (init) {
      net->importFrom(*init);
    } else if (config.architecture == Architecture::Ae) {
      pretrainAutoEncoder(net, config);
    }
    writeFileAtomically((dir / "config.json").string(), configJson(config).dump(2) + "\n");
  }

  const ControllerContext teacherContext{config.camera, config.object, config.teacherLambda,
                                         config.protocol.velocityLimit};
  EpisodeSampler sampler(config.object, config.camera, config.protocol, config.seed);
  sampler.holdDesiredPoses(config.heldDesiredPoses);
  ProtocolConfig collectProtocol = config.protocol;
  collectProtocol.keypointTolerancePx = config.collectTolerancePx;
  EpisodeRunner runner(config.object, config.camera, collectProtocol);
  EpisodeRunner judge(config.object, config.camera, config.protocol);  // failure mining: the protocol's rules

  auto saveCheckpoint = [&](int epochsDone) {
    toModelFile(net, config, bestMetrics).save((dir / "last.hsm").string());
    saveOptimizer(optimizer, dir / "optimizer.pt");
    dataset.save((dir / "dataset.bin").string());
    writeFileAtomically(statePath.string(),
                        nlohmann::json{{"architecture", architectureName(config.architecture)},
                                       {"object", config.object.name},
                                       {"epochs_done", epochsDone},
                                       {"episode_cursor", episodeCursor},
                                       {"best_success_rate", result.bestSuccessRate},
                                       {"best_ts_mean", result.bestTsMean}}
                                .dump(2));
  };

  for (int epoch = firstEpoch; epoch < config.epochs; ++epoch) {
    EpochLog entry;
    entry.epoch = epoch + 1;
    auto reportPhase = [&](const char* phase, long done, long total, const char* unit) {
      if (config.onPhase) config.onPhase({epoch + 1, config.epochs, phase, done, total, unit});
    };
    entry.epochs = config.epochs;
    entry.beta = config.beta0 * std::pow(config.betaDecay, epoch);

    // Collect: roll out the mixture, label every visited state with the teacher.
    const auto collectStart = Clock::now();
    {
      std::unique_ptr<Controller> learner = eigenController(net, config);
      std::unique_ptr<Controller> policyTeacher = makeController(config.teacher, teacherContext);
      std::unique_ptr<Controller> labeler = makeController(config.teacher, teacherContext);
      // Labels every visited state of an episode with the teacher, up to `limit` states.
      auto aggregate = [&](const EpisodeSpec& spec, const EpisodeResult& episode, long limit) {
        const Projection desired = projectPoints(config.camera, spec.oMd, config.object.points());
        labeler->setDesired({desired.pixels, desired.depths, spec.oMd});
        // The learner is trained on what it read (the true pixels unless keypointNoisePx), the teacher labels the true state.
        long added = 0;
        for (const StepRecord& r : episode.trajectory) {
          if (added >= limit) break;
          if (!r.s.allFinite()) continue;  // a keypoint behind the camera has no pixel
          // The last record read nothing (its s is the true one): with noise, it is not what the learner sees.
          if (config.keypointNoisePx > 0.0 && !r.hasCommand) continue;
          const Twist label = clipTwist(labeler->velocity({r.s, r.Z, r.oMc}), config.protocol.velocityLimit);
          dataset.add(normalizeKeypoints(config.camera, r.sStarObserved), normalizeKeypoints(config.camera, r.sObserved), label);
          ++added;
        }
        return added;
      };
      EpisodeOptions options;
      options.recordTrajectory = true;
      options.noisePx = config.keypointNoisePx;
      long collected = 0;
      while (collected < config.stepsPerEpoch) {
        const EpisodeSpec spec = sampler.episode(static_cast<int>(episodeCursor++));
        MixtureController policy(*learner, *policyTeacher, entry.beta, spec.noiseSeed);
        collected += aggregate(spec, runner.run(spec, policy, options), config.stepsPerEpoch - collected);
        reportPhase("collect", collected, config.stepsPerEpoch, "steps");
      }
      for (int tried = 0; entry.failureSteps < config.failureStepsPerEpoch && tried < config.failureEpisodesMax; ++tried) {
        const EpisodeSpec spec = sampler.episode(static_cast<int>(episodeCursor++));
        const EpisodeResult episode = judge.run(spec, *learner, options);
        if (episode.success) continue;
        ++entry.failureEpisodes;
        entry.failureSteps += static_cast<int>(aggregate(spec, episode, config.failureStepsPerEpoch - entry.failureSteps));
        reportPhase("mine failures", entry.failureSteps, config.failureStepsPerEpoch, "steps");
      }
      dataset.keepNewest(config.maxDatasetSize);
    }
    entry.collectSeconds = secondsSince(collectStart);
    entry.datasetSize = dataset.size();

    // Train: batches drawn uniformly from the aggregate.
    const auto trainStart = Clock::now();
    const double progress = config.epochs > 1 ? static_cast<double>(epoch) / (config.epochs - 1) : 1.0;
    const double lr = config.learningRate * (config.finalLearningRateRatio +
                                             (1.0 - config.finalLearningRateRatio) * 0.5 * (1.0 + std::cos(M_PI * progress)));
    for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    const long n = dataset.size();
    const torch::Tensor sStarAll = torch::from_blob(dataset.sStar.data(), {n, dataset.inputSize}, torch::kFloat32);
    const torch::Tensor sAll = torch::from_blob(dataset.s.data(), {n, dataset.inputSize}, torch::kFloat32);
    const torch::Tensor vAll = torch::from_blob(dataset.v.data(), {n, 6}, torch::kFloat32);
    double lossSum = 0.0;
    int batches = 0;
    for (; batches < config.batchesPerEpoch; ++batches) {
      if (stop && stop->load()) break;
      const torch::Tensor index = torch::randint(n, {config.batchSize}, torch::kLong);
      const torch::Tensor prediction = net->forward(sStarAll.index_select(0, index), sAll.index_select(0, index));
      const torch::Tensor target = vAll.index_select(0, index);
      const torch::Tensor loss = controllerImitationLoss(prediction, target, config.loss, config.relativeFloor);
      optimizer.zero_grad();
      loss.backward();
      optimizer.step();
      lossSum += loss.item<double>();
      reportPhase("train", batches + 1, config.batchesPerEpoch, "batches");
    }
    entry.loss = batches > 0 ? lossSum / batches : 0.0;
    entry.trainSeconds = secondsSince(trainStart);
    const bool stopping = stop && stop->load();

    // Validate on the fixed held-out episodes; keep the best model.
    const bool lastEpoch = epoch + 1 == config.epochs;
    if (!stopping && ((epoch + 1) % config.evalEvery == 0 || lastEpoch)) {
      EvalRequest request;
      request.object = config.object;
      request.camera = config.camera;
      request.protocol = config.protocol;
      request.controllerName = architectureName(config.architecture);
      request.trials = config.evalTrials;
      request.seed = config.validationSeed;
      request.heldDesiredPoses = config.heldDesiredPoses;
      request.noisePx = config.keypointNoisePx;
      const EvalOutcome validation = evaluate(request, [&] { return eigenController(net, config); },
                                              [&](const EvalProgress& p) {
                                                reportPhase("validate", p.done, p.total, "episodes");
                                                return true;
                                              });
      entry.successRate = validation.summary.successRate;
      entry.tsMean = validation.summary.tsMean;
      const bool better = validation.summary.successRate > result.bestSuccessRate ||
                          (validation.summary.successRate == result.bestSuccessRate &&
                           validation.summary.tsMean < result.bestTsMean);
      if (better) {
        result.bestSuccessRate = validation.summary.successRate;
        result.bestTsMean = validation.summary.tsMean;
        bestMetrics = {{"validation", validation.summary.toJson()}, {"epoch", epoch + 1},
                       {"wall_seconds", secondsSince(start)}};
        toModelFile(net, config, bestMetrics).save((dir / "best.hsm").string());
        writeFileAtomically((dir / "metrics.json").string(), bestMetrics.dump(2) + "\n");
        entry.best = true;
      }
    }
    entry.wallSeconds = secondsSince(start);

    nlohmann::json line = {{"epoch", entry.epoch},         {"loss", entry.loss},
                           {"beta", entry.beta},           {"dataset_size", entry.datasetSize},
                           {"collect_s", entry.collectSeconds}, {"train_s", entry.trainSeconds},
                           {"wall_s", entry.wallSeconds},  {"batches", batches},
                           {"learning_rate", lr}};
    if (config.failureStepsPerEpoch > 0) {
      line["failure_episodes"] = entry.failureEpisodes;
      line["failure_steps"] = entry.failureSteps;
    }
    if (entry.successRate) {
      line["success_rate"] = *entry.successRate;
      // TS is over the successful episodes: none, no figure.
      line["ts_mean"] = *entry.successRate > 0.0 ? nlohmann::json(*entry.tsMean) : nlohmann::json(nullptr);
      line["best"] = entry.best;
    }
    // An epoch cut short by a stop is not logged or counted: resuming runs it again.
    if (!stopping) {
      log += line.dump() + "\n";
      writeFileAtomically((dir / "log.jsonl").string(), log);
    }
    result.epochsDone = epoch + 1;
    saveCheckpoint(stopping ? epoch : epoch + 1);
    if (stopping) {
      result.epochsDone = epoch;
      result.stopped = true;
      break;
    }
    if (onEpoch && !onEpoch(entry)) {
      result.stopped = epoch + 1 < config.epochs;
      break;
    }
  }
  if (fs::exists(dir / "best.hsm")) result.bestModelPath = (dir / "best.hsm").string();
  return result;
}

}  // namespace hyperservo
