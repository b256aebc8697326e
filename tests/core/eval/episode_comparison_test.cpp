// episode_comparison.cpp: controllers run side by side on one episode, each
// as it would alone, a bad model reported per run, and the per-step curves.
#include "eval/episode_comparison.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

TEST(EpisodeComparison, EachRunIsTheEpisodeItWouldBeAlone) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera = CameraModel::defaultCamera();
  const ProtocolConfig protocol = ProtocolConfig::simulation();
  const EpisodeSpec spec = EpisodeSampler(tag, camera, protocol, 1).episode(3);
  const std::vector<ComparedRun> runs =
      runSideBySide(tag, camera, protocol, spec, {{"pbvs", ""}, {"ibvs-mean", ""}, {"hpn", "/nonexistent.hsm"}});
  ASSERT_EQ(runs.size(), 3u);
  const EpisodeRunner runner(tag, camera, protocol);
  for (int i = 0; i < 2; ++i) {
    EXPECT_TRUE(runs[i].error.empty()) << runs[i].error;
    const std::unique_ptr<Controller> alone = makeController(runs[i].controller.name, {camera, tag, 0.4});
    EpisodeOptions options;
    options.recordTrajectory = true;
    const EpisodeResult expected = runner.run(spec, *alone, options);
    EXPECT_EQ(runs[i].result.steps, expected.steps) << runs[i].controller.name;
    EXPECT_EQ(runs[i].result.reason, expected.reason);
    EXPECT_EQ(runs[i].result.trajectory.size(), expected.trajectory.size());
    const StepCurves curves = stepCurves(runs[i].result);
    ASSERT_EQ(curves.keypointErrorPx.size(), runs[i].result.trajectory.size());
    if (runs[i].result.success) EXPECT_LT(curves.keypointErrorPx.back(), curves.keypointErrorPx.front());
  }
  EXPECT_FALSE(runs[2].error.empty());  // the missing model, not an exception for all runs
  EXPECT_TRUE(seesAllKeypoints(tag, camera, spec.oMd));
  EXPECT_FALSE(seesAllKeypoints(tag, camera, lookAt({0.4, 0.4, 0.3}, {0.8, 0.8, 0.0}, 0.0)));
}

}  // namespace
}  // namespace hyperservo
