// run_index.cpp: a folder's training runs, newest first, summarised from their
// config, state and metrics; unreadable runs listed with their problem.
#include "train/run_index.h"

#include "scratch_folder.h"

#include <gtest/gtest.h>

#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

void write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

TEST(RunIndex, RunsNewestFirstWithTheirBestFigures) {
  const fs::path dir = test_support::scratchFolder("run_index");
  write(dir / "20261201-1000/config.json", R"({"architecture": "hpn", "teacher": "pbvs", "epochs": 10})");
  write(dir / "20261201-1000/state.json", R"({"epochs_done": 4})");
  write(dir / "20261201-1000/metrics.json",
        R"({"validation": {"success_rate": 0.9, "ts_mean": null}, "epoch": 3, "wall_seconds": 12.5})");
  write(dir / "20261201-1000/best.hsm", "");
  write(dir / "20261202-0900/config.json", R"({"backbone": "light", "epochs": 60})");
  write(dir / "20261202-0900/metrics.json", R"({"validation_error_px": 2.5, "epoch": 40})");
  write(dir / "20261203-0800/config.json", R"({"observer_model": "o.hsm", "epochs": 5})");
  write(dir / "20261203-0800/best_controller.hsm", "");
  write(dir / "not-a-run/notes.txt", "");
  write(dir / "20261204-0700/config.json", "{ not json");

  const std::vector<RunInfo> runs = listRuns(dir.string());
  ASSERT_EQ(runs.size(), 4u);
  EXPECT_EQ(runs[0].name, "20261204-0700");
  EXPECT_FALSE(runs[0].problem.empty());
  EXPECT_EQ(runs[1].architecture, "e2e");
  EXPECT_EQ(runs[1].bestModel, (dir / "20261203-0800/best_controller.hsm").string());
  EXPECT_EQ(runs[2].architecture, "light");
  EXPECT_DOUBLE_EQ(*runs[2].bestValidationErrorPx, 2.5);
  const RunInfo& controller = runs[3];
  EXPECT_EQ(controller.architecture, "hpn");
  EXPECT_EQ(controller.teacher, "pbvs");
  EXPECT_EQ(controller.epochsPlanned, 10);
  EXPECT_EQ(controller.epochsDone, 4);
  EXPECT_DOUBLE_EQ(*controller.bestSuccessRate, 0.9);
  EXPECT_DOUBLE_EQ(*controller.bestTsMean, 0.0);  // null: no episode succeeded
  EXPECT_EQ(*controller.bestEpoch, 3);
  EXPECT_DOUBLE_EQ(*controller.wallSeconds, 12.5);
  EXPECT_TRUE(controller.problem.empty());
  EXPECT_TRUE(listRuns((dir / "missing").string()).empty());
}

}  // namespace
}  // namespace hyperservo
