// Stage 3 on a tiny schedule: the integrated graph's gradients, a run that
// logs its three loss terms, and stop / resume.
#include "train/e2e_trainer.h"

#include "data/synthetic_dataset.h"
#include "nn/model_file.h"
#include "nn/neural_controller.h"
#include "observe/observer.h"
#include "render/renderer.h"
#include "robot/ur_emulator.h"
#include "robot/workcell.h"
#include "scratch_folder.h"
#include "train/controller_trainer.h"
#include "train/observer_trainer.h"
#include "util/errors.h"

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

const std::string kController = std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_hpn.hsm";

// A small rendered data set and an observer trained on it for one epoch.
struct Fixture {
  fs::path dir;
  ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  CameraModel camera = CameraModel::defaultCamera();
  std::string observer;
  explicit Fixture(const std::string& name) : dir(test_support::scratchFolder(name)) {
    DatasetConfig d;
    d.object = object;
    d.camera = camera;
    d.count = 8;
    d.seed = 5;
    d.outDir = (dir / "data").string();
    renderDataset(d, {});
    ObserverTrainConfig o;
    o.object = object;
    o.camera = camera;
    o.annotationsFile = (dir / "data" / "annotations.json").string();
    o.imagesDir = (dir / "data" / "images").string();
    o.outDir = (dir / "observer").string();
    o.epochs = 1;
    o.threads = 2;
    observer = trainObserver(o, {}).bestModelPath;
  }
  // The E2E loss's gradients for one rendered (current, desired) pair and a fixed target twist.
  E2eGradients gradientsOf(const std::string& controllerModel) const {
    Renderer renderer(camera);
    renderer.setScene(buildScene(object, SceneStyle{SceneKind::Lab, 3, {}}));
    const Pose oMd = lookAt(Eigen::Vector3d(0.01, 0.0, 0.15), Eigen::Vector3d::Zero(), 0.1);
    const Pose oMc = lookAt(Eigen::Vector3d(0.05, 0.03, 0.3), Eigen::Vector3d::Zero(), 0.8);
    Twist target;
    target << 0.05, -0.02, 0.1, 0.0, 0.01, -0.1;
    return e2eGradients(controllerModel, observer, object, camera, renderer.render(oMc), renderer.render(oMd), target);
  }
  E2eTrainConfig tiny(const std::string& run) const {
    E2eTrainConfig c;
    c.controllerModel = kController;
    c.observerModel = observer;
    c.annotationsFile = (dir / "data" / "annotations.json").string();
    c.imagesDir = (dir / "data" / "images").string();
    c.object = object;
    c.camera = camera;
    c.epochs = 1;
    c.stepsPerEpoch = 24;
    c.maxEpisodeSteps = 8;
    c.iterationsPerEpoch = 4;
    c.ncBatch = 16;
    c.ncRehearsalSteps = 200;
    c.threads = 2;
    c.outDir = (dir / run).string();
    return c;
  }
};

std::vector<nlohmann::json> logLines(const fs::path& file) {
  std::ifstream in(file);
  std::vector<nlohmann::json> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(nlohmann::json::parse(line));
  return lines;
}

TEST(EndToEnd, GradientsOfTheE2eLossReachTheObserverAndTheHyperNetwork) {
  const Fixture f("e2e_gradients");
  const E2eGradients g = f.gradientsOf(kController);
  EXPECT_GT(g.loss, 0.0);
  EXPECT_GT(g.observerGradientNorm, 0.0);
  EXPECT_GT(g.controllerGradientNorm, 0.0);
}

TEST(EndToEnd, ATinyRunLogsAllThreeLossTermsAndWritesUsableModels) {
  const Fixture f("e2e_tiny");
  const E2eTrainConfig c = f.tiny("run");
  int epochs = 0;
  const E2eTrainResult r = trainEndToEnd(c, [&](const E2eEpochLog& e) {
    ++epochs;
    EXPECT_GT(e.pairs, 0);
    // D_NC: the robot's steps plus the rehearsal's on true keypoints.
    EXPECT_EQ(e.ncSamples, e.pairs + c.ncRehearsalSteps);
    return true;
  });
  EXPECT_EQ(r.epochsDone, 1);
  EXPECT_EQ(epochs, 1);
  const auto lines = logLines(fs::path(c.outDir) / "log.jsonl");
  ASSERT_EQ(lines.size(), 1u);
  // With no --teacher the labels come from the law that trained the controller.
  std::ifstream frozenConfig(fs::path(c.outDir) / "config.json");
  const nlohmann::json frozen = nlohmann::json::parse(frozenConfig);
  const std::string stage1Teacher = ModelFile::load(kController).metadata["training"]["teacher"];
  EXPECT_EQ(frozen["teacher"], stage1Teacher);
  for (const char* term : {"loss_nc", "loss_no", "loss_e2e", "validation_e2e"}) {
    ASSERT_TRUE(lines[0].contains(term)) << term;
    EXPECT_TRUE(std::isfinite(lines[0][term].get<double>())) << term;
    EXPECT_GT(lines[0][term].get<double>(), 0.0) << term;
  }
  // The fine-tuned models serve as before: the Eigen controller and the neural observer.
  const ModelFile controller = ModelFile::load(r.bestControllerPath);
  EXPECT_NO_THROW(NeuralNetwork::fromModel(controller, &f.object));
  EXPECT_TRUE(controller.metadata.contains("e2e_training"));
  // Each file carries stage 3's figures as its metrics, and what it started from beside them.
  const ModelFile observerFile = ModelFile::load(r.bestObserverPath);
  for (const ModelFile* file : {&controller, &observerFile}) {
    const nlohmann::json& metrics = file->metadata.at("metrics");
    EXPECT_EQ(metrics.value("stage", ""), "e2e");
    EXPECT_DOUBLE_EQ(metrics.at("validation_e2e").get<double>(), lines.back()["validation_e2e"].get<double>());
    EXPECT_TRUE(file->metadata.contains("initial_metrics"));
  }
  EXPECT_EQ(controller.metadata["initial_metrics"], ModelFile::load(kController).metadata["metrics"]);
  EXPECT_NO_THROW(makeObserver("neural", f.object, f.camera, r.bestObserverPath));
}

TEST(EndToEnd, LabelsFromTheRobotsMotionLieNearerTheTruthThanTheDetections) {
  // The shipped observer finds the tag in the lab scene, so the episodes'
  // frames can be labelled from the camera poses; the fixture's one-epoch
  // observer finds nothing and labels nothing.
  const Fixture f("e2e_motion_labels");
  E2eTrainConfig c = f.tiny("labelled");
  c.observerModel = std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_observer.hsm";
  c.scene = SceneKind::Lab;
  c.stepsPerEpoch = 120;
  c.maxEpisodeSteps = 40;
  c.motionLabelBatch = 2;
  E2eEpochLog seen;
  trainEndToEnd(c, [&](const E2eEpochLog& e) {
    seen = e;
    return true;
  });
  EXPECT_GE(seen.motionLabelTries, 1);  // the validation episodes are not labelled
  ASSERT_GE(seen.motionLabelledEpisodes, 1);
  EXPECT_GT(seen.motionLabelledFrames, 10);
  // Fitted to all the episode's views, the labels are nearer the truth than
  // the detections they come from.
  EXPECT_GT(seen.motionLabelObserverErrorPx, 0.0);
  EXPECT_LT(seen.motionLabelErrorPx, seen.motionLabelObserverErrorPx);
  const auto lines = logLines(fs::path(c.outDir) / "log.jsonl");
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0]["motion_labels"]["frames"].get<long>(), seen.motionLabelledFrames);

  E2eTrainConfig paper = f.tiny("paper");
  paper.observerModel = c.observerModel;
  paper.scene = SceneKind::Lab;
  trainEndToEnd(paper, [&](const E2eEpochLog& e) {
    EXPECT_EQ(e.motionLabelTries, 0);
    EXPECT_EQ(e.motionLabelledFrames, 0);
    return true;
  });
}

TEST(EndToEnd, AStoppedRunResumesFromItsBestModel) {
  const Fixture f("e2e_resume");
  E2eTrainConfig c = f.tiny("run");
  c.epochs = 2;
  const E2eTrainResult first = trainEndToEnd(c, [](const E2eEpochLog&) { return false; });  // stop after epoch 1
  EXPECT_TRUE(first.stopped);
  EXPECT_EQ(first.epochsDone, 1);
  const std::string bestAfterFirst = ModelFile::load(first.bestControllerPath).metadata["e2e_training"].dump();
  c.resume = true;
  const E2eTrainResult second = trainEndToEnd(c, {});
  EXPECT_FALSE(second.stopped);
  EXPECT_EQ(second.epochsDone, 2);
  const auto lines = logLines(fs::path(c.outDir) / "log.jsonl");
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[1]["epoch"], 2);
  // The best model is epoch 1's unless epoch 2 beat it on validation.
  const std::string best = ModelFile::load(second.bestControllerPath).metadata["e2e_training"].dump();
  if (!lines[1]["best"].get<bool>()) EXPECT_EQ(best, bestAfterFirst);

  E2eTrainConfig nothing = f.tiny("empty");
  nothing.resume = true;
  EXPECT_THROW(trainEndToEnd(nothing, {}), InputError);
}

// The largest difference between two models' tensors.
double largestChange(const ModelFile& a, const ModelFile& b) {
  double change = 0.0;
  for (const NamedTensor& t : a.tensors) {
    const NamedTensor& u = b.tensor(t.name);
    for (std::size_t i = 0; i < t.values.size(); ++i)
      change = std::max(change, double(std::abs(t.values[i] - u.values[i])));
  }
  return change;
}

TEST(EndToEnd, WithNoControllerShareOnlyLNcMovesTheController) {
  const Fixture f("e2e_share");
  E2eTrainConfig c = f.tiny("run");
  c.e2eControllerShare = 0.0;
  c.weightNc = 0.0;  // and no L_NC: the controller must not move at all
  const E2eTrainResult r = trainEndToEnd(c, {});
  ASSERT_EQ(r.epochsDone, 1);
  const fs::path dir(c.outDir);
  EXPECT_EQ(largestChange(ModelFile::load(kController), ModelFile::load((dir / "last_controller.hsm").string())), 0.0);
  // The observer still learns from L_E2E (and L_NO).
  EXPECT_GT(largestChange(ModelFile::load(f.observer), ModelFile::load((dir / "last_observer.hsm").string())), 0.0);
  // With the default share the controller moves under the same losses.
  E2eTrainConfig joint = f.tiny("joint");
  joint.weightNc = 0.0;
  ASSERT_EQ(trainEndToEnd(joint, {}).epochsDone, 1);
  EXPECT_GT(largestChange(ModelFile::load(kController),
                          ModelFile::load((fs::path(joint.outDir) / "last_controller.hsm").string())),
            0.0);
}

// Stage 3 fine-tunes an any-object controller (ohpn) as it does HPN-NC: its
// hyper net reads s* from the observer, and the result is this object's model.
TEST(EndToEnd, AnAnyObjectControllerFineTunesLikeHpn) {
  const Fixture f("e2e_ohpn");
  ControllerTrainConfig stage1;
  stage1.architecture = Architecture::ObjectHpn;
  stage1.proceduralObjects = true;
  stage1.epochs = 1;
  stage1.stepsPerEpoch = 300;
  stage1.batchesPerEpoch = 5;
  stage1.batchSize = 64;
  stage1.evalTrials = 2;
  stage1.threads = 2;
  stage1.outDir = (f.dir / "any_object").string();
  const std::string anyObject = trainController(stage1, {}, nullptr).bestModelPath;
  ASSERT_FALSE(anyObject.empty());

  const E2eGradients g = f.gradientsOf(anyObject);
  EXPECT_GT(g.observerGradientNorm, 0.0);
  EXPECT_GT(g.controllerGradientNorm, 0.0);

  E2eTrainConfig c = f.tiny("run");
  c.controllerModel = anyObject;
  const E2eTrainResult r = trainEndToEnd(c, {});
  ASSERT_EQ(r.epochsDone, 1);
  const auto lines = logLines(fs::path(c.outDir) / "log.jsonl");
  ASSERT_EQ(lines.size(), 1u);
  for (const char* term : {"loss_nc", "loss_e2e"}) EXPECT_TRUE(std::isfinite(lines[0][term].get<double>())) << term;
  const ModelFile tuned = ModelFile::load((fs::path(c.outDir) / "last_controller.hsm").string());
  EXPECT_GT(largestChange(ModelFile::load(anyObject), tuned), 0.0);
  EXPECT_EQ(tuned.metadata["object"]["name"], "apriltag");
  EXPECT_EQ(tuned.metadata["keypoint_names"].size(), 4u);
  EXPECT_NE(makeAnyController("ohpn", {f.camera, f.object}, (fs::path(c.outDir) / "last_controller.hsm").string()),
            nullptr);
}

TEST(EndToEnd, CollectsThroughTheServoLoopOnTheEmulatedUr) {
  // Stage 3 on a robot: the same loop as `hyperservo servo`, here against the
  // UR emulator over TCP (10 Hz, real time), the camera rendered at its pose.
  const Fixture f("e2e_robot");
  UrEmulatorOptions e;
  e.rtdePort = e.scriptPort = e.dashboardPort = 0;
  const Workcell cell = Workcell::standard();
  e.arm = SimulatedUr5Options::inWorkcell(cell, f.object);
  UrEmulator emulator(e);
  ASSERT_TRUE(emulator.arm().moveFlangeTo(
      cell.flangeFor(lookAt(Eigen::Vector3d(0.02, 0.01, 0.25), Eigen::Vector3d::Zero(), 0.3))));
  E2eTrainConfig c = f.tiny("run");
  c.robot = "ur://127.0.0.1:" + std::to_string(emulator.rtdePort());
  c.scriptPort = emulator.scriptPort();
  c.stepsPerEpoch = 40;
  c.maxEpisodeSteps = 20;
  // The shipped observer sees the lab scene, so the robot's frames can be
  // labelled from its poses too.
  c.observerModel = std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_observer.hsm";
  c.scene = SceneKind::Lab;
  c.motionLabelBatch = 2;
  E2eEpochLog seen;
  const E2eTrainResult r = trainEndToEnd(c, [&](const E2eEpochLog& e) {
    seen = e;
    return true;
  });
  EXPECT_EQ(r.epochsDone, 1);
  const auto lines = logLines(fs::path(c.outDir) / "log.jsonl");
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0]["pairs"], 40);
  EXPECT_GT(lines[0]["loss_e2e"].get<double>(), 0.0);
  // The arm moved: the robot really executed the mixture's commands.
  EXPECT_GT(emulator.stats().scriptCommands, 5);
  ASSERT_GE(seen.motionLabelledEpisodes, 1) << seen.motionLabelTries << " tried";
  EXPECT_GT(seen.motionLabelledFrames, 5);
  EXPECT_LT(seen.motionLabelErrorPx, seen.motionLabelObserverErrorPx);
}

}  // namespace
}  // namespace hyperservo
