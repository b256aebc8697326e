// controller_trainer.cpp: stage 1 on tiny schedules: DAgger lowers the loss,
// every architecture, failure mining, keypoint noise, stop and resume, and
// ohpn on a new procedural object every episode.
#include "train/controller_trainer.h"

#include "control/controller.h"
#include "eval/episode_runner.h"
#include "nn/neural_controller.h"
#include "util/errors.h"
#include "util/json_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

ControllerTrainConfig tinySchedule(const std::string& name, Architecture a) {
  ControllerTrainConfig c;
  c.architecture = a;
  c.object = ObjectModel::loadByNameOrPath("apriltag");
  c.epochs = 4;
  c.stepsPerEpoch = 600;
  c.batchesPerEpoch = 30;
  c.batchSize = 128;
  c.evalEvery = 2;
  c.evalTrials = 5;
  c.autoEncoderBatches = 50;
  c.threads = 1;
  c.outDir = (fs::temp_directory_path() / ("hyperservo_train_" + name)).string();
  c.command = "test";
  fs::remove_all(c.outDir);
  return c;
}

std::vector<nlohmann::json> readLog(const std::string& dir) {
  std::vector<nlohmann::json> lines;
  std::ifstream in(fs::path(dir) / "log.jsonl");
  std::string line;
  while (std::getline(in, line)) lines.push_back(nlohmann::json::parse(line));
  return lines;
}

// Mean squared error of a model against the PBVS teacher on the states of the
// teacher's own run of training episodes `seed` (what the first, pure-teacher
// DAgger epoch collects): a fixed set, unlike the growing aggregate.
double teacherError(const std::string& modelPath, std::uint64_t seed) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera = CameraModel::defaultCamera();
  NeuralController learner(NeuralNetwork::fromModel(ModelFile::load(modelPath), &tag), camera);
  auto teacher = makeController("pbvs", {camera, tag, 0.4});
  EpisodeSampler sampler(tag, camera, ProtocolConfig::simulation(), seed);
  EpisodeRunner runner(tag, camera, ProtocolConfig::simulation());
  double sum = 0.0;
  int count = 0;
  for (int i = 0; i < 3; ++i) {
    const EpisodeSpec spec = sampler.episode(i);
    EpisodeOptions options;
    options.recordTrajectory = true;
    const EpisodeResult episode = runner.run(spec, *teacher, options);
    const Projection d = projectPoints(camera, spec.oMd, tag.points());
    learner.setDesired({d.pixels, d.depths, spec.oMd});
    teacher->setDesired({d.pixels, d.depths, spec.oMd});
    for (const StepRecord& r : episode.trajectory) {
      const ServoState state{r.s, r.Z, r.oMc};
      sum += (learner.velocity(state) - clipTwist(teacher->velocity(state), 0.15)).squaredNorm() / 6.0;
      ++count;
    }
  }
  return sum / count;
}

TEST(ControllerTrainer, TinyDaggerScheduleRunsAndLowersTheLoss) {
  // The same seed without training batches gives the initial network.
  ControllerTrainConfig untrained = tinySchedule("untrained", Architecture::Hpn);
  untrained.epochs = 1;
  untrained.batchesPerEpoch = 0;
  trainController(untrained, {}, nullptr);

  ControllerTrainConfig c = tinySchedule("tiny", Architecture::Hpn);
  c.batchesPerEpoch = 100;
  c.batchSize = 256;
  std::vector<double> losses;
  const ControllerTrainResult r = trainController(
      c,
      [&](const EpochLog& e) {
        losses.push_back(e.loss);
        return true;
      },
      nullptr);
  EXPECT_FALSE(r.stopped);
  EXPECT_EQ(r.epochsDone, 4);
  ASSERT_EQ(losses.size(), 4u);
  const double before = teacherError((fs::path(untrained.outDir) / "last.hsm").string(), c.seed);
  const double after = teacherError((fs::path(c.outDir) / "last.hsm").string(), c.seed);
  EXPECT_LT(after, 0.5 * before) << before << " -> " << after;
  std::cout << "teacher error " << before << " -> " << after << "\n";
  const auto log = readLog(c.outDir);
  ASSERT_EQ(log.size(), 4u);
  EXPECT_TRUE(log[1].contains("success_rate"));
  EXPECT_EQ(log[3]["dataset_size"], 4 * 600);
  // The best model loads as an Eigen controller with its provenance.
  const ModelFile best = ModelFile::load((fs::path(c.outDir) / "best.hsm").string());
  EXPECT_EQ(best.metadata["training"]["command"], "test");
  EXPECT_EQ(best.metadata["architecture"], "hpn");
  EXPECT_TRUE(best.metadata["metrics"].contains("validation"));
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  EXPECT_NO_THROW(NeuralNetwork::fromModel(best, &tag));
  for (const char* f : {"config.json", "metrics.json", "last.hsm", "optimizer.pt", "dataset.bin", "state.json"}) {
    EXPECT_TRUE(fs::exists(fs::path(c.outDir) / f)) << f;
  }
}

TEST(ControllerTrainer, EveryArchitectureTrains) {
  for (Architecture a : {Architecture::Fcn, Architecture::DenseNet, Architecture::Ae, Architecture::ObjectHpn}) {
    ControllerTrainConfig c = tinySchedule("arch_" + architectureName(a), a);
    c.epochs = 2;
    const ControllerTrainResult r = trainController(c, {}, nullptr);
    EXPECT_EQ(r.epochsDone, 2) << architectureName(a);
    EXPECT_FALSE(r.bestModelPath.empty()) << architectureName(a);
  }
}

TEST(ControllerTrainer, FailureMiningAddsTheFailedEpisodesStates) {
  // An untrained FCN-NC fails every episode: the mined states fill the quota on top of the regular steps.
  ControllerTrainConfig c = tinySchedule("failure_mining", Architecture::Fcn);
  c.epochs = 2;
  c.failureStepsPerEpoch = 250;
  trainController(c, {}, nullptr);
  auto log = readLog(c.outDir);
  ASSERT_EQ(log.size(), 2u);
  for (int e = 0; e < 2; ++e) {
    EXPECT_EQ(log[e]["failure_steps"], 250) << e;
    EXPECT_GE(log[e]["failure_episodes"].get<int>(), 1) << e;
    EXPECT_EQ(log[e]["dataset_size"], (e + 1) * (600 + 250)) << e;
  }
  // The episode budget bounds the search: one failed episode yields at most its own states.
  ControllerTrainConfig capped = tinySchedule("failure_mining_capped", Architecture::Fcn);
  capped.epochs = 1;
  capped.failureStepsPerEpoch = 100000;
  capped.failureEpisodesMax = 1;
  trainController(capped, {}, nullptr);
  log = readLog(capped.outDir);
  ASSERT_EQ(log.size(), 1u);
  EXPECT_EQ(log[0]["failure_episodes"], 1);
  EXPECT_GT(log[0]["failure_steps"].get<int>(), 0);
  EXPECT_LE(log[0]["failure_steps"].get<int>(), 601);  // steps 0 to the protocol's limit of 600
  EXPECT_EQ(log[0]["dataset_size"], 600 + log[0]["failure_steps"].get<int>());
}

// D_NC as dataset.bin stores it: s*, s and V of every sample, in that order.
struct StoredSamples {
  long count = 0;
  int inputSize = 0;
  std::vector<float> sStar, s, v;
};

// `conditionSize`: the width of an s* row when it is not the input's (ohpn's condition).
StoredSamples readDataset(const std::string& dir, int conditionSize = 0) {
  std::ifstream in(fs::path(dir) / "dataset.bin", std::ios::binary);
  std::int64_t header[2] = {0, 0};
  in.read(reinterpret_cast<char*>(header), sizeof header);
  StoredSamples d;
  d.inputSize = static_cast<int>(header[0]);
  d.count = header[1];
  d.sStar.resize(d.count * (conditionSize > 0 ? conditionSize : d.inputSize));
  d.s.resize(d.count * d.inputSize);
  d.v.resize(d.count * 6);
  for (auto* part : {&d.sStar, &d.s, &d.v})
    in.read(reinterpret_cast<char*>(part->data()), part->size() * sizeof(float));
  return d;
}

TEST(ControllerTrainer, KeypointNoiseReachesWhatTheLearnerReadsNotTheTeachersLabels) {
  auto firstEpoch = [](const std::string& name, double noisePx) {
    ControllerTrainConfig c = tinySchedule(name, Architecture::Hpn);
    c.epochs = 1;
    c.batchesPerEpoch = 0;
    c.keypointNoisePx = noisePx;
    trainController(c, {}, nullptr);
    return c.outDir;
  };
  const std::string cleanDir = firstEpoch("noise_clean", 0.0), noisyDir = firstEpoch("noise_2px", 2.0);
  const StoredSamples clean = readDataset(cleanDir), noisy = readDataset(noisyDir);
  ASSERT_EQ(clean.count, 600);
  ASSERT_EQ(noisy.count, 600);
  // The first epoch is the teacher's alone, and its first episode starts at the
  // same pose in both runs: the same state, the same label, read through noise.
  const double fx = CameraModel::defaultCamera().fx;
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(noisy.v[i], clean.v[i], 1e-6) << "label component " << i;
  double squared = 0.0;
  for (int i = 0; i < clean.inputSize; ++i) squared += std::pow((noisy.s[i] - clean.s[i]) * fx, 2);
  const double rmsPx = std::sqrt(squared / clean.inputSize);
  EXPECT_GT(rmsPx, 0.5);
  EXPECT_LT(rmsPx, 6.0);
  bool desiredMoved = false;
  for (int i = 0; i < clean.inputSize; ++i) desiredMoved |= std::abs(noisy.sStar[i] - clean.sStar[i]) * fx > 0.1;
  EXPECT_TRUE(desiredMoved) << "s* was read without noise";
  // The model says how it was trained, and its validation ran under the same noise.
  const ModelFile best = ModelFile::load((fs::path(noisyDir) / "best.hsm").string());
  EXPECT_EQ(best.metadata["training"]["keypoint_noise_px"], 2.0);
  EXPECT_EQ(best.metadata["metrics"]["validation"]["noise_px"], 2.0);
}

TEST(ControllerTrainer, StoppedRunResumesFromItsCheckpoint) {
  ControllerTrainConfig c = tinySchedule("resume", Architecture::Fcn);
  c.epochs = 4;
  int calls = 0;
  const ControllerTrainResult first = trainController(
      c, [&](const EpochLog&) { return ++calls < 2; }, nullptr);
  EXPECT_TRUE(first.stopped);
  EXPECT_EQ(first.epochsDone, 2);
  EXPECT_EQ(readLog(c.outDir).size(), 2u);
  const ModelFile last = ModelFile::load((fs::path(c.outDir) / "last.hsm").string());

  c.resume = true;
  std::vector<int> epochs;
  const ControllerTrainResult second = trainController(
      c,
      [&](const EpochLog& e) {
        epochs.push_back(e.epoch);
        return true;
      },
      nullptr);
  EXPECT_FALSE(second.stopped);
  EXPECT_EQ(second.epochsDone, 4);
  EXPECT_EQ(epochs, (std::vector<int>{3, 4}));
  const auto log = readLog(c.outDir);
  ASSERT_EQ(log.size(), 4u);
  // The aggregate carried over: two more epochs of data on top of the first two.
  EXPECT_EQ(log[3]["dataset_size"], 4 * 600);
  EXPECT_NE(ModelFile::load((fs::path(c.outDir) / "last.hsm").string()).tensors[0].values, last.tensors[0].values);
}

TEST(ControllerTrainer, StopFlagEndsTheEpochAndKeepsTheBestModel) {
  ControllerTrainConfig c = tinySchedule("stopflag", Architecture::Fcn);
  std::atomic<bool> stop{false};
  const ControllerTrainResult r = trainController(
      c,
      [&](const EpochLog& e) {
        if (e.epoch == 2) stop = true;  // polled in the next epoch's collection and between its batches
        return true;
      },
      &stop);
  EXPECT_TRUE(r.stopped);
  EXPECT_EQ(r.epochsDone, 2);
  EXPECT_TRUE(fs::exists(fs::path(c.outDir) / "best.hsm"));
  const auto state = JsonDocument::load((fs::path(c.outDir) / "state.json").string()).root().raw();
  EXPECT_EQ(state["epochs_done"], 2);
}

ControllerTrainConfig tinyAnyObjectSchedule(const std::string& name) {
  ControllerTrainConfig c = tinySchedule(name, Architecture::ObjectHpn);
  c.proceduralObjects = true;
  c.object = ObjectModel();  // not read
  c.epochs = 2;
  c.evalEvery = 1;
  c.evalTrials = 4;
  return c;
}

TEST(ControllerTrainer, AnyObjectRunServoesANewProceduralObjectEveryEpisode) {
  ControllerTrainConfig c = tinyAnyObjectSchedule("any_object");
  c.epochs = 1;
  const ControllerTrainResult r = trainController(c, {}, nullptr);
  ASSERT_EQ(r.epochsDone, 1);
  const ArchitectureSpec spec{Architecture::ObjectHpn, kObjectKeypointSlots};
  const StoredSamples d = readDataset(c.outDir, spec.conditionSize());
  ASSERT_EQ(d.count, 600);
  ASSERT_EQ(d.inputSize, 2 * kObjectKeypointSlots);
  // Each sample's condition holds its episode's object, as its desired camera sees it: the first
  // episode's is object 2100000's.
  const ObjectModel first = proceduralObject(c.trainObjectSeed);
  const Pose oMd = EpisodeSampler(first, c.camera, c.protocol, c.seed).episode(0).oMd;
  // The condition's blocks: padded s*, then X, Y, Z per slot, then the mask flags.
  constexpr int kPoints = 2 * kObjectKeypointSlots, kMask = 5 * kObjectKeypointSlots;
  for (std::size_t k = 0; k < first.size(); ++k) {
    const Eigen::Vector3d point = (oMd.inverse() * first.keypoints[k].position) * kObjectPointScale;
    for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(d.sStar[kPoints + 3 * k + axis], point(axis), 1e-4) << k;
    EXPECT_EQ(d.sStar[kMask + k], 1.0f) << k;
  }
  // The keypoint count varies from episode to episode, and an empty slot reads zeros in s* and s.
  std::set<int> counts;
  for (long i = 0; i < d.count; ++i) {
    const float* condition = &d.sStar[i * spec.conditionSize()];
    const float* current = &d.s[i * spec.inputSize()];
    int filled = 0;
    for (int k = 0; k < kObjectKeypointSlots; ++k) {
      if (condition[kMask + k] == 1.0f) {
        ++filled;
        continue;
      }
      ASSERT_EQ(condition[kMask + k], 0.0f) << i << " " << k;
      for (int j = 0; j < 2; ++j) ASSERT_EQ(condition[2 * k + j], 0.0f) << i << " " << k;
      for (int j = 0; j < 3; ++j) ASSERT_EQ(condition[kPoints + 3 * k + j], 0.0f) << i << " " << k;
      ASSERT_EQ(current[2 * k], 0.0f);
      ASSERT_EQ(current[2 * k + 1], 0.0f);
    }
    counts.insert(filled);
  }
  EXPECT_GE(counts.size(), 2u);
  // The model says it was made for a family, not one object, and servoes any object of up to 8 keypoints.
  const ModelFile best = ModelFile::load(r.bestModelPath);
  EXPECT_TRUE(best.metadata["object"].contains("procedural"));
  EXPECT_TRUE(best.metadata["keypoint_names"].empty());
  EXPECT_EQ(best.metadata["training"]["procedural_objects"]["train_object_seed"], c.trainObjectSeed);
  EXPECT_EQ(best.metadata["metrics"]["validation"]["trials"], 4);
  const ObjectModel horse = ObjectModel::loadByNameOrPath("toy_horse");
  EXPECT_NO_THROW(NeuralNetwork::fromModel(best, &horse));
}

TEST(ControllerTrainer, AnyObjectRunResumes) {
  ControllerTrainConfig c = tinyAnyObjectSchedule("any_object_resume");
  const ControllerTrainResult first = trainController(
      c, [](const EpochLog&) { return false; }, nullptr);
  ASSERT_EQ(first.epochsDone, 1);
  c.resume = true;
  const ControllerTrainResult second = trainController(c, {}, nullptr);
  EXPECT_EQ(second.epochsDone, 2);
  EXPECT_EQ(readLog(c.outDir).back()["dataset_size"], 2 * 600);
}

TEST(ControllerTrainer, AnyObjectRefusesWhatCannotWork) {
  ControllerTrainConfig hpn = tinyAnyObjectSchedule("any_object_hpn");
  hpn.architecture = Architecture::Hpn;  // reads no object: one model could not tell them apart
  EXPECT_THROW(trainController(hpn, {}, nullptr), InputError);
  ControllerTrainConfig overlap = tinyAnyObjectSchedule("any_object_overlap");
  overlap.validationObjectSeed = overlap.trainObjectSeed - 2;  // 4 validation objects, two of them trained on
  EXPECT_THROW(trainController(overlap, {}, nullptr), InputError);
}

}  // namespace
}  // namespace hyperservo
