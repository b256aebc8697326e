// `hyperservo train controller`, `info`, `eval --model` and `bench` as a user runs them.
#include "cli_runner.h"
#include "scratch_folder.h"
#include "util/build_info.h"
#include "util/json_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <sys/wait.h>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;
using hyperservo::cli_test::CommandResult;
using hyperservo::cli_test::expectRefused;
using hyperservo::cli_test::hyperservo;
using hyperservo::cli_test::readFile;

const char* kTiny =
    " --epochs 2 --steps-per-epoch 400 --batches 10 --batch-size 64 --eval-every 1 --eval-trials 3 --threads 1";

class TrainedModel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // ctest runs each test in its own process, possibly in parallel: one folder each.
    run_ = test_support::scratchFolder("hyperservo_cli_train_hpn");
    const CommandResult r = hyperservo("train controller --arch hpn --object apriltag" + std::string(kTiny) +
                                       " --progress jsonl --out " + run_.string());
    ASSERT_EQ(r.exitCode, 0) << r.err;
    lastLine_ = r.out.substr(r.out.rfind('\n', r.out.size() - 2) + 1);
  }
  static fs::path run_;
  static std::string lastLine_;
};
fs::path TrainedModel::run_;
std::string TrainedModel::lastLine_;

TEST_F(TrainedModel, TrainingStreamsJsonLinesAndWritesTheRunFolder) {
  const auto done = nlohmann::json::parse(lastLine_);
  EXPECT_EQ(done["event"], "done");
  EXPECT_EQ(done["epochs_done"], 2);
  for (const char* f : {"config.json", "log.jsonl", "metrics.json", "best.hsm"}) EXPECT_TRUE(fs::exists(run_ / f)) << f;
  const auto config = JsonDocument::load((run_ / "config.json").string()).root().raw();
  EXPECT_EQ(config["epochs"], 2);
  EXPECT_EQ(config["teacher"], "pbvs");
  // The build that trained it, in the run folder and in the model.
  EXPECT_EQ(config["hyperservo"]["version"], std::string(projectVersion()));
  EXPECT_EQ(config["hyperservo"]["commit"], std::string(sourceCommit()));
  const CommandResult info = hyperservo("info " + (run_ / "best.hsm").string());
  EXPECT_NE(info.out.find("built by       trained by hyperservo " + std::string(projectVersion()) + " (commit " +
                          sourceCommit()),
            std::string::npos)
      << info.out;
}

// Off a terminal (a log file, nohup, a scheduler) progress is plain lines:
// one at once, the phase inside the epoch, and every epoch's loss.
TEST(TrainCommand, ProgressOffATerminalIsPlainLinesWithEveryEpochsLoss) {
  const fs::path run = test_support::scratchFolder("hyperservo_cli_train_progress");
  const CommandResult r = hyperservo(
      "train controller --arch fcn --object apriltag --epochs 3 --steps-per-epoch 400 --batches 10 "
      "--batch-size 64 --eval-every 2 --eval-trials 3 --threads 1 --out " +
      run.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << "no carriage returns in a log";
  EXPECT_NE(r.err.find("train fcn "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("| epoch 1/3 collect "), std::string::npos) << r.err;  // the first line, inside epoch 1
  for (const char* epoch : {"epoch 1/3  loss ", "epoch 2/3  loss ", "epoch 3/3  loss "}) {
    EXPECT_NE(r.err.find(epoch), std::string::npos) << epoch << " missing from\n" << r.err;
  }
  EXPECT_NE(r.err.find("epoch 2/3  loss"), std::string::npos);
  EXPECT_NE(r.err.find("validation SR"), std::string::npos);  // epochs 2 and 3 validate
}

TEST_F(TrainedModel, InfoPrintsArchitectureCountsAndProvenance) {
  const CommandResult r = hyperservo("info " + (run_ / "best.hsm").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("HPN-NC"), std::string::npos);
  EXPECT_NE(r.out.find("532486 trainable, 69638 in the servo loop"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("corner_1 corner_2 corner_3 corner_4"), std::string::npos);
  EXPECT_NE(r.out.find("hyperservo train controller --arch hpn"), std::string::npos);
  EXPECT_NE(r.out.find("normalized image coordinates"), std::string::npos);
}

TEST_F(TrainedModel, EvalRunsTheModelOnTheFoundationsEpisodes) {
  const fs::path dir = fs::temp_directory_path() / "hyperservo_cli_eval_hpn";
  const CommandResult r =
      hyperservo("eval --controller hpn --model " + (run_ / "best.hsm").string() + " --trials 3 --out " + dir.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto summary = JsonDocument::load((dir / "summary.json").string()).root().raw();
  EXPECT_EQ(summary["controller"], "hpn");
  EXPECT_GT(summary["inference_us_mean"].get<double>(), 0.0);
}

TEST_F(TrainedModel, ModelsAreCheckedAgainstControllerAndObject) {
  const std::string model = (run_ / "best.hsm").string();
  expectRefused({
      {"eval --controller fcn --model " + model + " --trials 1 --out /tmp/x", "is a hpn controller, not fcn"},
      {"eval --controller hpn --object charging_port --model " + model + " --trials 1 --out /tmp/x",
       "model has 4 keypoints but object \"charging_port\" has 5"},
      {"eval --controller hpn --trials 1 --out /tmp/x", "needs a model file"},
      {"eval --controller pbvs --model " + model + " --trials 1 --out /tmp/x", "takes no model"},
  });
  // A truncated copy of the model is refused, not crashed on.
  const fs::path cut = fs::temp_directory_path() / "hyperservo_cut.hsm";
  const std::string bytes = readFile(model);
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  const CommandResult r = hyperservo("eval --controller hpn --model " + cut.string() + " --trials 1 --out /tmp/x");
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find(cut.string()), std::string::npos) << r.err;
}

TEST_F(TrainedModel, BenchWritesTheTableForClassicalAndNeuralControllers) {
  const fs::path models = test_support::scratchFolder("hyperservo_cli_bench_models");
  fs::create_directories(models);
  fs::copy_file(run_ / "best.hsm", models / "apriltag_hpn.hsm");
  // The shipped folder holds the observer too; bench leaves it out.
  fs::copy_file(std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_observer.hsm", models / "apriltag_observer.hsm");
  const fs::path out = fs::temp_directory_path() / "hyperservo_cli_bench";
  const CommandResult r = hyperservo("bench --object apriltag --trials 4 --seed 2 --models " + models.string() +
                                     " --progress none --out " + out.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string table = readFile(out / "table.md");
  for (const char* row :
       {"| pbvs |", "| pbvs-centroid |", "| ibvs-current |", "| ibvs-desired |", "| ibvs-mean |", "| pbvs-pnp |",
        "| pbvs-scaled |", "| pbvs-centroid-scaled |", "| HPN-NC (apriltag_hpn.hsm) |"}) {
    EXPECT_NE(table.find(row), std::string::npos) << row << "\n" << table;
  }
  EXPECT_NE(table.find("69638 (532486)"), std::string::npos) << table;
  const auto rows = JsonDocument::load((out / "table.json").string()).root().raw();
  ASSERT_EQ(rows.size(), 9u);
  for (const auto& row : rows) {
    EXPECT_EQ(row["trials"], 4);
    EXPECT_EQ(row["seed"], 2);
    EXPECT_TRUE(row.contains("success_rate"));
  }
}

const std::string kModels = std::string(HYPERSERVO_RESOURCES) + "/models";

TEST(TrainCommand, FineTuningKeepsTheTeacherAndLossTheModelLearntFrom) {
  // The shipped HPN-NC learnt from pbvs-centroid-scaled with the relative loss.
  const std::string init = " --init " + kModels +
                           "/apriltag_hpn.hsm --object apriltag --epochs 1 --steps-per-epoch 200"
                           " --batches 2 --batch-size 32 --eval-trials 2 --threads 1 --progress none --out ";
  const fs::path kept = test_support::scratchFolder("hyperservo_cli_finetune_kept");
  CommandResult r = hyperservo("train controller" + init + kept.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  auto config = JsonDocument::load((kept / "config.json").string()).root().raw();
  EXPECT_EQ(config["teacher"], "pbvs-centroid-scaled");
  EXPECT_EQ(config["loss"], "relative");
  const fs::path told = test_support::scratchFolder("hyperservo_cli_finetune_told");
  r = hyperservo("train controller" + init + told.string() + " --teacher pbvs --loss mse");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  config = JsonDocument::load((told / "config.json").string()).root().raw();
  EXPECT_EQ(config["teacher"], "pbvs");
  EXPECT_EQ(config["loss"], "mse");
}

TEST(TrainCommand, BadFlagsAreRefused) {
  expectRefused({
      {"train controller --arch resnet --out /tmp/x", "unknown architecture \"resnet\""},
      {"train controller --teacher ibvs --epochs 1 --out /tmp/hyperservo_bad_teacher",
       "--teacher: expected a classical controller"},
      {"train controller --loss huber --epochs 1 --out /tmp/hyperservo_bad_loss",
       "--loss: huber not in {mse,relative}"},
      {"train e2e --out /tmp/x", "--controller-model is required"},
      {"train walk --out /tmp/x", "expected \"train controller\", \"train observer\" or \"train e2e\""},
      {"train e2e --controller-model /nonexistent.hsm --observer-model /nonexistent2.hsm --dataset /nonexistent.json "
       "--out /tmp/x",
       "/nonexistent.hsm"},
      {"train e2e --controller-model a --observer-model b --dataset c --robot kuka --out /tmp/x",
       "--robot: expected sim, ur5-sim or ur://"},
      {"train e2e --controller-model " + kModels + "/apriltag_hpn.hsm --observer-model " + kModels +
           "/apriltag_observer.hsm --dataset c --teacher ibvs --out /tmp/x",
       "--teacher: expected a classical controller"},
      {"train observer --out /tmp/x", "--dataset is required"},
      {"train observer --dataset /nonexistent/annotations.json --out /tmp/x", "/nonexistent/annotations.json"},
      {"train observer --dataset a.json --backbone vgg --out /tmp/x", "--backbone: vgg not in {light,resnet18}"},
      {"train observer --dataset a.json --stride 16 --out /tmp/x",
       "--stride: the light backbone has heatmaps at stride 4 or 8, not 16"},
      {"train observer --dataset a.json --backbone resnet18 --stride 4 --out /tmp/x",
       "--stride: the resnet18 backbone has heatmaps at stride 8, not 4"},
      {"train observer --dataset a.json --augment-turns 1.5 --out /tmp/x", "--augment-turns: Value 1.5 not in range"},
      {"train observer --dataset a.json --background-photos /nonexistent --out /tmp/x",
       "--background-photos /nonexistent: not a folder"},
      {"train controller --resume --out /tmp/hyperservo_nothing_to_resume", "nothing to resume"},
  });
}

}  // namespace
}  // namespace hyperservo
