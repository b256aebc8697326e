// unsupervised_observer_trainer.cpp: a tiny KOVIS-style run on the water cup,
// its files, and the observer it makes; stage 1 on its keypoints.
#include "train/unsupervised_observer_trainer.h"

#include "control/controller.h"
#include "eval/evaluation.h"
#include "geometry/camera.h"
#include "nn/model_file.h"
#include "nn/neural_controller.h"
#include "observe/unsupervised_observer.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "scene/episode_sampler.h"
#include "scratch_folder.h"
#include "train/controller_trainer.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;
using test_support::scratchFolder;

UnsupervisedObserverTrainConfig tinyRun(const fs::path& dir) {
  UnsupervisedObserverTrainConfig c;
  c.object = ObjectModel::loadByNameOrPath("water_cup");
  c.keypoints = 4;
  c.trainImages = 48;
  c.validationImages = 12;
  c.epochs = 2;
  c.batchSize = 16;
  c.objectBreadthWeight = 10.0;
  c.outDir = (dir / "observer").string();
  return c;
}

TEST(UnsupervisedObserverTrainer, TinyRunWritesAnObserverThatFindsItsKeypointsOnTheCup) {
  const fs::path dir = scratchFolder("hyperservo_unsupervised_tiny");
  const UnsupervisedObserverTrainConfig c = tinyRun(dir);
  std::vector<UnsupervisedObserverEpochLog> epochs;
  const UnsupervisedObserverTrainResult result = trainUnsupervisedObserver(
      c,
      [&](const UnsupervisedObserverEpochLog& e) {
        epochs.push_back(e);
        return true;
      },
      nullptr);
  ASSERT_EQ(result.epochsDone, 2);
  ASSERT_EQ(epochs.size(), 2u);
  for (const auto& e : epochs) {
    EXPECT_TRUE(std::isfinite(e.loss) && e.loss > 0.0);
    EXPECT_TRUE(std::isfinite(e.consistencyRmsPx) && e.consistencyRmsPx > 0.0);
    // The spread and breadth terms ran, and the keypoints' triangulated points are neither one point nor one line.
    EXPECT_GT(e.spreadLoss, 0.0);
    EXPECT_GT(e.breadthLoss, 0.0);
    EXPECT_TRUE(std::isfinite(e.nearestKeypointCm) && e.nearestKeypointCm > 0.0);
    EXPECT_TRUE(std::isfinite(e.keypointBreadthCm) && e.keypointBreadthCm > 0.0);
  }
  for (const char* file : {"best.hsm", "last.hsm", "preview.png", "log.jsonl", "config.json", "metrics.json"}) {
    EXPECT_TRUE(fs::exists(dir / "observer" / file)) << file;
  }
  const ModelFile model = ModelFile::load(result.bestModelPath);
  EXPECT_EQ(model.metadata.at("format"), "hyperservo-unsupervised-observer");
  EXPECT_EQ(model.metadata.at("keypoints"), 4);
  EXPECT_EQ(unsupervisedObserverKeypoints(result.bestModelPath), 4);

  // The observer reads a camera image and answers 4 keypoints inside it.
  const CameraModel camera;
  Renderer renderer(camera);
  renderer.setScene(buildScene(c.object, {SceneKind::Lab, 5, {}}));
  const EpisodeSpec episode = EpisodeSampler(c.object, camera, ProtocolConfig::simulation(), 9).episode(0);
  const RgbImage image = renderer.render(episode.oMd);
  UnsupervisedObserver observer(result.bestModelPath, camera);
  const Observation seen = observer.observe({&image, std::nullopt});
  ASSERT_TRUE(seen.found);
  ASSERT_EQ(seen.pixels.size(), 8);
  for (int k = 0; k < 4; ++k) EXPECT_TRUE(camera.inImage(seen.pixels.segment<2>(2 * k))) << k;
  EXPECT_FALSE(observer.observe({nullptr, episode.oMd}).found);  // no image, nothing to read

  // Stage 1 on those keypoints: the model says so, and eval holds it to that observer.
  ControllerTrainConfig stage1;
  stage1.architecture = Architecture::Hpn;
  stage1.object = c.object;
  stage1.keypointObserverModel = result.bestModelPath;
  stage1.epochs = 1;
  stage1.stepsPerEpoch = 40;
  stage1.batchesPerEpoch = 2;
  stage1.batchSize = 16;
  stage1.evalEvery = 1;
  stage1.evalTrials = 1;
  stage1.protocol.maxSteps = 30;  // short episodes: each step is a render and a network pass
  stage1.outDir = (dir / "controller").string();
  const ControllerTrainResult trained = trainController(stage1, nullptr, nullptr);
  ASSERT_FALSE(trained.bestModelPath.empty());
  const ModelFile controller = ModelFile::load(trained.bestModelPath);
  EXPECT_EQ(controller.metadata.at("keypoints"), 4);
  EXPECT_EQ(controller.metadata.at("keypoint_observer").at("model"), result.bestModelPath);
  EXPECT_NO_THROW(checkControllerReadsObserver(trained.bestModelPath, "unsupervised", result.bestModelPath));
  for (const char* other : {"gt", "neural"}) {
    try {
      checkControllerReadsObserver(trained.bestModelPath, other, "");
      FAIL() << other;
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "observer");
    }
  }
  try {
    checkControllerReadsObserver("", "unsupervised", result.bestModelPath);  // a classical law cannot read them
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "observer");
  }

  // The image path end to end: rendered frames, the observer's keypoints, the controller trained on them.
  EvalRequest request;
  request.object = c.object;
  request.protocol = ProtocolConfig::simulation();
  request.protocol.maxSteps = 20;
  request.controllerName = "hpn";
  request.trials = 1;
  request.seed = 3;
  request.observer = "unsupervised";
  request.observerModel = result.bestModelPath;
  request.recordTrajectories = true;
  const NeuralNetwork network = NeuralNetwork::fromModel(ModelFile::load(trained.bestModelPath), &c.object);
  const EvalOutcome outcome = evaluate(
      request, [&] { return std::make_unique<NeuralController>(network, camera, c.object.points()); }, nullptr);
  ASSERT_EQ(outcome.episodes.size(), 1u);
  ASSERT_GE(outcome.episodes[0].trajectory.size(), 2u);
  EXPECT_EQ(outcome.episodes[0].trajectory[0].sObserved.size(), 8);  // the observer's 4 keypoints, not the cup's 5
  EXPECT_EQ(outcome.episodes[0].trajectory[0].s.size(), 10);
  // A classical law is refused the unsupervised keypoints; the network, the object's.
  request.controllerName = "pbvs";
  EXPECT_THROW(evaluate(
                   request,
                   [&] {
                     return makeController("pbvs", {camera, c.object, 0.4, 0.15});
                   },
                   nullptr),
               InputError);
  NeuralController learnt(network, camera, c.object.points());
  EXPECT_THROW(learnt.setDesired({projectPoints(camera, episode.oMd, c.object.points()).pixels,
                                  Eigen::VectorXd::Ones(6), episode.oMd}),
               InputError);
}

// The consistency measure: 0 for the object's own keypoints, seen from many
// views; far from it for points that keep their place in the image instead.
TEST(UnsupervisedObserverTrainer, ConsistencyIsZeroForFixedPointsOfTheObjectAndLargeForImageFixedOnes) {
  const ObjectModel cup = ObjectModel::loadByNameOrPath("water_cup");
  const CameraModel camera;
  const EpisodeSampler sampler(cup, camera, ProtocolConfig::simulation(), 4);
  std::vector<Pose> views;
  Eigen::MatrixXd truth(40, 2 * cup.size()), imageFixed(40, 2 * cup.size());
  for (int i = 0; i < 40; ++i) {
    views.push_back(i % 2 ? sampler.episode(i).oMd : sampler.episode(i).oMc0);
    truth.row(i) = projectPoints(camera, views.back(), cup.points()).pixels.transpose();
    for (std::size_t k = 0; k < cup.size(); ++k)
      imageFixed.row(i).segment<2>(2 * k) = Eigen::Vector2d(300 + 10.0 * k, 240);
  }
  EXPECT_LT(keypointConsistencyRmsPx(camera, views, truth), 1e-6);
  // Each view looks at the centroid, so a point at the image centre is nearly one 3D point: 18 px.
  EXPECT_GT(keypointConsistencyRmsPx(camera, views, imageFixed), 10.0);
}

TEST(UnsupervisedObserverTrainer, BadSettingsNameTheirField) {
  const fs::path dir = scratchFolder("hyperservo_unsupervised_bad");
  UnsupervisedObserverTrainConfig c = tinyRun(dir);
  c.keypoints = 1;
  try {
    trainUnsupervisedObserver(c, nullptr, nullptr);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "keypoints");
  }
  c = tinyRun(dir);
  c.trainImages = 3;
  try {
    trainUnsupervisedObserver(c, nullptr, nullptr);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "images");
  }
  c = tinyRun(dir);
  c.inputWidth = 100;  // not a multiple of 32
  try {
    trainUnsupervisedObserver(c, nullptr, nullptr);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "input_width");
  }
  EXPECT_FALSE(fs::exists(dir / "observer" / "best.hsm"));
}

}  // namespace
}  // namespace hyperservo
