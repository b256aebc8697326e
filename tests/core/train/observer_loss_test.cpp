// core/train/observer_loss: stage 2's samples, batches and loss, hidden keypoints included.
#include "train/observer_loss.h"

#include "data/annotations.h"
#include "data/synthetic_dataset.h"
#include "scratch_folder.h"

#include <gtest/gtest.h>

#include <cmath>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

ObserverSample fourKeypoints(std::vector<bool> occluded) {
  ObserverSample s;
  s.image = cv::Mat(240, 320, CV_8UC3, cv::Scalar(40, 40, 40));
  s.keypoints = {{100, 80}, {200, 80}, {200, 160}, {100, 160}};
  s.labeled = {true, true, true, true};
  s.occluded = std::move(occluded);
  return s;
}

// Heatmaps [1, 4, 60, 80] (stride 4) with a Gaussian of `peaks[k]` on keypoint k, as the loss draws its targets.
torch::Tensor gaussians(const ObserverSample& s, const std::vector<double>& peaks, double sigma) {
  torch::Tensor h = torch::zeros({1, 4, 60, 80});
  for (int k = 0; k < 4; ++k)
    for (int y = 0; y < 60; ++y)
      for (int x = 0; x < 80; ++x) {
        const double dx = x * 4 + 1.5 - s.keypoints[k].x, dy = y * 4 + 1.5 - s.keypoints[k].y;
        h[0][k][y][x] = peaks[k] * std::exp(-(dx * dx + dy * dy) / (2 * sigma * sigma));
      }
  return h;
}

TEST(ObserverLoss, AHiddenKeypointIsTrainedTowardsTheLowerPeakAndStillLocated) {
  const ObserverSample sample = fourKeypoints({false, true, false, false});
  const ObserverBatch batch = makeObserverBatch({sample}, 0.4);
  EXPECT_FLOAT_EQ(batch.peaks[0][0].item<float>(), 1.0f);
  EXPECT_FLOAT_EQ(batch.peaks[0][1].item<float>(), 0.4f);
  EXPECT_FLOAT_EQ(batch.mask[0][1].item<float>(), 1.0f);  // located all the same
  // Without the flag, or with peak 1, every keypoint's target peaks at 1.
  EXPECT_TRUE(torch::all(makeObserverBatch({sample}).peaks == 1).item<bool>());
  EXPECT_TRUE(torch::all(makeObserverBatch({fourKeypoints({})}, 0.4).peaks == 1).item<bool>());

  ObserverSpec spec;
  spec.keypoints = 4;
  spec.stride = 4;
  const double sigma = 8.0;
  auto loss = [&](const std::vector<double>& peaks) {
    return observerLoss(gaussians(sample, peaks, sigma), batch, spec, 10.0, 0.0, sigma, 2.0).total.item<double>();
  };
  // The heatmaps that show keypoint 1 at 0.4 are the ones the loss wants, not those at 1 or 0.
  EXPECT_LT(loss({1, 0.4, 1, 1}), 1e-6);
  EXPECT_GT(loss({1, 1, 1, 1}), 1.0);
  EXPECT_GT(loss({1, 0, 1, 1}), 1.0);
}

TEST(ObserverLoss, LabelledSamplesCarryTheHiddenFlagsOfTheirFile) {
  // Standing toy horses seen from all round: some keypoints hide behind the body.
  const fs::path dir = test_support::scratchFolder("hyperservo_observer_loss_hidden");
  DatasetConfig data;
  data.object = ObjectModel::loadByNameOrPath("toy_horse");
  data.count = 10;
  data.scene = SceneKind::Plain;
  data.seed = 8;
  data.restingFaces = {-Eigen::Vector3d::UnitY()};
  data.viewAnglesDeg = std::make_pair(30.0, 75.0);
  data.outDir = dir.string();
  ASSERT_GT(renderDataset(data, {}).keypointsOccluded, 0);
  const AnnotationSet set = AnnotationSet::loadCoco((dir / "annotations.json").string(), data.object);
  ObserverSpec spec;
  spec.keypoints = 4;
  std::vector<ObserverSample> train, validation;
  loadObserverSamples((dir / "annotations.json").string(), (dir / "images").string(), data.object, data.camera, spec, 0,
                      train, validation);
  int hiddenLabels = 0, hiddenSamples = 0;
  for (int i = 0; i < set.size(); ++i)
    for (const KeypointLabel& label : set.image(i).keypoints) hiddenLabels += label.visibility == Visibility::Occluded;
  for (const auto* part : {&train, &validation})
    for (const ObserverSample& s : *part) {
      ASSERT_EQ(s.occluded.size(), 4u);
      for (bool hidden : s.occluded) hiddenSamples += hidden;
    }
  EXPECT_GT(hiddenLabels, 0);
  EXPECT_EQ(hiddenSamples, hiddenLabels);
  // A keypoint not labelled is not hidden either.
  Eigen::VectorXd pixels(8);
  pixels << 10, 10, std::nan(""), std::nan(""), 30, 30, 40, 40;
  const ObserverSample s = labelledSample(cv::Mat(240, 320, CV_8UC3, cv::Scalar(0, 0, 0)), pixels, data.camera,
                                          data.object, {true, true, false, false});
  EXPECT_TRUE(s.occluded[0]);
  EXPECT_FALSE(s.occluded[1]);
  EXPECT_FALSE(s.labeled[1]);
}

}  // namespace
}  // namespace hyperservo
