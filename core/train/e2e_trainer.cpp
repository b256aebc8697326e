#include "train/e2e_trainer.h"
#include "util/build_info.h"

#include "control/controller.h"
#include "eval/episode_runner.h"
#include "eval/episode_sampler.h"
#include "nn/model_file.h"
#include "nn/neural_controller.h"
#include "nn/observer_network.h"
#include "nn/observer_spec.h"
#include "nn/torch_networks.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "observe/heatmap_decoding.h"
#include "observe/observer.h"
#include "robot/camera_source.h"
#include "robot/servo_loop.h"
#include "robot/sim_robot.h"
#include "robot/ur_driver.h"
#include "robot/workcell.h"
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
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The two networks of the integrated model and what links them.
struct IntegratedModel {
  ObserverNet observer{nullptr};
  ControllerNet controller{nullptr};
  ModelFile observerFile, controllerFile;  // metadata kept for the exported models
  ObserverSpec spec;
  CameraModel camera;
  double toCamera = 2.0;

  IntegratedModel(const std::string& controllerModel, const std::string& observerModel, const ObjectModel& object,
                  const CameraModel& cam)
      : camera(cam) {
    controllerFile = ModelFile::load(controllerModel);
    NeuralNetwork::fromModel(controllerFile, &object);  // same object and keypoint order, valid tensors
    controller = ControllerNet(NeuralNetwork::specFromMetadata(controllerFile.metadata, controllerModel));
    controller->importFrom(controllerFile);
    observerFile = ModelFile::load(observerModel);
    spec = observerSpecFromMetadata(observerFile.metadata, observerModel);
    if (spec.keypoints != static_cast<int>(object.size())) {
      throw InputError(observerModel + ": the observer finds " + std::to_string(spec.keypoints) + " keypoints, the object has " +
                       std::to_string(object.size()));
    }
    observer = ObserverNet(spec);
    observer->importFrom(observerFile);
    toCamera = static_cast<double>(camera.width) / spec.inputWidth;
  }

  // [B,3,H,W] images -> [B, 2n] normalized keypoints (x = (u - cx) / fx, ...),
  // through the refined heatmap peaks, differentiable in the heatmap values.
  torch::Tensor keypoints(const torch::Tensor& images) {
    const torch::Tensor p = heatmapPeakPositions(observer->forward(images), spec.stride);  // input pixels
    const torch::Tensor u = toCameraPixel(p.select(2, 0), toCamera), v = toCameraPixel(p.select(2, 1), toCamera);
    return torch::stack({(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy}, 2).flatten(1);
  }

  // What the neural observer finds in one input-size image (its decoding and
  // rigid check), tracking from `previous` where given.
  Observation observe(const cv::Mat& inputImage, const ObjectModel& object, const std::optional<Eigen::VectorXd>& previous);

  // V for (current, desired) image pairs: [B,3,H,W] each -> [B, 6].
  torch::Tensor velocity(const torch::Tensor& current, const torch::Tensor& desired) {
    const torch::Tensor both = keypoints(torch::cat({current, desired}, 0));
    const int64_t b = current.size(0);
    return controller->forward(both.slice(0, b, 2 * b), both.slice(0, 0, b));
  }
  // V for current images toward one desired image's keypoints ([1, 2n], from
  // keypoints()), so an episode finds its desired keypoints once, not per step.
  torch::Tensor velocityToward(const torch::Tensor& current, const torch::Tensor& desiredKeypoints) {
    return controller->forward(desiredKeypoints.expand({current.size(0), -1}), keypoints(current));
  }

  // Each file carries stage 3's metrics as its own; what it started from
  // keeps its figures under "initial_metrics".
  void save(const std::string& controllerPath, const std::string& observerPath, const nlohmann::json& e2e) {
    auto stamp = [&](ModelFile& f) {
      if (f.metadata.contains("metrics")) f.metadata["initial_metrics"] = f.metadata["metrics"];
      nlohmann::json metrics = e2e;
      metrics.erase("command");
      metrics.erase("hyperservo");
      metrics["stage"] = "e2e";
      f.metadata["metrics"] = metrics;
      f.metadata["e2e_training"] = e2e;
    };
    ModelFile c = controllerFile;
    controller->exportTo(c);
    stamp(c);
    c.save(controllerPath);
    ModelFile o = observerFile;
    observer->exportTo(o);
    stamp(o);
    o.save(observerPath);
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
  const int64_t b = static_cast<int64_t>(images.size()), h = images[0]->rows, w = images[0]->cols;
  torch::Tensor t = torch::empty({b, h, w, 3}, torch::kUInt8);
  for (int64_t i = 0; i < b; ++i) std::memcpy(t[i].data_ptr(), images[i]->data, static_cast<std::size_t>(h * w * 3));
  return t.permute({0, 3, 1, 2}).to(torch::kFloat32).div_(255.0);
}

torch::Tensor twistTensor(const Twist& v) {
  return torch::tensor({float(v(0)), float(v(1)), float(v(2)), float(v(3)), float(v(4)), float(v(5))}).view({1, 6});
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

E2eGradients e2eGradients(const std::string& controllerModel, const std::string& observerModel, const ObjectModel& object,
                          const CameraModel& camera, const RgbImage& current, const RgbImage& desired, const Twist& target) {
  IntegratedModel model(controllerModel, observerModel, object, camera);
  model.observer->eval();
  const cv::Mat I = inputImage(current, model.spec), Istar = inputImage(desired, model.spec);
  const torch::Tensor loss = torch::mse_loss(model.velocity(toTensor({&I}), toTensor({&Istar})), twistTensor(target));
  loss.backward();
  E2eGradients g;
  g.loss = loss.item<double>();
  g.observerGradientNorm = gradientNorm(model.observer->parameters());
  g.controllerGradientNorm = gradientNorm(model.controller->controllerParameters());
  return g;
}

E2eTrainResult trainEndToEnd(const E2eTrainConfig& config, const std::function<bool(const E2eEpochLog&)>& onEpoch,
                             const std::atomic<bool>* stop) {
  const auto start = Clock::now();
  torch::set_num_threads(config.threads > 0 ? config.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  torch::manual_seed(config.seed);
  if (config.scene != "lab" && config.scene != "unseen" && config.scene != "plain") {
    throw InputError("--scene: expected lab, unseen or plain, got \"" + config.scene + "\"");
  }
  IntegratedModel model(config.controllerModel, config.observerModel, config.object, config.camera);
  // The observer keeps telling hidden keypoints at the peak it learnt them at (1: it never did).
  const double occludedPeak = learntOccludedPeak(model.observerFile.metadata);
  // Unset choices follow the controller's stage 1 (its metadata).
  const nlohmann::json stage1 = model.controllerFile.metadata.value("training", nlohmann::json::object());
  const std::string teacherName = !config.teacher.empty() ? config.teacher : stage1.value("teacher", "pbvs");
  const std::string ncLoss = !config.ncLoss.empty() ? config.ncLoss : stage1.value("loss", "mse");
  const double relativeFloor = stage1.value("relative_floor", 0.01);
  checkImitationLossName(ncLoss, config.ncLoss.empty() ? config.controllerModel + ": training.loss" : "--nc-loss");
  checkTeacherName(teacherName, config.teacher.empty() ? config.controllerModel + ": training.teacher" : "--teacher");
  std::vector<ObserverSample> labelled, labelledValidation;
  loadObserverSamples(config.annotationsFile, config.imagesDir, config.object, config.camera, model.spec,
                      config.annotationCount, labelled, labelledValidation);
  labelled.insert(labelled.end(), labelledValidation.begin(), labelledValidation.end());  // D_NO trains on all labels

  const fs::path dir(config.outDir);
  fs::create_directories(dir);
  const std::string bestController = (dir / "best_controller.hsm").string(), bestObserver = (dir / "best_observer.hsm").string();
  const std::string lastController = (dir / "last_controller.hsm").string(), lastObserver = (dir / "last_observer.hsm").string();
  std::vector<torch::Tensor> controllerParameters = model.controller->controllerParameters();
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(model.observer->parameters(), std::make_unique<torch::optim::AdamOptions>(config.learningRate));
  groups.emplace_back(controllerParameters, std::make_unique<torch::optim::AdamOptions>(config.controllerLearningRate));
  torch::optim::Adam optimizer(std::move(groups), torch::optim::AdamOptions(config.learningRate));
  const BackgroundPhotos photos(config.backgroundPhotos);
  const nlohmann::json configJson = {
      {"controller_model", config.controllerModel}, {"observer_model", config.observerModel},
      {"annotations", config.annotationsFile},     {"images", config.imagesDir},
      {"annotation_count", config.annotationCount},
      {"object", config.object.name},              {"scene", config.scene},
      {"epochs", config.epochs},                   {"steps_per_epoch", config.stepsPerEpoch},
      {"iterations_per_epoch", config.iterationsPerEpoch},
      {"batches", {{"nc", config.ncBatch}, {"no", config.noBatch}, {"e2e", config.e2eBatch}}},
      {"weights", {{"nc", config.weightNc}, {"no", config.weightNo}, {"e2e", config.weightE2e}}},
      {"e2e_controller_share", config.e2eControllerShare},
      {"learning_rate", config.learningRate},      {"controller_learning_rate", config.controllerLearningRate},
      {"beta0", config.beta0},                     {"beta_decay", config.betaDecay},
      {"teacher", teacherName},                     {"nc_rehearsal_steps", config.ncRehearsalSteps},
      {"nc_loss", ncLoss},                         {"background_photos", config.backgroundPhotos.size()},
      {"motion_label_batch", config.motionLabelBatch},
      {"seed", config.seed},                       {"command", config.command},
      {"hyperservo", buildInfoJson()}};

  E2eTrainResult result;
  result.bestValidationE2e = std::numeric_limits<double>::infinity();
  int firstEpoch = 0;
  long episodeCursor = 0;
  std::string log;
  if (config.resume) {
    if (!fs::exists(dir / "state.json")) throw InputError(config.outDir + ": nothing to resume (no state.json)");
    const auto state = JsonDocument::load((dir / "state.json").string()).root().raw();
    firstEpoch = state.at("epochs_done").get<int>();
    episodeCursor = state.at("episode_cursor").get<long>();
    result.bestValidationE2e = state.at("best_validation_e2e").get<double>();
    model.load(bestController, bestObserver);  // the best model goes on
    loadOptimizer(optimizer, dir / "optimizer.pt");
    std::ifstream oldLog(dir / "log.jsonl");
    log.assign(std::istreambuf_iterator<char>(oldLog), std::istreambuf_iterator<char>());
  } else {
    writeFileAtomically((dir / "config.json").string(), configJson.dump(2) + "\n");
  }

  // The aggregates.
  std::vector<float> ncStar, ncCurrent, ncLabel;
  std::vector<cv::Mat> desiredImages;
  std::deque<E2ePair> pairs;
  std::deque<ObserverSample> motionLabelled;  // frames labelled from the robot's motion (training episodes only)
  const int inputs = 2 * static_cast<int>(config.object.size());
  EpisodeSampler sampler(config.object, config.camera, config.protocol, config.seed);
  const ControllerContext teacherContext{config.camera, config.object, config.teacherLambda,
                                         config.protocol.velocityLimit};
  Renderer renderer(config.camera);
  SeededRandom random(streamSeed(config.seed, 0, 97));
  // Collection on a robot (the simulated UR5 or a UR) goes through the servo loop.
  const Workcell cell = Workcell::standard();
  std::unique_ptr<Robot> robot;
  if (config.robot == "ur5-sim") {
    SimRobotOptions o;
    o.arm = SimulatedUr5Options::inWorkcell(cell, config.object);
    robot = std::make_unique<SimRobot>(o);
  } else if (config.robot.rfind("ur://", 0) == 0) {
    UrDriverOptions o;
    parseUrAddress(config.robot, o);
    o.scriptPort = config.scriptPort;
    o.eMc = cell.eMc;
    robot = std::make_unique<UrDriver>(o);
  } else if (config.robot != "sim") {
    throw InputError("--robot: expected sim, ur5-sim or ur://HOST[:PORT], got \"" + config.robot + "\"");
  }
  if (robot) robot->connect();

  for (int epoch = firstEpoch; epoch < config.epochs; ++epoch) {
    E2eEpochLog entry;
    entry.epoch = epoch + 1;
    entry.epochs = config.epochs;
    auto reportPhase = [&](const char* phase, long done, long total, const char* unit) {
      if (config.onPhase) config.onPhase({epoch + 1, config.epochs, phase, done, total, unit});
    };
    entry.beta = config.beta0 * std::pow(config.betaDecay, epoch);

    // Collect: the mixture acts; PBVS labels every visited state from the true poses.
    const auto collectStart = Clock::now();
    model.observer->eval();
    int episodes = 0, successes = 0, emptyEpisodes = 0;
    long collected = 0;
    double motionLabelErrorSum = 0.0, motionObserverErrorSum = 0.0;
    long motionLabelErrorCount = 0, motionObserverErrorCount = 0;
    // Labels from motion for one episode's frames (truth: the keypoints at
    // the true poses, only to report how good the labels are).
    auto labelEpisode = [&](const std::vector<MotionLabelFrame>& frames, const std::vector<cv::Mat>& images,
                            const std::vector<Eigen::VectorXd>& truth) {
      ++entry.motionLabelTries;
      const StageTimer timer("e2e_motion_labels");
      const MotionLabels labels = labelFromMotion(config.camera, config.object, frames);
      if (!labels.found) return;
      ++entry.motionLabelledEpisodes;
      for (std::size_t i = 0; i < frames.size(); ++i) {
        const Eigen::VectorXd& p = labels.pixels[i];
        const bool truthKnown = truth[i].size() == p.size() && truth[i].allFinite();
        for (Eigen::Index k = 0; truthKnown && 2 * k + 1 < p.size(); ++k) {
          if (std::isfinite(p(2 * k))) {
            motionLabelErrorSum += (p.segment<2>(2 * k) - truth[i].segment<2>(2 * k)).norm();
            ++motionLabelErrorCount;
          }
          if (frames[i].observed) {
            motionObserverErrorSum += (frames[i].observed->segment<2>(2 * k) - truth[i].segment<2>(2 * k)).norm();
            ++motionObserverErrorCount;
          }
        }
        if (!p.array().isFinite().any()) continue;
        motionLabelled.push_back(labelledSample(images[i], p, config.camera, config.object));
      }
      while (static_cast<int>(motionLabelled.size()) > config.maxPairs) motionLabelled.pop_front();
    };
    while (collected < config.stepsPerEpoch) {
      reportPhase("collect", collected, config.stepsPerEpoch, "steps");
      if (stop && stop->load()) break;
      const EpisodeSpec episode = sampler.episode(static_cast<int>(episodeCursor++));
      renderer.setScene(buildScene(config.object, SceneStyle{config.scene, streamSeed(config.seed, episode.index, 41), config.backgroundImages}));
      const Projection desired = projectPoints(config.camera, episode.oMd, config.object.points());
      std::unique_ptr<Controller> teacher = makeController(teacherName, teacherContext);
      teacher->setDesired({desired.pixels, desired.depths, episode.oMd});
      desiredImages.push_back(inputImage(renderer.render(episode.oMd), model.spec));
      const std::size_t desiredIndex = desiredImages.size() - 1;
      const std::string key = std::to_string(episode.index);
      const bool validationEpisode = fnv1a(key.data(), key.size()) % 5 == 0;
      const Eigen::VectorXf sStar = normalizeKeypoints(config.camera, desired.pixels);
      ++episodes;
      // The episode's frames for labels from motion: the desired view first.
      const bool labelFromThisEpisode = config.motionLabelBatch > 0 && !validationEpisode;
      std::vector<MotionLabelFrame> motionFrames;
      std::vector<cv::Mat> motionImages;
      std::vector<Eigen::VectorXd> truePixels;
      auto addMotionFrame = [&](const Pose& oMc, const Observation& seen, const cv::Mat& image, const Eigen::VectorXd& truth) {
        motionFrames.push_back({oMc, seen.found ? std::optional<Eigen::VectorXd>(seen.pixels) : std::nullopt});
        motionImages.push_back(image);
        truePixels.push_back(truth);
      };
      if (labelFromThisEpisode) addMotionFrame(episode.oMd, model.observe(desiredImages[desiredIndex], config.object, std::nullopt),
                                               desiredImages[desiredIndex], desired.pixels);
      auto record = [&](const Eigen::VectorXd& pixels, const cv::Mat& image, const Twist& label) {
        const Eigen::VectorXf s = normalizeKeypoints(config.camera, pixels);
        ncStar.insert(ncStar.end(), sStar.data(), sStar.data() + inputs);
        ncCurrent.insert(ncCurrent.end(), s.data(), s.data() + inputs);
        for (int i = 0; i < 6; ++i) ncLabel.push_back(static_cast<float>(label(i)));
        E2ePair pair;
        pair.desired = desiredIndex;
        pair.image = image;
        pair.label = label;
        pair.validation = validationEpisode;
        pairs.push_back(std::move(pair));
        ++collected;
      };
      if (robot) {
        // Through the robot's own servo loop at its rate: the simulated UR5 or
        // a UR (the emulator), the camera rendered at the robot's pose.
        if (auto* sim = dynamic_cast<SimRobot*>(robot.get())) {
          sim->arm().unlockProtectiveStop();
          sim->arm().moveFlangeTo(cell.flangeFor(episode.oMc0));
        }
        robot->resume();
        model.save(lastController, lastObserver, nlohmann::json::object());
        CollectionObserver observer(makeObserver("neural", config.object, config.camera, lastObserver),
                                    makeObserver("gt", config.object, config.camera));
        NeuralController learner(NeuralNetwork::fromModel(ModelFile::load(lastController), &config.object), config.camera);
        const cv::Mat& Istar = desiredImages[desiredIndex];
        Eigen::VectorXd sStarSeen;
        {
          torch::NoGradGuard noGrad;
          const torch::Tensor k = model.keypoints(toTensor({&Istar}));
          sStarSeen.resize(inputs);
          for (int i = 0; i < inputs; ++i) {
            const double normalized = k[0][i].item<double>();
            sStarSeen(i) = i % 2 == 0 ? normalized * config.camera.fx + config.camera.cx : normalized * config.camera.fy + config.camera.cy;
          }
        }
        DesiredObservation learnerDesired{sStarSeen, desired.depths, episode.oMd};
        learner.setDesired(learnerDesired);
        RobotMixture policy(*teacher, learner, entry.beta, random);
        auto source = makeCameraSource("sim", config.camera, SimulatedCameraSetup{robot.get(), config.object, cell,
                                                                                 SceneStyle{config.scene, streamSeed(config.seed, episode.index, 41), config.backgroundImages}});
        ServoLoop loop(*robot, *source, observer, policy, config.object, config.camera);
        cv::Mat lastFrame;
        loop.setFrameCallback([&](const RgbImage& frame) { lastFrame = inputImage(frame, model.spec); });
        ServoLoopOptions options;
        options.maxSteps = config.maxEpisodeSteps;
        options.keypointTolerancePx = config.protocol.keypointTolerancePx;
        const ServoLoopResult r = loop.run(learnerDesired, options, [&](const StepRecord& step) {
          const Twist label = clipTwist(teacher->velocity({step.s, step.Z, step.oMc}), config.protocol.velocityLimit);
          const cv::Mat frame = lastFrame.clone();
          record(step.s, frame, label);
          // The robot's pose of its camera (its kinematics; here in the object's frame).
          if (labelFromThisEpisode) addMotionFrame(step.oMc, observer.lastNeural(), frame, step.s);
          return collected < config.stepsPerEpoch && !(stop && stop->load());
        }, stop);
        if (r.converged) ++successes;
        if (labelFromThisEpisode) labelEpisode(motionFrames, motionImages, truePixels);
        if (r.endReason == "robot" && !dynamic_cast<SimRobot*>(robot.get())) {
          throw RobotError("stage 3 collection: " + r.message);
        }
        emptyEpisodes = r.trajectory.empty() ? emptyEpisodes + 1 : 0;
        if (emptyEpisodes >= 20) {
          throw RobotError("stage 3 collection: 20 episodes in a row gave no step (last: " + r.endReason + ": " + r.message + ")");
        }
        continue;
      }
      Pose oMc = episode.oMc0;
      std::optional<Eigen::VectorXd> lastSeen;
      std::optional<torch::Tensor> desiredKeypoints;  // found the first time the learner acts
      for (int step = 0; step < config.maxEpisodeSteps && collected < config.stepsPerEpoch; ++step) {
        const Projection now = projectPoints(config.camera, oMc, config.object.points());
        if (!now.allInImage || !config.protocol.insideWorkspace(oMc.translation())) break;
        if (EpisodeRunner::keypointError(now.pixels, desired.pixels) <= config.protocol.keypointTolerancePx) {
          ++successes;
          break;
        }
        const Twist label = clipTwist(teacher->velocity({now.pixels, now.depths, oMc}), config.protocol.velocityLimit);
        const cv::Mat image = inputImage(renderer.render(oMc), model.spec);
        const StageTimer stepTimer("e2e_collect_step_after_render");
        Twist act = label;
        if (random.uniform(0, 1) >= entry.beta) {
          torch::NoGradGuard noGrad;
          if (!desiredKeypoints) desiredKeypoints = model.keypoints(toTensor({&desiredImages[desiredIndex]}));
          const StageTimer timer("e2e_learner_pass");
          const torch::Tensor v = model.velocityToward(toTensor({&image}), *desiredKeypoints);
          for (int i = 0; i < 6; ++i) act(i) = v[0][i].item<double>();
          act = clipTwist(act, config.protocol.velocityLimit);
        }
        record(now.pixels, image, label);
        if (labelFromThisEpisode) {
          const StageTimer timer("e2e_observe_for_motion_labels");
          const Observation seen = model.observe(image, config.object, lastSeen);
          if (seen.found) lastSeen = seen.pixels;
          addMotionFrame(oMc, seen, image, now.pixels);
        }
        oMc = oMc * se3Exp(act, config.protocol.stepSeconds);
      }
      if (labelFromThisEpisode) labelEpisode(motionFrames, motionImages, truePixels);
    }
    while (static_cast<int>(pairs.size()) > config.maxPairs) pairs.pop_front();
    if (config.ncRehearsalSteps > 0 && !(stop && stop->load())) {
      const StageTimer timer("e2e_rehearsal");
      // Rehearsal for D_NC (see the config): stage 1's DAgger step, on true keypoints.
      ModelFile current = model.controllerFile;
      model.controller->exportTo(current);
      NeuralController learner(NeuralNetwork::fromModel(current, &config.object), config.camera);
      std::unique_ptr<Controller> teacher = makeController(teacherName, teacherContext);
      ProtocolConfig rehearsalProtocol = config.protocol;
      rehearsalProtocol.keypointTolerancePx = 1.0;  // as stage 1: near-goal states too
      const EpisodeRunner runner(config.object, config.camera, rehearsalProtocol);
      EpisodeSampler rehearsalSampler(config.object, config.camera, config.protocol, streamSeed(config.seed, epoch, 53));
      long rehearsed = 0;
      for (int index = 0; rehearsed < config.ncRehearsalSteps; ++index) {
        const EpisodeSpec episode = rehearsalSampler.episode(index);
        const Projection desired = projectPoints(config.camera, episode.oMd, config.object.points());
        const DesiredObservation observed{desired.pixels, desired.depths, episode.oMd};
        teacher->setDesired(observed);
        learner.setDesired(observed);
        RobotMixture policy(*teacher, learner, entry.beta, random);
        EpisodeOptions options;
        options.recordTrajectory = true;
        const EpisodeResult r = runner.run(episode, policy, options);
        const Eigen::VectorXf sStar = normalizeKeypoints(config.camera, desired.pixels);
        for (const StepRecord& step : r.trajectory) {
          if (!step.s.allFinite()) continue;
          const Twist label = clipTwist(teacher->velocity({step.s, step.Z, step.oMc}), config.protocol.velocityLimit);
          const Eigen::VectorXf s = normalizeKeypoints(config.camera, step.s);
          ncStar.insert(ncStar.end(), sStar.data(), sStar.data() + inputs);
          ncCurrent.insert(ncCurrent.end(), s.data(), s.data() + inputs);
          for (int i = 0; i < 6; ++i) ncLabel.push_back(static_cast<float>(label(i)));
          if (++rehearsed >= config.ncRehearsalSteps) break;
        }
      }
    }
    entry.collectSeconds = secondsSince(collectStart);
    entry.motionLabelledFrames = static_cast<long>(motionLabelled.size());
    entry.motionLabelErrorPx = motionLabelErrorCount ? motionLabelErrorSum / motionLabelErrorCount : 0.0;
    entry.motionLabelObserverErrorPx = motionObserverErrorCount ? motionObserverErrorSum / motionObserverErrorCount : 0.0;
    entry.collectSuccessRate = episodes ? double(successes) / episodes : 0.0;
    std::vector<std::size_t> trainPairs, validationPairs;
    for (std::size_t i = 0; i < pairs.size(); ++i) (pairs[i].validation ? validationPairs : trainPairs).push_back(i);
    if (trainPairs.empty() || validationPairs.empty()) {
      // Too few episodes for a split: the last pair validates.
      trainPairs.clear();
      validationPairs.clear();
      for (std::size_t i = 0; i + 1 < pairs.size(); ++i) trainPairs.push_back(i);
      if (!pairs.empty()) validationPairs.push_back(pairs.size() - 1);
      if (trainPairs.empty() && !pairs.empty()) trainPairs.push_back(0);
    }
    entry.pairs = static_cast<long>(pairs.size());
    entry.validationPairs = static_cast<long>(validationPairs.size());
    const long ncCount = static_cast<long>(ncLabel.size() / 6);
    entry.ncSamples = ncCount;
    if (stop && stop->load()) {
      result.stopped = true;
      break;
    }

    // Train: L = L_NC + L_NO + L_E2E on batches of 512, 2 and 1. Batch norm
    // keeps its running statistics (batches of 1 and 2 would not estimate them).
    const auto trainStart = Clock::now();
    model.observer->eval();
    const torch::Tensor starAll = torch::from_blob(ncStar.data(), {ncCount, inputs}, torch::kFloat32);
    const torch::Tensor currentAll = torch::from_blob(ncCurrent.data(), {ncCount, inputs}, torch::kFloat32);
    const torch::Tensor labelAll = torch::from_blob(ncLabel.data(), {ncCount, 6}, torch::kFloat32);
    double sumNc = 0, sumNo = 0, sumE2e = 0;
    int iterations = 0;
    for (; iterations < config.iterationsPerEpoch; ++iterations) {
      reportPhase("train", iterations, config.iterationsPerEpoch, "iterations");
      if (stop && stop->load()) break;
      const StageTimer timer("e2e_train_iteration");
      const torch::Tensor index = torch::randint(ncCount, {config.ncBatch}, torch::kLong);
      const torch::Tensor ncTarget = labelAll.index_select(0, index);
      const torch::Tensor ncPrediction = model.controller->forward(starAll.index_select(0, index), currentAll.index_select(0, index));
      const torch::Tensor lossNc = controllerImitationLoss(ncPrediction, ncTarget, ncLoss, relativeFloor);
      std::vector<ObserverSample> noSamples;
      for (int i = 0; i < config.noBatch; ++i) {
        noSamples.push_back(augmentSample(labelled[static_cast<std::size_t>(random.uniform(0, 1) * labelled.size()) % labelled.size()], random, &photos));
      }
      for (int i = 0; i < config.motionLabelBatch && !motionLabelled.empty(); ++i) {
        noSamples.push_back(motionLabelled[static_cast<std::size_t>(random.uniform(0, 1) * motionLabelled.size()) % motionLabelled.size()]);
      }
      const ObserverBatch noBatch = makeObserverBatch(noSamples, occludedPeak);
      const torch::Tensor lossNo = observerLoss(model.observer->forward(noBatch.images), noBatch, model.spec, 10.0, 1e-5, kHeatmapSigmaPx, model.toCamera).total;
      std::vector<const cv::Mat*> current, desiredBatch;
      std::vector<torch::Tensor> labels;
      for (int i = 0; i < config.e2eBatch; ++i) {
        const E2ePair& p = pairs[trainPairs[static_cast<std::size_t>(random.uniform(0, 1) * trainPairs.size()) % trainPairs.size()]];
        current.push_back(&p.image);
        desiredBatch.push_back(&desiredImages[p.desired]);
        labels.push_back(twistTensor(p.label));
      }
      const torch::Tensor lossE2e = torch::mse_loss(model.velocity(toTensor(current), toTensor(desiredBatch)), torch::cat(labels, 0));
      optimizer.zero_grad();
      // L_E2E first, so that the controller's share of its gradient can be
      // scaled before L_NC and L_NO add theirs.
      (config.weightE2e * lossE2e).backward();
      if (config.e2eControllerShare != 1.0) {
        for (torch::Tensor& p : controllerParameters)
          if (p.grad().defined()) p.grad().mul_(config.e2eControllerShare);
      }
      (config.weightNc * lossNc + config.weightNo * lossNo).backward();
      optimizer.step();
      sumNc += lossNc.item<double>();
      sumNo += lossNo.item<double>();
      sumE2e += lossE2e.item<double>();
    }
    const bool interrupted = iterations < config.iterationsPerEpoch;
    entry.lossNc = iterations ? sumNc / iterations : 0.0;
    entry.lossNo = iterations ? sumNo / iterations : 0.0;
    entry.lossE2e = iterations ? sumE2e / iterations : 0.0;
    entry.trainSeconds = secondsSince(trainStart);

    // Validate on the held-out episodes' pairs. The set grows with every epoch
    // (and holds harder states once the learner acts), so the best model so
    // far is scored again on this epoch's set before the two are compared.
    auto validationLoss = [&] {
      const StageTimer timer("e2e_validation");
      torch::NoGradGuard noGrad;
      std::map<std::size_t, torch::Tensor> desiredKeypoints;  // each desired image's keypoints, found once
      double sum = 0;
      for (std::size_t i : validationPairs) {
        const E2ePair& p = pairs[i];
        auto desired = desiredKeypoints.find(p.desired);
        if (desired == desiredKeypoints.end()) {
          desired = desiredKeypoints.emplace(p.desired, model.keypoints(toTensor({&desiredImages[p.desired]}))).first;
        }
        sum += torch::mse_loss(model.velocityToward(toTensor({&p.image}), desired->second), twistTensor(p.label)).item<double>();
      }
      return validationPairs.empty() ? 0.0 : sum / validationPairs.size();
    };
    entry.validationE2e = validationLoss();
    entry.wallSeconds = secondsSince(start);
    const nlohmann::json e2eMetadata = {{"command", config.command},
                                        {"hyperservo", buildInfoJson()},
                                        {"epoch", entry.epoch},
                                        {"validation_e2e", entry.validationE2e},
                                        {"validation_pairs", entry.validationPairs},
                                        {"collect_success_rate", entry.collectSuccessRate},
                                        {"wall_seconds", entry.wallSeconds},
                                        {"scene", config.scene}};
    model.save(lastController, lastObserver, e2eMetadata);
    double bestOnThisSet = std::numeric_limits<double>::infinity();
    if (fs::exists(bestController)) {
      model.load(bestController, bestObserver);
      bestOnThisSet = validationLoss();
      model.load(lastController, lastObserver);
    }
    entry.bestValidationE2e = std::min(bestOnThisSet, entry.validationE2e);
    if (entry.validationE2e < bestOnThisSet) {
      entry.best = true;
      result.bestValidationE2e = entry.validationE2e;
      model.save(bestController, bestObserver, e2eMetadata);
      writeFileAtomically((dir / "metrics.json").string(),
                          nlohmann::json{{"epoch", entry.epoch}, {"validation_e2e", entry.validationE2e},
                                         {"wall_seconds", entry.wallSeconds}}.dump(2) + "\n");
    } else {
      result.bestValidationE2e = bestOnThisSet;
    }
    log += nlohmann::json{{"epoch", entry.epoch},           {"loss_nc", entry.lossNc},
                          {"loss_no", entry.lossNo},         {"loss_e2e", entry.lossE2e},
                          {"validation_e2e", entry.validationE2e}, {"best_on_this_set", entry.bestValidationE2e},
                          {"collect_success_rate", entry.collectSuccessRate},
                          {"motion_labels", {{"episodes", entry.motionLabelledEpisodes}, {"tried", entry.motionLabelTries},
                                             {"frames", entry.motionLabelledFrames}, {"error_px", entry.motionLabelErrorPx},
                                             {"observer_error_px", entry.motionLabelObserverErrorPx}}},
                          {"beta", entry.beta},              {"pairs", entry.pairs},
                          {"validation_pairs", entry.validationPairs}, {"collect_s", entry.collectSeconds},
                          {"train_s", entry.trainSeconds},   {"wall_s", entry.wallSeconds},
                          {"best", entry.best}}.dump() + "\n";
    writeFileAtomically((dir / "log.jsonl").string(), log);
    saveOptimizer(optimizer, dir / "optimizer.pt");
    writeFileAtomically((dir / "state.json").string(),
                        nlohmann::json{{"epochs_done", entry.epoch}, {"episode_cursor", episodeCursor},
                                       {"best_validation_e2e", result.bestValidationE2e}}.dump(2));
    result.epochsDone = entry.epoch;
    // The paper's rule: the model with the smallest E2E validation loss starts the next epoch.
    if (!entry.best) model.load(bestController, bestObserver);
    if (interrupted) {
      result.stopped = true;
      break;
    }
    if (onEpoch && !onEpoch(entry)) {
      result.stopped = entry.epoch < config.epochs;
      break;
    }
  }
  if (fs::exists(bestController)) {
    result.bestControllerPath = bestController;
    result.bestObserverPath = bestObserver;
  }
  return result;
}

}  // namespace hyperservo
