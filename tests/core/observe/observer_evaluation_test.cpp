// observer_evaluation.cpp: an observer scored on a labelled set (what
// `detect --dataset` prints): images found, per-keypoint errors, visibility.
#include "observe/observer_evaluation.h"

#include "data/annotations.h"
#include "data/synthetic_dataset.h"
#include "observe/observer.h"
#include "scratch_folder.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

TEST(ObserverEvaluation, TheAprilTagDetectorOnRenderedTagsFindsEveryImageWithinAPixelOrTwo) {
  const std::filesystem::path dir = test_support::scratchFolder("observer_evaluation");
  DatasetConfig data;
  data.object = ObjectModel::loadByNameOrPath("apriltag");
  data.count = 4;
  data.scene = SceneKind::Plain;
  data.seed = 3;
  data.outDir = dir.string();
  renderDataset(data, {});
  const AnnotationSet set = AnnotationSet::loadCoco((dir / "annotations.json").string(), data.object);
  const std::unique_ptr<Observer> observer = makeObserver("apriltag", data.object, data.camera);
  const ObserverScore score = scoreObserver(*observer, set, (dir / "images").string(), data.camera);
  EXPECT_EQ(score.images, 4);
  EXPECT_EQ(score.found, 4);
  ASSERT_EQ(score.keypointNames.size(), 4u);
  ASSERT_EQ(score.meanErrorPx.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(score.scoredPx[k], 4) << score.keypointNames[k];
    EXPECT_LT(score.meanErrorPx[k], 2.0) << score.keypointNames[k];
  }
  EXPECT_EQ(score.toJson()["found"], 4);
}

}  // namespace
}  // namespace hyperservo
