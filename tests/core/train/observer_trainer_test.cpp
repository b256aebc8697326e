// observer_trainer.cpp: stage 2 on a tiny run, and the augmentation's start and ramp.
#include "train/observer_trainer.h"

#include "data/synthetic_dataset.h"
#include "nn/model_file.h"
#include "nn/observer_network.h"
#include "observe/heatmap_decoding.h"
#include "observe/neural_observer.h"
#include "render/renderer.h"
#include "scene/episode_sampler.h"
#include "scratch_folder.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

using test_support::scratchFolder;

// `count` plain-scene AprilTag renders in dir/data.
DatasetConfig renderPlainTags(const fs::path& dir, int count, std::uint64_t seed) {
  DatasetConfig data;
  data.object = ObjectModel::loadByNameOrPath("apriltag");
  data.count = count;
  data.scene = SceneKind::Plain;
  data.seed = seed;
  data.outDir = (dir / "data").string();
  renderDataset(data, {});
  return data;
}

// A training run on those renders, into dir/run.
ObserverTrainConfig trainingOn(const DatasetConfig& data, const fs::path& dir) {
  ObserverTrainConfig c;
  c.object = data.object;
  c.annotationsFile = (dir / "data/annotations.json").string();
  c.imagesDir = (dir / "data/images").string();
  c.outDir = (dir / "run").string();
  return c;
}

TEST(ObserverTrainer, TinyRunLowersTheLossAndServesAsAnObserver) {
  const fs::path dir = scratchFolder("hyperservo_observer_tiny");
  const DatasetConfig data = renderPlainTags(dir, 12, 3);
  ObserverTrainConfig c = trainingOn(data, dir);
  c.epochs = 4;
  c.augment = false;
  c.learningRate = 3e-3;
  std::vector<double> losses;
  const ObserverTrainResult r = trainObserver(c, [&](const ObserverEpochLog& e) {
    losses.push_back(e.loss);
    return true;
  });
  ASSERT_EQ(losses.size(), 4u);
  EXPECT_LT(losses.back(), losses.front());
  ASSERT_TRUE(fs::exists(r.bestModelPath));
  EXPECT_TRUE(fs::exists(dir / "run/log.jsonl"));
  // Every render is fully labelled, so background replacement knows each one's outline.
  const nlohmann::json config = nlohmann::json::parse(std::ifstream(dir / "run/config.json"));
  EXPECT_GT(config.at("train_images").get<int>(), 0);
  EXPECT_EQ(config.at("train_images_with_outline"), config.at("train_images"));

  // The model records the steepest view it learnt from (render's poses: within 36 degrees), which its observer keeps.
  const nlohmann::json views = ModelFile::load(r.bestModelPath).metadata.at("training_views");
  EXPECT_EQ(views.at("images_posed"), config.at("train_images"));
  const double steepest = views.at("max_view_angle_deg").get<double>();
  EXPECT_GT(steepest, 0.0);
  EXPECT_LT(steepest, 36.0);

  // The best model loads as the neural observer and answers for an image.
  NeuralObserver observer(r.bestModelPath, data.object, data.camera);
  EXPECT_DOUBLE_EQ(observer.rules().trainedViewAngleDeg, steepest);
  // It learnt hidden keypoints at the default lower peak, which its observer keeps through a rules change.
  EXPECT_DOUBLE_EQ(ModelFile::load(r.bestModelPath).metadata.at("visibility").at("occluded_peak").get<double>(),
                   ObserverTrainConfig().occludedPeak);
  observer.setRules(ObserverRules());
  EXPECT_DOUBLE_EQ(observer.rules().learntOccludedPeak, ObserverTrainConfig().occludedPeak);
  const RgbImage image = loadImage((dir / "data/images/00000.png").string());
  const Observation seen = observer.observe({&image, std::nullopt});
  EXPECT_EQ(seen.pixels.size(), 8);
  EXPECT_TRUE(seen.pixels.allFinite());

  // Resume continues from the saved epoch.
  c.epochs = 5;
  c.resume = true;
  int epochs = 0;
  const ObserverTrainResult resumed = trainObserver(c, [&](const ObserverEpochLog& e) {
    EXPECT_EQ(e.epoch, 5);
    ++epochs;
    return true;
  });
  EXPECT_EQ(epochs, 1);
  EXPECT_EQ(resumed.epochsDone, 5);
}

TEST(ObserverTrainer, AugmentationStartsByItsShareOfEpochsAndRampsOverItsBatches) {
  const fs::path dir = scratchFolder("hyperservo_observer_augment_by");
  ObserverTrainConfig c = trainingOn(renderPlainTags(dir, 5, 4), dir);
  c.epochs = 4;
  c.augmentAfterErrorPx = 1e-6;  // never reached in four epochs
  c.augmentByShare = 0.5;
  // One batch per epoch (at most 5 images, batches of 8): the ramp of one
  // epoch is stretched to the two batches asked for.
  c.augmentWarmupEpochs = 1;
  c.augmentWarmupBatches = 2;
  std::vector<double> shares;
  trainObserver(c, [&](const ObserverEpochLog& e) {
    shares.push_back(e.augmentShare);
    return true;
  });
  EXPECT_EQ(shares, (std::vector<double>{0.0, 0.0, 0.5, 1.0}));
}

}  // namespace
}  // namespace hyperservo
