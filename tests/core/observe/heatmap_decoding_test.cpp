// heatmap_decoding.cpp: heatmap peaks and local peaks, and the decoding's
// rigid search, completion, tracking, grazing views and hidden keypoints.
#include "observe/heatmap_decoding.h"

#include "data/synthetic_dataset.h"
#include "nn/observer_network.h"
#include "observe/neural_observer.h"
#include "render/renderer.h"
#include "scene/episode_sampler.h"
#include "scratch_folder.h"
#include "train/observer_trainer.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

using test_support::scratchFolder;

TEST(HeatmapPeak, TheLoopsFindTheTensorOperationsPeaks) {
  torch::manual_seed(3);
  for (int stride : {4, 8}) {
    // Random maps, a map with its peak on the border, and a flat one (argmax's first cell).
    torch::Tensor maps = torch::rand({4, 30, 40});
    maps[1][0][17] = 2.0;
    maps[2].fill_(0.25);
    const torch::Tensor positions = heatmapPeakPositions(maps.unsqueeze(0), stride)[0];
    const torch::Tensor values = std::get<0>(maps.flatten(1).max(1));
    const std::vector<HeatmapPeak> peaks = heatmapStrongestPeaks(maps, stride);
    ASSERT_EQ(peaks.size(), 4u);
    for (int k = 0; k < 4; ++k) {
      EXPECT_NEAR(peaks[k].x, positions[k][0].item<double>(), 1e-4) << k;
      EXPECT_NEAR(peaks[k].y, positions[k][1].item<double>(), 1e-4) << k;
      EXPECT_EQ(peaks[k].value, values[k].item<double>()) << k;
    }
  }
}

TEST(HeatmapPeak, TheTrainingTargetDecodesToItsKeypointAtEitherStride) {
  // The loss's Gaussian (kHeatmapSigmaPx wide, cell centres at j*stride +
  // (stride-1)/2) decodes back to the keypoint below one cell.
  for (int stride : {8, 4}) {
    const int rows = 240 / stride, cols = 320 / stride;
    const double kx = 123.37, ky = 77.81;
    const torch::Tensor xs = torch::arange(cols).to(torch::kFloat64) * stride + 0.5 * (stride - 1);
    const torch::Tensor ys = torch::arange(rows).to(torch::kFloat64) * stride + 0.5 * (stride - 1);
    const torch::Tensor g = torch::exp(-((xs.view({1, cols}) - kx).pow(2) + (ys.view({rows, 1}) - ky).pow(2)) /
                                       (2 * kHeatmapSigmaPx * kHeatmapSigmaPx));
    const torch::Tensor p = heatmapPeakPositions(g.view({1, 1, rows, cols}), stride);
    EXPECT_NEAR(p[0][0][0].item<double>(), kx, 1e-6) << stride;
    EXPECT_NEAR(p[0][0][1].item<double>(), ky, 1e-6) << stride;
  }
}

// A map of Gaussian blobs (the training target's shape) at input pixels.
torch::Tensor blobs(int rows, int cols, int stride, const std::vector<std::array<double, 3>>& xyPeak) {
  const torch::Tensor xs = torch::arange(cols).to(torch::kFloat64) * stride + 0.5 * (stride - 1);
  const torch::Tensor ys = torch::arange(rows).to(torch::kFloat64) * stride + 0.5 * (stride - 1);
  torch::Tensor map = torch::zeros({rows, cols}, torch::kFloat64);
  for (const auto& [x, y, peak] : xyPeak) {
    map = torch::maximum(map, peak * torch::exp(-((xs.view({1, cols}) - x).pow(2) + (ys.view({rows, 1}) - y).pow(2)) /
                                                (2 * kHeatmapSigmaPx * kHeatmapSigmaPx)));
  }
  return map;
}

TEST(HeatmapPeak, LocalPeaksComeStrongestFirstAndTheFirstIsTheGlobalPeak) {
  const int stride = 4, rows = 60, cols = 80;
  const torch::Tensor map = blobs(rows, cols, stride, {{40.3, 50.6, 0.4}, {200.7, 120.2, 0.9}, {280.0, 30.0, 0.03}});
  const auto peaks = heatmapLocalPeaks(map.unsqueeze(0), stride, 0.05, 8);
  ASSERT_EQ(peaks.size(), 1u);
  ASSERT_EQ(peaks[0].size(), 2u);  // the 0.03 blob is below the minimum
  EXPECT_NEAR(peaks[0][0].x, 200.7, 1e-6);
  EXPECT_NEAR(peaks[0][0].y, 120.2, 1e-6);
  EXPECT_NEAR(peaks[0][0].value, 0.9, 0.05);
  EXPECT_NEAR(peaks[0][1].x, 40.3, 1e-6);
  EXPECT_NEAR(peaks[0][1].y, 50.6, 1e-6);
  const torch::Tensor global = heatmapPeakPositions(map.view({1, 1, rows, cols}), stride);
  EXPECT_NEAR(global[0][0][0].item<double>(), peaks[0][0].x, 1e-9);
  EXPECT_NEAR(global[0][0][1].item<double>(), peaks[0][0].y, 1e-9);
  EXPECT_EQ(heatmapLocalPeaks(map.unsqueeze(0), stride, 0.05, 1)[0].size(), 1u);
}

// The tag seen from `tiltRad` off its z axis, 30 cm away.
Eigen::VectorXd tagPixels(const ObjectModel& tag, const CameraModel& camera, double tiltRad) {
  Pose oMc = Pose::Identity();
  oMc.linear() = Eigen::AngleAxisd(tiltRad, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                 Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  oMc.translation() = tag.centroid() - 0.3 * oMc.linear().col(2);  // looking at the centroid
  return projectPoints(camera, oMc, tag.points()).pixels;
}

struct TagHeatmaps {
  static constexpr int stride = 4;
  static constexpr double toCamera = 2.0;
  CameraModel camera = CameraModel::defaultCamera();
  int rows = camera.height / 2 / stride, cols = camera.width / 2 / stride;
  double toInput(double c) const { return (c + 0.5) / toCamera - 0.5; }
  // One Gaussian per keypoint at `pixels` (camera), of height `peak`, plus
  // `extra` blobs (input pixels, relative to keypoint 0) on keypoint 0's map.
  torch::Tensor draw(const Eigen::VectorXd& pixels, double peak,
                     const std::vector<std::array<double, 3>>& extra = {}) const {
    std::vector<torch::Tensor> maps;
    for (Eigen::Index k = 0; k < pixels.size() / 2; ++k) {
      const double x = toInput(pixels(2 * k)), y = toInput(pixels(2 * k + 1));
      std::vector<std::array<double, 3>> here{{x, y, k == 0 ? peak : 1.0}};
      if (k == 0)
        for (const auto& [dx, dy, h] : extra) here.push_back({x + dx, y + dy, h});
      maps.push_back(blobs(rows, cols, stride, here));
    }
    return torch::stack(maps).to(torch::kFloat32);
  }
};

TEST(HeatmapDecoding, AWeakKeypointBesideAStrongerDistractorIsFoundByTheRigidSearch) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const TagHeatmaps maps;
  const Eigen::VectorXd truth = tagPixels(tag, maps.camera, 0.25);
  // Keypoint 0 is weak (0.1, under ObserverRules::minimumPeak) and has a stronger blob 18
  // input pixels (36 camera pixels, inside the tracking radius) away, which
  // is its map's peak; the other three are clear.
  const torch::Tensor heatmaps = maps.draw(truth, 0.1, {{18, -2, 0.3}});
  auto decode = [&](const std::optional<Eigen::VectorXd>& previous) {
    return decodeHeatmaps(heatmaps, TagHeatmaps::stride, TagHeatmaps::toCamera, maps.camera, tag, previous);
  };
  const Observation alone = decode(std::nullopt);
  ASSERT_TRUE(alone.found) << alone.message;
  EXPECT_LT((alone.pixels - truth).cwiseAbs().maxCoeff(), 0.5);
  for (Visibility v : alone.states) EXPECT_EQ(v, Visibility::Visible);

  Eigen::VectorXd previous = truth;
  previous.array() += 6.0;  // the last frame, a few pixels off: tracking
  const Observation tracked = decode(previous);
  ASSERT_TRUE(tracked.found) << tracked.message;
  EXPECT_LT((tracked.pixels - truth).cwiseAbs().maxCoeff(), 0.5);
  // A prior farther than the tracking radius: the object moved away from it.
  previous = truth;
  previous.array() += ObserverRules().trackingRadiusPx + 10.0;
  EXPECT_FALSE(decode(previous).found);
  // A prior of the wrong size is no prior.
  EXPECT_TRUE(decode(Eigen::VectorXd(truth.head(6))).found);
  // Without the weak peak there is nothing to find.
  const Observation none = decodeHeatmaps(maps.draw(truth, 0.0, {{18, -2, 0.3}}), TagHeatmaps::stride,
                                          TagHeatmaps::toCamera, maps.camera, tag, std::nullopt);
  EXPECT_FALSE(none.found);
  EXPECT_NE(none.message.find("rigid"), std::string::npos) << none.message;
}

TEST(HeatmapDecoding, AKeypointWhoseStrongMaximaAllLieOnLookAlikesIsCompletedFromTheOthersView) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const TagHeatmaps maps;
  const Eigen::VectorXd truth = tagPixels(tag, maps.camera, 0.25);
  auto decode = [&](const torch::Tensor& h, const std::optional<Eigen::VectorXd>& previous = std::nullopt) {
    return decodeHeatmaps(h, TagHeatmaps::stride, TagHeatmaps::toCamera, maps.camera, tag, previous);
  };
  // Keypoint 0 peaks at only 0.03 (under the search's peak, over the completion's)
  // and three stronger look-alikes, 40 to 50 input pixels away, fill its
  // search: only the other corners' view (P3P) leads back to it.
  const std::vector<std::array<double, 3>> lookAlikes{{40, 8, 0.5}, {-44, 20, 0.4}, {12, 48, 0.3}};
  ASSERT_GT(0.03, ObserverRules().completionPeak);
  ASSERT_LT(0.03, ObserverRules().searchPeak);
  const Observation completed = decode(maps.draw(truth, 0.03, lookAlikes));
  ASSERT_TRUE(completed.found) << completed.message;
  EXPECT_LT((completed.pixels - truth).cwiseAbs().maxCoeff(), 0.5);
  // With no look-alike the keypoint has no hypothesis at all: completed too.
  const Observation alone = decode(maps.draw(truth, 0.03));
  ASSERT_TRUE(alone.found) << alone.message;
  EXPECT_LT((alone.pixels - truth).cwiseAbs().maxCoeff(), 0.5);
  // Tracking bounds the completion as it bounds the search.
  Eigen::VectorXd away = truth;
  away.array() += ObserverRules().trackingRadiusPx + 10.0;
  EXPECT_FALSE(decode(maps.draw(truth, 0.03, lookAlikes), away).found);
  // Where the keypoint's map is flat, nothing completes it.
  EXPECT_FALSE(decode(maps.draw(truth, 0.0, lookAlikes)).found);
  EXPECT_FALSE(decode(maps.draw(truth, 0.0)).found);
}

TEST(HeatmapDecoding, ATrackedKeypointLostForAFrameIsPlacedWhereTheOthersViewPutsIt) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const TagHeatmaps maps;
  const Eigen::VectorXd truth = tagPixels(tag, maps.camera, 0.25);
  auto decode = [&](const std::optional<Eigen::VectorXd>& previous) {
    return decodeHeatmaps(maps.draw(truth, 0.0), TagHeatmaps::stride, TagHeatmaps::toCamera, maps.camera, tag,
                          previous);
  };
  // Keypoint 0's map is flat: nothing to detect it by.
  EXPECT_FALSE(decode(std::nullopt).found);
  Eigen::VectorXd previous = truth;
  previous.array() += 6.0;  // the last frame
  const Observation tracked = decode(previous);
  ASSERT_TRUE(tracked.found) << tracked.message;
  // Of P3P's views the one nearest the last frame, here the true one.
  EXPECT_LT((tracked.pixels - truth).cwiseAbs().maxCoeff(), 0.5);
  EXPECT_EQ(tracked.states[0], Visibility::Occluded);
  for (std::size_t k = 1; k < 4; ++k) EXPECT_EQ(tracked.states[k], Visibility::Visible) << k;
  // The prediction must stay within the tracking radius of the keypoint's last position.
  previous.segment<2>(0) += Eigen::Vector2d::Constant(ObserverRules().trackingRadiusPx);
  EXPECT_FALSE(decode(previous).found);
}

TEST(HeatmapDecoding, WithoutAPriorNoGrazingViewOfAPlanarObjectIsBelievedTrackedOneIs) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const TagHeatmaps maps;
  const ObserverRules rules;
  const double limit = rules.maximumPlanarViewAngleDeg * M_PI / 180.0;
  const Eigen::VectorXd steep = tagPixels(tag, maps.camera, limit + 0.05);
  auto decode = [&](const torch::Tensor& h, const std::optional<Eigen::VectorXd>& previous = std::nullopt,
                    const ObserverRules& with = ObserverRules()) {
    return decodeHeatmaps(h, TagHeatmaps::stride, TagHeatmaps::toCamera, maps.camera, tag, previous, with);
  };
  const Observation clear = decode(maps.draw(steep, 1.0));  // clear peaks
  EXPECT_FALSE(clear.found);
  EXPECT_NE(clear.message.find("grazing view of the planar object"), std::string::npos) << clear.message;
  EXPECT_TRUE(decode(maps.draw(steep, 1.0), steep).found);  // tracked
  // Views the protocol never draws, 45 to 75 degrees off the tag's normal: believed, clear or searched.
  for (double degrees : {45.0, 60.0, 75.0}) {
    const Eigen::VectorXd oblique = tagPixels(tag, maps.camera, degrees * M_PI / 180.0);
    EXPECT_TRUE(decode(maps.draw(oblique, 1.0)).found) << degrees;
    EXPECT_TRUE(decode(maps.draw(oblique, 0.1)).found) << degrees;
  }
  // The limit is a setting: a user's rules file moves it.
  const auto file = std::filesystem::temp_directory_path() / "hyperservo_observer_rules.json";
  std::ofstream(file) << R"({"maximum_planar_view_angle_deg": 40})";
  const ObserverRules strict = ObserverRules::load(file.string());
  EXPECT_DOUBLE_EQ(strict.maximumPlanarViewAngleDeg, 40.0);
  EXPECT_DOUBLE_EQ(strict.trackingRadiusPx, rules.trackingRadiusPx);
  EXPECT_FALSE(decode(maps.draw(tagPixels(tag, maps.camera, 45.0 * M_PI / 180.0), 1.0), std::nullopt, strict).found);
}

TEST(HeatmapDecoding, AModelThatLearntHiddenKeypointsReportsTheOnesItPlacesAtALowPeakOccluded) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const TagHeatmaps maps;
  const Eigen::VectorXd truth = tagPixels(tag, maps.camera, 0.25);
  ObserverRules learnt;
  learnt.learntOccludedPeak = 0.4;  // as train observer's default --occluded-peak records it
  auto decode = [&](double peak, const ObserverRules& rules,
                    const std::optional<Eigen::VectorXd>& previous = std::nullopt) {
    return decodeHeatmaps(maps.draw(truth, peak), TagHeatmaps::stride, TagHeatmaps::toCamera, maps.camera, tag,
                          previous, rules);
  };
  // Keypoint 0 at the hidden keypoints' trained peak: placed where it is, reported occluded.
  for (const auto& previous : {std::optional<Eigen::VectorXd>(), std::optional<Eigen::VectorXd>(truth)}) {
    const Observation hidden = decode(0.4, learnt, previous);
    ASSERT_TRUE(hidden.found) << hidden.message;
    EXPECT_LT((hidden.pixels - truth).cwiseAbs().maxCoeff(), 0.5);
    EXPECT_EQ(hidden.states[0], Visibility::Occluded);
    for (std::size_t k = 1; k < 4; ++k) EXPECT_EQ(hidden.states[k], Visibility::Visible) << k;
  }
  // At the seen keypoints' peak it is visible.
  for (Visibility v : decode(0.95, learnt).states) EXPECT_EQ(v, Visibility::Visible);
  // A model that never learnt the difference reports every keypoint it finds visible.
  for (Visibility v : decode(0.4, ObserverRules()).states) EXPECT_EQ(v, Visibility::Visible);
  // The threshold is a rule.
  ObserverRules lenient = learnt;
  lenient.visiblePeak = 0.3;
  for (Visibility v : decode(0.4, lenient).states) EXPECT_EQ(v, Visibility::Visible);
}

TEST(HeatmapDecoding, AnObjectThatIsNotPlanarIsBelievedFromAnySide) {
  // The tag's corners lifted into a tent: no plane, so no grazing views.
  ObjectModel tent = ObjectModel::loadByNameOrPath("apriltag");
  tent.keypoints[0].position.z() = 0.02;
  tent.keypoints[2].position.z() = 0.02;
  ASSERT_FALSE(tent.planeNormal());
  ASSERT_TRUE(ObjectModel::loadByNameOrPath("apriltag").planeNormal());
  const TagHeatmaps maps;
  // Seen from its side: the camera 85 degrees off the object's z axis.
  Pose oMc = Pose::Identity();
  oMc.linear() = Eigen::AngleAxisd(85.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                 Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  oMc.translation() = tent.centroid() - 0.3 * oMc.linear().col(2);
  const Projection side = projectPoints(maps.camera, oMc, tent.points());
  ASSERT_TRUE(side.allInImage);
  const Observation seen = decodeHeatmaps(maps.draw(side.pixels, 1.0), TagHeatmaps::stride, TagHeatmaps::toCamera,
                                          maps.camera, tent, std::nullopt);
  ASSERT_TRUE(seen.found) << seen.message;
  EXPECT_LT((seen.pixels - side.pixels).cwiseAbs().maxCoeff(), 0.5);
}

}  // namespace
}  // namespace hyperservo
