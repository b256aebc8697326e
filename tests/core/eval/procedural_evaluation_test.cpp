// procedural_evaluation.cpp: a controller built for each procedural object,
// the same episodes of each object whatever the threads, the families' split,
// and the run folder it writes.
#include "eval/procedural_evaluation.h"

#include "util/errors.h"
#include "util/json_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

ProceduralEvalRequest smallFamily(const std::string& controller) {
  ProceduralEvalRequest request;
  request.firstObjectSeed = 1500000;  // development objects
  request.objects = 6;
  request.episodesPerObject = 2;
  request.camera = CameraModel::defaultCamera();
  request.protocol = ProtocolConfig::simulation();
  request.controllerName = controller;
  request.seed = 3;
  return request;
}

TEST(ProceduralEvaluation, EachObjectGetsItsOwnControllerAndTheTeacherReachesEveryGoal) {
  const ProceduralEvalRequest request = smallFamily("pbvs-centroid-scaled");
  std::vector<std::string> built;
  const ProceduralEvalOutcome outcome =
      evaluateProceduralObjects(request,
                                [&](const ObjectModel& object) {
                                  built.push_back(object.name);
                                  return makeController("pbvs-centroid-scaled", {request.camera, object, 0.4});
                                },
                                {});
  ASSERT_EQ(built.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(built[i], "procedural_" + std::to_string(1500000 + i));
  ASSERT_EQ(outcome.episodes.size(), 12u);
  for (std::size_t i = 0; i < outcome.episodes.size(); ++i) {
    const ProceduralEpisode& episode = outcome.episodes[i];
    const ObjectModel object = proceduralObject(episode.objectSeed);
    EXPECT_EQ(episode.objectSeed, 1500000 + i / 2) << i;
    EXPECT_EQ(episode.result.index, static_cast<int>(i)) << i;  // object i / 2's episodes 2 (i / 2) and 2 (i / 2) + 1
    EXPECT_EQ(episode.keypoints, static_cast<int>(object.size())) << i;
    EXPECT_EQ(episode.onTable, liesFlatOnTable(object)) << i;
    // The episode's poses are that object's sampler's.
    const EpisodeSampler sampler(object, request.camera, request.protocol, request.seed);
    EXPECT_TRUE(episode.result.oMc0.isApprox(sampler.episode(episode.result.index).oMc0)) << i;
  }
  EXPECT_EQ(outcome.all.trials, 12);
  EXPECT_EQ(outcome.all.successRate, 1.0);  // PBVS with the true pose on the keypoint centroid
  EXPECT_EQ(outcome.onTable.trials + outcome.raised.trials, 12);
  EXPECT_EQ(outcome.onTable.successes + outcome.raised.successes, outcome.all.successes);
}

TEST(ProceduralEvaluation, ThreadsChangeNothingButTheTime) {
  ProceduralEvalRequest request = smallFamily("ibvs-mean");
  auto make = [&](const ObjectModel& object) { return makeController("ibvs-mean", {request.camera, object, 0.4}); };
  const ProceduralEvalOutcome one = evaluateProceduralObjects(request, make, {});
  request.jobs = 3;
  const ProceduralEvalOutcome three = evaluateProceduralObjects(request, make, {});
  ASSERT_EQ(one.episodes.size(), three.episodes.size());
  for (std::size_t i = 0; i < one.episodes.size(); ++i) {
    EXPECT_EQ(one.episodes[i].objectSeed, three.episodes[i].objectSeed);
    EXPECT_EQ(one.episodes[i].result.steps, three.episodes[i].result.steps) << i;
    EXPECT_EQ(one.episodes[i].result.teCm, three.episodes[i].result.teCm) << i;
  }
}

TEST(ProceduralEvaluation, BadRequestsNameWhatIsWrong) {
  ProceduralEvalRequest request = smallFamily("pbvs");
  auto make = [&](const ObjectModel& object) { return makeController("pbvs", {request.camera, object, 0.4}); };
  request.objects = 0;
  EXPECT_THROW(evaluateProceduralObjects(request, make, {}), InputError);
  request.objects = 2;
  request.episodesPerObject = 0;
  EXPECT_THROW(evaluateProceduralObjects(request, make, {}), InputError);
}

TEST(ProceduralEvaluation, CancellingKeepsTheEpisodesRunAndTheFolderHoldsThem) {
  const ProceduralEvalRequest request = smallFamily("pbvs");
  auto make = [&](const ObjectModel& object) { return makeController("pbvs", {request.camera, object, 0.4}); };
  const ProceduralEvalOutcome outcome =
      evaluateProceduralObjects(request, make, [](const EvalProgress& progress) { return progress.done < 5; });
  EXPECT_TRUE(outcome.cancelled);
  ASSERT_EQ(outcome.episodes.size(), 5u);
  const fs::path dir = fs::temp_directory_path() / "hyperservo_procedural_eval";
  fs::remove_all(dir);
  writeProceduralEvalOutputs(outcome, request, dir.string());
  const auto summary = JsonDocument::load((dir / "summary.json").string()).root().raw();
  EXPECT_EQ(summary["all"]["trials"], 5);
  EXPECT_EQ(summary["objects"]["first_seed"], 1500000);
  EXPECT_EQ(summary["on_table"]["trials"].get<int>() + summary["raised"]["trials"].get<int>(), 5);
  std::ifstream lines(dir / "episodes.jsonl");
  std::string line;
  std::set<std::uint64_t> seeds;
  int count = 0;
  while (std::getline(lines, line)) {
    seeds.insert(nlohmann::json::parse(line)["object_seed"].get<std::uint64_t>());
    ++count;
  }
  EXPECT_EQ(count, 5);
  EXPECT_EQ(seeds, (std::set<std::uint64_t>{1500000, 1500001, 1500002}));
  EXPECT_TRUE(fs::exists(dir / "protocol.json"));
}

TEST(ProceduralEvaluation, FlatMeansEveryKeypointOnTheTable) {
  ObjectModel object = proceduralObject(1500000);
  for (Keypoint& keypoint : object.keypoints) keypoint.position.z() = 0.0;
  EXPECT_TRUE(liesFlatOnTable(object));
  object.keypoints.back().position.z() = 0.002;
  EXPECT_FALSE(liesFlatOnTable(object));
}

}  // namespace
}  // namespace hyperservo
