// `hyperservo merge`: eval, bench and render runs split with --shard I/N and
// joined again give the files the unsharded run writes; --jobs gives the
// one-thread run's episodes.
#include "cli_runner.h"
#include "scratch_folder.h"
#include "util/json_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;
using hyperservo::cli_test::CommandResult;
using hyperservo::cli_test::expectRefused;
using hyperservo::cli_test::hyperservo;
using hyperservo::cli_test::readFile;

fs::path scratch(const std::string& name) { return test_support::scratchFolder("hyperservo_merge_" + name); }

// summary.json without the fields that time the run (wall and inference time).
nlohmann::json untimedSummary(const fs::path& file) {
  nlohmann::json j = JsonDocument::load(file.string()).root().raw();
  j.erase("wall_seconds");
  j.erase("inference_us_mean");
  return j;
}

// `run` once whole into dir/whole and as `shards` shards into dir/s0, dir/s1, ...
void runWholeAndShards(const std::string& run, const fs::path& dir, int shards) {
  const CommandResult whole = hyperservo(run + " --out " + (dir / "whole").string());
  ASSERT_EQ(whole.exitCode, 0) << whole.err;
  for (int i = 0; i < shards; ++i) {
    const CommandResult shard = hyperservo(run + " --shard " + std::to_string(i) + "/" + std::to_string(shards) +
                                           " --out " + (dir / ("s" + std::to_string(i))).string());
    ASSERT_EQ(shard.exitCode, 0) << shard.err;
  }
}

// `hyperservo merge` of the shard folders `names` (in that order) into dir/merged.
CommandResult mergeInto(const fs::path& dir, const std::vector<std::string>& names) {
  std::string args = "merge";
  for (const std::string& name : names) args += " " + (dir / name).string();
  return hyperservo(args + " --out " + (dir / "merged").string());
}

void expectSameEvalRun(const fs::path& whole, const fs::path& merged) {
  EXPECT_EQ(readFile(merged / "episodes.jsonl"), readFile(whole / "episodes.jsonl"));
  EXPECT_EQ(readFile(merged / "protocol.json"), readFile(whole / "protocol.json"));
  EXPECT_EQ(untimedSummary(merged / "summary.json"), untimedSummary(whole / "summary.json"));
  if (fs::is_directory(whole / "trajectories")) {
    int files = 0;
    for (const auto& e : fs::directory_iterator(whole / "trajectories")) {
      ++files;
      EXPECT_EQ(readFile(merged / "trajectories" / e.path().filename()), readFile(e.path())) << e.path();
    }
    EXPECT_GT(files, 0);
  }
}

TEST(MergeCommand, EvalShardsJoinIntoTheUnshardedRunsFiles) {
  const fs::path dir = scratch("eval");
  const std::string run =
      "eval --object apriltag --controller pbvs-pnp --noise-px 1 --trials 11 --seed 5 --trajectories --progress none";
  runWholeAndShards(run, dir, 3);
  for (int i = 0; i < 3; ++i) {
    const auto summary = JsonDocument::load((dir / ("s" + std::to_string(i)) / "summary.json").string()).root().raw();
    EXPECT_EQ(summary["shard"], std::to_string(i) + "/3");
    EXPECT_EQ(summary["run_episodes"], 11);
  }
  // Blocks of 3, 4 and 4 episodes, given out of order.
  const CommandResult merged = mergeInto(dir, {"s2", "s0", "s1"});
  ASSERT_EQ(merged.exitCode, 0) << merged.err;
  EXPECT_NE(merged.out.find("| pbvs-pnp | "), std::string::npos) << merged.out;
  expectSameEvalRun(dir / "whole", dir / "merged");

  // Not the shards of one run: one missing, one given twice, another seed's.
  ASSERT_EQ(hyperservo("eval --object apriltag --controller pbvs-pnp --noise-px 1 --trials 11 --seed 6 --progress none "
                       "--shard 1/3 --out " +
                       (dir / "other").string())
                .exitCode,
            0);
  expectRefused({{"merge " + (dir / "s0").string() + " " + (dir / "s1").string() + " --out " + (dir / "bad").string(),
                  "shard 2/3 is missing"},
                 {"merge " + (dir / "s0").string() + " " + (dir / "s1").string() + " " + (dir / "s1").string() +
                      " --out " + (dir / "bad").string(),
                  "shard 1/3 given twice"},
                 {"merge " + (dir / "s0").string() + " " + (dir / "other").string() + " " + (dir / "s2").string() +
                      " --out " + (dir / "bad").string(),
                  "seed"},
                 {"merge " + dir.string() + " --out " + (dir / "bad").string(), "neither an eval or bench run"},
                 {run + " --shard 3/3 --out " + (dir / "bad").string(), "--shard: expected I/N"},
                 {run + " --shard 1 --out " + (dir / "bad").string(), "--shard: expected I/N"}});
  EXPECT_FALSE(fs::exists(dir / "bad" / "summary.json"));
}

TEST(MergeCommand, ImagesInTheLoopShardedAndOnTwoThreadsGiveTheSameEpisodes) {
  // The AprilTag observer on rendered lab scenes: every episode renders and observes each step.
  const fs::path dir = scratch("images");
  const std::string run =
      "eval --object apriltag --controller pbvs-pnp --observer apriltag --scene lab --register-desired "
      "--protocol real --trials 4 --seed 9 --progress none";
  runWholeAndShards(run, dir, 2);
  const CommandResult jobs = hyperservo(run + " --jobs 2 --out " + (dir / "jobs2").string());
  ASSERT_EQ(jobs.exitCode, 0) << jobs.err;
  EXPECT_EQ(readFile(dir / "jobs2" / "episodes.jsonl"), readFile(dir / "whole" / "episodes.jsonl"));
  EXPECT_EQ(untimedSummary(dir / "jobs2" / "summary.json"), untimedSummary(dir / "whole" / "summary.json"));
  const CommandResult merged = mergeInto(dir, {"s0", "s1"});
  ASSERT_EQ(merged.exitCode, 0) << merged.err;
  expectSameEvalRun(dir / "whole", dir / "merged");
  const auto summary = JsonDocument::load((dir / "merged" / "summary.json").string()).root().raw();
  EXPECT_GT(summary["observed_frames"].get<long>(), 100);
}

TEST(MergeCommand, BenchShardsJoinIntoTheUnshardedTable) {
  const fs::path dir = scratch("bench");
  const std::string run = "bench --object apriltag --trials 5 --seed 2 --progress none";
  runWholeAndShards(run, dir, 2);
  const CommandResult merged = mergeInto(dir, {"s0", "s1"});
  ASSERT_EQ(merged.exitCode, 0) << merged.err;
  // The table without its inference column (timed), row by row.
  auto untimedTable = [](const std::string& text) {
    std::string out;
    std::size_t start = 0;
    while (start < text.size()) {
      std::size_t end = text.find('\n', start);
      if (end == std::string::npos) end = text.size();
      std::string line = text.substr(start, end - start);
      if (line.rfind("| ", 0) == 0 && line.find("---") == std::string::npos)
        line = line.substr(0, line.rfind('|', line.size() - 2));
      out += line + "\n";
      start = end + 1;
    }
    return out;
  };
  EXPECT_EQ(untimedTable(readFile(dir / "merged" / "table.md")), untimedTable(readFile(dir / "whole" / "table.md")));
  const auto rows = JsonDocument::load((dir / "whole" / "table.json").string()).root().raw();
  ASSERT_GT(rows.size(), 3u);
  for (const auto& row : rows)
    expectSameEvalRun(dir / "whole" / row["run"].get<std::string>(), dir / "merged" / row["run"].get<std::string>());
}

TEST(MergeCommand, RenderShardsJoinIntoTheUnshardedDataSet) {
  const fs::path dir = scratch("render");
  const std::string run = "render --object apriltag --count 5 --scene lab --seed 3 --progress none";
  runWholeAndShards(run, dir, 2);
  const CommandResult merged = mergeInto(dir, {"s1", "s0"});  // out of order
  ASSERT_EQ(merged.exitCode, 0) << merged.err;
  for (const char* file : {"annotations.json", "poses.jsonl", "camera.json"})
    EXPECT_EQ(readFile(dir / "merged" / file), readFile(dir / "whole" / file)) << file;
  int images = 0;
  for (const auto& e : fs::directory_iterator(dir / "whole" / "images")) {
    ++images;
    EXPECT_EQ(readFile(dir / "merged" / "images" / e.path().filename()), readFile(e.path())) << e.path();
  }
  EXPECT_EQ(images, 5);
  EXPECT_FALSE(fs::exists(dir / "merged" / "shard.json"));
  expectRefused({{"merge " + (dir / "s0").string() + " --out " + (dir / "bad").string(), "shard 1/2 is missing"}});
}

}  // namespace
}  // namespace hyperservo
