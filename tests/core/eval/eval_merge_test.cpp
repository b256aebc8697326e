// eval_merge.cpp: an evaluation run as shards joins into the unsharded run's
// episodes and figures; shards of different runs, a missing shard or an
// unfinished one are refused, and nothing is written then.
#include "eval/eval_merge.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "util/errors.h"

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

class EvalMerge : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("hyperservo_eval_merge_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }

  EvalRequest request(Shard shard) const {
    EvalRequest request;
    request.object = ObjectModel::loadByNameOrPath("apriltag");
    request.camera = CameraModel::defaultCamera();
    request.protocol = ProtocolConfig::simulation();
    request.controllerName = "pbvs";
    request.trials = 6;
    request.seed = 5;
    request.shard = shard;
    return request;
  }
  std::string run(Shard shard, const std::string& name) const {
    const EvalRequest eval = request(shard);
    const ControllerContext context{eval.camera, eval.object};
    const EvalOutcome outcome = evaluate(
        eval, [&] { return makeController("pbvs", context); }, [](const EvalProgress&) { return true; });
    const std::string dir = (root_ / name).string();
    writeEvalOutputs(outcome, eval, dir);
    return dir;
  }
  static std::string read(const fs::path& file) {
    std::ifstream in(file);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }
  fs::path root_;
};

TEST_F(EvalMerge, ShardsJoinIntoTheUnshardedRunsEpisodesAndFigures) {
  const std::string whole = run({}, "whole");
  const std::string first = run({0, 2}, "s0"), second = run({1, 2}, "s1");
  const EvalSummary merged = mergeEvalShards({second, first}, (root_ / "merged").string());
  EXPECT_EQ(read(root_ / "merged" / "episodes.jsonl"), read(fs::path(whole) / "episodes.jsonl"));
  EXPECT_EQ(merged.trials, 6);
  EXPECT_TRUE(merged.shard.whole());
  std::ifstream summary(fs::path(whole) / "summary.json");
  const nlohmann::json expected = nlohmann::json::parse(summary);
  EXPECT_DOUBLE_EQ(merged.successRate, expected.at("success_rate").get<double>());
  EXPECT_EQ(merged.successes, expected.at("successes").get<int>());
  EXPECT_TRUE(isEvalRunFolder((root_ / "merged").string()));
}

TEST_F(EvalMerge, AMissingShardIsRefusedAndNothingIsWritten) {
  const std::string first = run({0, 3}, "s0"), third = run({2, 3}, "s2");
  EXPECT_THROW(mergeEvalShards({first, third}, (root_ / "merged").string()), InputError);
  EXPECT_FALSE(fs::exists(root_ / "merged"));
}

TEST_F(EvalMerge, AnUnfinishedShardIsRefusedNamingItsFolder) {
  const std::string first = run({0, 2}, "s0");
  fs::create_directories(root_ / "s1");
  try {
    mergeEvalShards({first, (root_ / "s1").string()}, (root_ / "merged").string());
    FAIL() << "a folder without summary.json was merged";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find((root_ / "s1").string() + ": no summary.json"), std::string::npos)
        << error.what();
  }
  EXPECT_FALSE(isEvalRunFolder((root_ / "s1").string()));
}

}  // namespace
}  // namespace hyperservo
