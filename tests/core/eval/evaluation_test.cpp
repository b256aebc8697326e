// evaluation.cpp: SR, TS, RE and TE over successes only, the same episodes for
// every controller, chosen episodes, cancelling, and the run folder it writes.
#include "eval/evaluation.h"

#include "util/json_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

EpisodeResult episode(int index, EpisodeReason reason, int steps, double re, double te) {
  EpisodeResult e;
  e.index = index;
  e.reason = reason;
  e.success = reason == EpisodeReason::Converged || reason == EpisodeReason::PoseTolerance;
  e.steps = steps;
  e.reRad = re;
  e.teCm = te;
  e.controllerSeconds = 1e-6 * steps;
  e.controllerCalls = steps;
  return e;
}

EvalRequest request(const std::string& controller, int trials) {
  EvalRequest r;
  r.object = ObjectModel::loadByNameOrPath("apriltag");
  r.controllerName = controller;
  r.trials = trials;
  r.seed = 3;
  return r;
}

TEST(Evaluation, MetricsCountOnlySuccessfulTrials) {
  const std::vector<EpisodeResult> episodes{
      episode(0, EpisodeReason::Converged, 10, 0.01, 0.1),
      episode(1, EpisodeReason::Converged, 20, 0.02, 0.2),
      episode(2, EpisodeReason::PoseTolerance, 30, 0.03, 0.3),
      episode(3, EpisodeReason::OutOfFov, 5, 2.0, 20.0),
  };
  const EvalSummary s = summarize(episodes, request("pbvs", 4));
  EXPECT_EQ(s.trials, 4);
  EXPECT_EQ(s.successes, 3);
  EXPECT_DOUBLE_EQ(s.successRate, 0.75);
  EXPECT_DOUBLE_EQ(s.tsMean, 20.0);
  EXPECT_NEAR(s.tsStd, std::sqrt(200.0 / 3.0), 1e-12);  // population std
  EXPECT_NEAR(s.reMeanRad, 0.02, 1e-15);
  EXPECT_NEAR(s.teMeanCm, 0.2, 1e-15);
  EXPECT_EQ(s.failures.at("out_of_fov"), 1);
  EXPECT_EQ(s.failures.at("max_steps"), 0);
  EXPECT_EQ(s.failures.count("converged"), 0u);
  EXPECT_NEAR(s.inferenceUsMean, 1.0, 1e-9);
  EXPECT_EQ(s.tableRow(), "| pbvs | 75.0 | 20.00 ± 8.16 | 0.020 ± 0.008 | 0.200 ± 0.082 | 1.00 |");
}

TEST(Evaluation, WithoutASuccessTsReAndTeAreNoFigureAtAll) {
  // Episode 1 failed within δr and δt of the goal (out of steps): counted near the pose, not a success.
  const std::vector<EpisodeResult> episodes{episode(0, EpisodeReason::OutOfFov, 5, 2.0, 20.0),
                                            episode(1, EpisodeReason::MaxSteps, 600, 0.01, 0.5)};
  const EvalSummary s = summarize(episodes, request("fcn", 2));
  EXPECT_EQ(s.successes, 0);
  EXPECT_EQ(s.withinPoseTolerance, 1);
  const nlohmann::json j = s.toJson();
  for (const char* key : {"ts_mean", "ts_std", "re_mean_rad", "re_std_rad", "te_mean_cm", "te_std_cm"}) {
    EXPECT_TRUE(j.at(key).is_null()) << key;
  }
  EXPECT_EQ(j.at("success_rate"), 0.0);
  EXPECT_EQ(s.tableRow(), "| fcn | 0.0 | — | — | — | 1.00 |");
}

TEST(Evaluation, SameSeedSameEpisodesForEveryController) {
  EvalRequest pbvs = request("pbvs", 20), ibvs = request("ibvs-mean", 20);
  const ControllerContext context{pbvs.camera, pbvs.object, 0.4};
  const EvalOutcome a = evaluate(pbvs, [&] { return makeController("pbvs", context); }, {});
  const EvalOutcome b = evaluate(ibvs, [&] { return makeController("ibvs-mean", context); }, {});
  ASSERT_EQ(a.episodes.size(), 20u);
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(a.episodes[i].oMd.matrix(), b.episodes[i].oMd.matrix());
    EXPECT_EQ(a.episodes[i].oMc0.matrix(), b.episodes[i].oMc0.matrix());
  }
  // PBVS on the paper's protocol succeeds on most episodes.
  EXPECT_GE(a.summary.successes, 17);
}

TEST(Evaluation, ChosenEpisodesReplayTheirRunsInTheFullSeed) {
  // A failed episode replayed alone: the same poses, noise and outcome.
  EvalRequest all = request("pbvs", 8), chosen = request("pbvs", 2);
  all.noisePx = chosen.noisePx = 2.0;
  chosen.episodeIndices = {6, 1};
  const ControllerContext context{all.camera, all.object, 0.4};
  const EvalOutcome a = evaluate(all, [&] { return makeController("pbvs", context); }, {});
  const EvalOutcome b = evaluate(chosen, [&] { return makeController("pbvs", context); }, {});
  ASSERT_EQ(b.episodes.size(), 2u);
  EXPECT_EQ(b.summary.trials, 2);
  for (int n = 0; n < 2; ++n) {
    const EpisodeResult& replayed = b.episodes[n];
    const EpisodeResult& original = a.episodes[chosen.episodeIndices[n]];
    EXPECT_EQ(replayed.index, chosen.episodeIndices[n]);
    EXPECT_EQ(replayed.oMc0.matrix(), original.oMc0.matrix());
    EXPECT_EQ(replayed.steps, original.steps);
    EXPECT_EQ(replayed.reason, original.reason);
    EXPECT_EQ(replayed.oMcFinal.matrix(), original.oMcFinal.matrix());
  }
}

TEST(Evaluation, ProgressCanCancel) {
  EvalRequest r = request("pbvs", 50);
  const ControllerContext context{r.camera, r.object, 0.4};
  int calls = 0;
  const EvalOutcome out = evaluate(
      r, [&] { return makeController("pbvs", context); },
      [&](const EvalProgress& p) {
        ++calls;
        EXPECT_EQ(p.total, 50);
        EXPECT_GT(p.frames, p.done);  // each episode at least its first frame and a step
        return p.done < 5;
      });
  EXPECT_TRUE(out.cancelled);
  EXPECT_EQ(out.episodes.size(), 5u);
  EXPECT_EQ(out.summary.trials, 5);
  EXPECT_EQ(calls, 5);
}

TEST(Evaluation, WritesSummaryEpisodesAndTrajectories) {
  EvalRequest r = request("pbvs", 3);
  r.recordTrajectories = true;
  const ControllerContext context{r.camera, r.object, 0.4};
  const EvalOutcome out = evaluate(r, [&] { return makeController("pbvs", context); }, {});
  const auto dir = std::filesystem::temp_directory_path() / "hyperservo_eval_test";
  std::filesystem::remove_all(dir);
  writeEvalOutputs(out, r, dir.string());

  const auto summary = JsonDocument::load((dir / "summary.json").string()).root().raw();
  for (const char* key : {"controller", "object", "trials", "seed", "success_rate", "successes", "ts_mean", "ts_std",
                          "re_mean_rad", "re_std_rad", "te_mean_cm", "te_std_cm", "failures", "inference_us_mean"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  EXPECT_EQ(summary["trials"], 3);
  EXPECT_EQ(summary["seed"], 3);
  // The protocol is frozen beside the results.
  EXPECT_EQ(ProtocolConfig::load((dir / "protocol.json").string()).maxSteps, 600);

  std::ifstream episodes(dir / "episodes.jsonl");
  std::string line;
  int count = 0;
  while (std::getline(episodes, line)) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j["index"], count);
    for (const char* key : {"success", "reason", "steps", "re_rad", "te_cm", "oMd", "oMc0", "oMc_final"}) {
      EXPECT_TRUE(j.contains(key)) << key;
    }
    EXPECT_EQ(j["oMd"].size(), 16u);
    ++count;
  }
  EXPECT_EQ(count, 3);

  std::ifstream trajectory(dir / "trajectories" / "0002.jsonl");
  ASSERT_TRUE(trajectory.good());
  std::getline(trajectory, line);
  const auto step = nlohmann::json::parse(line);
  EXPECT_EQ(step["step"], 0);
  EXPECT_EQ(step["s"].size(), 8u);
  EXPECT_EQ(step["s_star"].size(), 8u);
  EXPECT_EQ(step["Z"].size(), 4u);
  EXPECT_EQ(step["Z_star"].size(), 4u);
  EXPECT_EQ(step["v"].size(), 6u);
  EXPECT_EQ(step["oMc"], nlohmann::json(poseToRowMajor(out.episodes[2].oMc0)));
  // No temporary files are left behind.
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    EXPECT_EQ(entry.path().string().find(".tmp"), std::string::npos) << entry.path();
  }
}

}  // namespace
}  // namespace hyperservo
