#include "nn/observer_network.h"

#include "data/synthetic_dataset.h"
#include "eval/episode_sampler.h"
#include "render/renderer.h"
#include "observe/heatmap_decoding.h"
#include "observe/neural_observer.h"
#include "train/observer_trainer.h"
#include "util/errors.h"
#include "scratch_folder.h"

#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

using test_support::scratchFolder;

// `count` plain-scene AprilTag renders in dir/data.
DatasetConfig renderPlainTags(const fs::path& dir, int count, std::uint64_t seed) {
  DatasetConfig data;
  data.object = ObjectModel::loadByNameOrPath("apriltag");
  data.count = count;
  data.scene = "plain";
  data.seed = seed;
  data.outDir = (dir / "data").string();
  renderDataset(data, {});
  return data;
}

// A training run on those renders, into dir/run.
ObserverTrainConfig trainingOn(const DatasetConfig& data, const fs::path& dir) {
  ObserverTrainConfig c;
  c.object = data.object;
  c.annotationsFile = (dir / "data/annotations.json").string();
  c.imagesDir = (dir / "data/images").string();
  c.outDir = (dir / "run").string();
  return c;
}

TEST(SpatialSoftmax, DeltaHeatmapGivesItsCellCentre) {
  // A very peaked logit at row 3, column 7 of a 6x10 map, stride 8.
  torch::Tensor logits = torch::full({1, 2, 6, 10}, -50.0);
  logits[0][0][3][7] = 50.0;
  logits[0][1][0][0] = 50.0;
  const torch::Tensor p = expectedPositions(spatialSoftmax(logits), 8);
  EXPECT_NEAR(p[0][0][0].item<double>(), 7 * 8 + 3.5, 1e-4);
  EXPECT_NEAR(p[0][0][1].item<double>(), 3 * 8 + 3.5, 1e-4);
  EXPECT_NEAR(p[0][1][0].item<double>(), 3.5, 1e-4);
  EXPECT_NEAR(p[0][1][1].item<double>(), 3.5, 1e-4);
  // Probabilities of each map sum to one.
  EXPECT_NEAR(spatialSoftmax(torch::randn({1, 3, 5, 5}))[0][1].sum().item<double>(), 1.0, 1e-5);
}

TEST(AutoExposure, ADimImageIsBrightenedUntilItsBrightestSurfacesReachTheTarget) {
  // Two images of one scene, a mid-grey table with a white tag border on 2 %
  // of it: one well lit, one at a quarter of the light.
  torch::Tensor lit = torch::full({1, 3, 40, 50}, 0.5);
  lit.index_put_({0, torch::indexing::Slice(), torch::indexing::Slice(0, 4), torch::indexing::Slice(0, 10)}, 1.0);
  const torch::Tensor both = torch::cat({lit, 0.25 * lit});
  const torch::Tensor exposed = autoExposed(both);
  // The well-lit image passes unchanged; the dim one comes back as the lit
  // one under a gain that puts white at the target.
  EXPECT_TRUE(torch::allclose(exposed[0], lit[0]));
  EXPECT_TRUE(torch::allclose(exposed[1], kAutoExposureTarget * lit[0], 1e-5, 1e-6));
  // A black frame (no light at all) is not amplified past the gain limit.
  const torch::Tensor dark = autoExposed(torch::full({1, 3, 8, 8}, 0.01));
  EXPECT_NEAR(dark.max().item<double>(), 0.01 * kAutoExposureMaxGain, 1e-6);
}

TEST(ObserverNet, BothBackbonesGiveHeatmapsAtStride8AndSaveLoadKeepsOutputs) {
  for (const char* backbone : {"light", "resnet18"}) {
    ObserverNet net(ObserverSpec{backbone, 5});
    net->eval();
    const torch::Tensor x = torch::rand({1, 3, 240, 320});
    const torch::Tensor y = net->forward(x);
    EXPECT_EQ(y.size(1), 5);
    EXPECT_EQ(y.size(2), 30) << backbone;
    EXPECT_EQ(y.size(3), 40) << backbone;
    ModelFile file;
    file.metadata = {{"format", "hyperservo-observer"}};
    net->exportTo(file);
    ObserverNet copy(ObserverSpec{backbone, 5});
    copy->importFrom(file);
    copy->eval();
    EXPECT_TRUE(torch::allclose(copy->forward(x), y, 1e-5, 1e-5)) << backbone;
  }
  EXPECT_THROW(ObserverNet(ObserverSpec{"vgg", 4}), InputError);
}

TEST(ObserverNet, LightBackboneAtStride4GivesHeatmapsTwiceAsFine) {
  ObserverSpec spec{"light", 5};
  spec.stride = 4;
  ObserverNet net(spec);
  net->eval();
  const torch::Tensor x = torch::rand({2, 3, 240, 320});
  const torch::Tensor y = net->forward(x);
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{2, 5, 60, 80}));
  ModelFile file;
  net->exportTo(file);
  ObserverNet copy(spec);
  copy->importFrom(file);
  copy->eval();
  EXPECT_TRUE(torch::allclose(copy->forward(x), y, 1e-5, 1e-5));
  // A stride-8 model's weights are not a stride-4 model's.
  EXPECT_THROW(ObserverNet(ObserverSpec{"light", 5})->importFrom(file), std::exception);
  spec.backbone = "resnet18";
  EXPECT_THROW(ObserverNet{spec}, InputError);
  spec.backbone = "light";
  spec.stride = 16;
  EXPECT_THROW(ObserverNet{spec}, InputError);
}

TEST(ObserverNet, AWindowedPassIsTheFullPassInsideTheWindowAndZeroOutside) {
  torch::manual_seed(7);
  for (const auto& [backbone, stride] : std::vector<std::pair<std::string, int>>{{"light", 4}, {"light", 8}, {"resnet18", 8}}) {
    ObserverSpec spec{backbone, 4};
    spec.stride = stride;
    ObserverNet net(spec);
    net->eval();
    torch::NoGradGuard noGrad;
    const torch::Tensor x = torch::rand({1, 3, 240, 320});
    const torch::Tensor full = net->forward(x);
    // Inside the map, on its edges and corners, one cell, past the map.
    const std::vector<HeatmapWindow> windows = {{10, 8, 30, 22}, {0, 0, 12, 9}, {50, 40, 80, 60}, {33, 17, 34, 18}, {-5, 20, 200, 25}};
    for (const HeatmapWindow& w : windows) {
      const torch::Tensor windowed = net->forwardWindow(x, w);
      ASSERT_EQ(windowed.sizes(), full.sizes());
      const int64_t x0 = std::clamp<int64_t>(w.x0, 0, full.size(3)), x1 = std::clamp<int64_t>(w.x1, 0, full.size(3));
      const int64_t y0 = std::clamp<int64_t>(w.y0, 0, full.size(2)), y1 = std::clamp<int64_t>(w.y1, 0, full.size(2));
      const torch::Tensor inside = windowed.slice(3, x0, x1).slice(2, y0, y1);
      EXPECT_TRUE(torch::allclose(inside, full.slice(3, x0, x1).slice(2, y0, y1), 1e-5, 1e-6))
          << backbone << " stride " << stride << " window " << w.x0 << "," << w.y0 << " max difference "
          << (inside - full.slice(3, x0, x1).slice(2, y0, y1)).abs().max().item<double>();
      torch::Tensor outside = windowed.clone();
      outside.slice(3, x0, x1).slice(2, y0, y1).zero_();
      EXPECT_EQ(outside.abs().max().item<double>(), 0.0);
    }
  }
}

TEST(ObserverNet, TheInferenceCopyGivesTheTrainedNetworksHeatmaps) {
  torch::manual_seed(11);
  for (int stride : {4, 8}) {
    ObserverSpec spec{"light", 4};
    spec.stride = stride;
    ObserverNet trained(spec);
    {
      // Batch norms with statistics and affine terms of their own, as after training.
      torch::NoGradGuard noGrad;
      for (auto& b : trained->named_buffers()) {
        if (b.key().find("running_mean") != std::string::npos) b.value().copy_(0.1 * torch::randn_like(b.value()));
        if (b.key().find("running_var") != std::string::npos) b.value().copy_(torch::rand_like(b.value()) + 0.5);
      }
      for (auto& p : trained->named_parameters()) {
        if (p.key().find("bn") != std::string::npos) p.value().copy_(torch::rand_like(p.value()) + 0.5);
      }
    }
    trained->eval();
    ModelFile file;
    trained->exportTo(file);
    ObserverNet frozen(spec);
    frozen->importFrom(file);
    frozen->freezeForInference();
    torch::NoGradGuard noGrad;
    // A dim image (auto exposure brightens it) and a bright one.
    for (double brightness : {0.3, 1.0}) {
      const torch::Tensor x = brightness * torch::rand({1, 3, 240, 320});
      const torch::Tensor expected = trained->forward(x);
      EXPECT_TRUE(torch::allclose(frozen->forward(x), expected, 1e-4, 1e-5))
          << "stride " << stride << " max difference " << (frozen->forward(x) - expected).abs().max().item<double>();
      const HeatmapWindow w{5, 4, 17, 13};
      const torch::Tensor windowed = frozen->forwardWindow(x, w);
      EXPECT_TRUE(torch::allclose(windowed.slice(3, 5, 17).slice(2, 4, 13), expected.slice(3, 5, 17).slice(2, 4, 13), 1e-4, 1e-5))
          << "stride " << stride;
    }
  }
}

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
  torch::Tensor draw(const Eigen::VectorXd& pixels, double peak, const std::vector<std::array<double, 3>>& extra = {}) const {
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
  const Observation none = decodeHeatmaps(maps.draw(truth, 0.0, {{18, -2, 0.3}}), TagHeatmaps::stride, TagHeatmaps::toCamera,
                                          maps.camera, tag, std::nullopt);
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
    return decodeHeatmaps(maps.draw(truth, 0.0), TagHeatmaps::stride, TagHeatmaps::toCamera, maps.camera, tag, previous);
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
  auto decode = [&](double peak, const ObserverRules& rules, const std::optional<Eigen::VectorXd>& previous = std::nullopt) {
    return decodeHeatmaps(maps.draw(truth, peak), TagHeatmaps::stride, TagHeatmaps::toCamera, maps.camera, tag, previous, rules);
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

TEST(ObserverRules, BadFilesAreNamedFieldByField) {
  auto message = [](const std::string& text) {
    const auto file = std::filesystem::temp_directory_path() / "hyperservo_bad_rules.json";
    std::ofstream(file) << text;
    try {
      ObserverRules::load(file.string());
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(R"({"tracking_radius": 30})").find("tracking_radius: unknown observer rule"), std::string::npos);
  EXPECT_NE(message(R"({"minimum_peak": 2})").find("minimum_peak: must be in [0, 1.0]"), std::string::npos);
  EXPECT_NE(message(R"({"search_peak": "low"})").find("search_peak: expected a number"), std::string::npos);
  EXPECT_NE(message(R"({"visible_peak": -0.5})").find("visible_peak: must be in [0, 1.0]"), std::string::npos);
  // What the model file records is not the rules file's to set.
  EXPECT_NE(message(R"({"learnt_occluded_peak": 0.4})").find("unknown observer rule"), std::string::npos);
  // Every rule round-trips through its file.
  ObserverRules changed;
  changed.completionRadiusPx = 20.0;
  const auto file = std::filesystem::temp_directory_path() / "hyperservo_rules_back.json";
  std::ofstream(file) << changed.toJson().dump();
  EXPECT_DOUBLE_EQ(ObserverRules::load(file.string()).completionRadiusPx, 20.0);
}

TEST(ObserverTrainer, TinyRunLowersTheLossAndServesAsAnObserver) {
  const fs::path dir = scratchFolder("hyperservo_observer_tiny");
  const DatasetConfig data = renderPlainTags(dir, 12, 3);
  ObserverTrainConfig c = trainingOn(data, dir);
  c.epochs = 4;
  c.augment = false;
  c.learningRate = 3e-3;
  std::vector<double> losses;
  const ObserverTrainResult r = trainObserver(c, [&](const ObserverEpochLog& e) {
    losses.push_back(e.loss);
    return true;
  });
  ASSERT_EQ(losses.size(), 4u);
  EXPECT_LT(losses.back(), losses.front());
  ASSERT_TRUE(fs::exists(r.bestModelPath));
  EXPECT_TRUE(fs::exists(dir / "run/log.jsonl"));
  // Every render is fully labelled, so background replacement knows each one's outline.
  const nlohmann::json config = nlohmann::json::parse(std::ifstream(dir / "run/config.json"));
  EXPECT_GT(config.at("train_images").get<int>(), 0);
  EXPECT_EQ(config.at("train_images_with_outline"), config.at("train_images"));

  // The model records the steepest view it learnt from (render's poses: within 36 degrees), which its observer keeps.
  const nlohmann::json views = ModelFile::load(r.bestModelPath).metadata.at("training_views");
  EXPECT_EQ(views.at("images_posed"), config.at("train_images"));
  const double steepest = views.at("max_view_angle_deg").get<double>();
  EXPECT_GT(steepest, 0.0);
  EXPECT_LT(steepest, 36.0);

  // The best model loads as the neural observer and answers for an image.
  NeuralObserver observer(r.bestModelPath, data.object, data.camera);
  EXPECT_DOUBLE_EQ(observer.rules().trainedViewAngleDeg, steepest);
  // It learnt hidden keypoints at the default lower peak, which its observer keeps through a rules change.
  EXPECT_DOUBLE_EQ(ModelFile::load(r.bestModelPath).metadata.at("visibility").at("occluded_peak").get<double>(),
                   ObserverTrainConfig().occludedPeak);
  observer.setRules(ObserverRules());
  EXPECT_DOUBLE_EQ(observer.rules().learntOccludedPeak, ObserverTrainConfig().occludedPeak);
  const RgbImage image = loadImage((dir / "data/images/00000.png").string());
  const Observation seen = observer.observe({&image, std::nullopt});
  EXPECT_EQ(seen.pixels.size(), 8);
  EXPECT_TRUE(seen.pixels.allFinite());

  // Resume continues from the saved epoch.
  c.epochs = 5;
  c.resume = true;
  int epochs = 0;
  const ObserverTrainResult resumed = trainObserver(c, [&](const ObserverEpochLog& e) {
    EXPECT_EQ(e.epoch, 5);
    ++epochs;
    return true;
  });
  EXPECT_EQ(epochs, 1);
  EXPECT_EQ(resumed.epochsDone, 5);
}

TEST(ObserverTrainer, AugmentationStartsByItsShareOfEpochsAndRampsOverItsBatches) {
  const fs::path dir = scratchFolder("hyperservo_observer_augment_by");
  ObserverTrainConfig c = trainingOn(renderPlainTags(dir, 5, 4), dir);
  c.epochs = 4;
  c.augmentAfterErrorPx = 1e-6;  // never reached in four epochs
  c.augmentByShare = 0.5;
  // One batch per epoch (at most 5 images, batches of 8): the ramp of one
  // epoch is stretched to the two batches asked for.
  c.augmentWarmupEpochs = 1;
  c.augmentWarmupBatches = 2;
  std::vector<double> shares;
  trainObserver(c, [&](const ObserverEpochLog& e) {
    shares.push_back(e.augmentShare);
    return true;
  });
  EXPECT_EQ(shares, (std::vector<double>{0.0, 0.0, 0.5, 1.0}));
}

TEST(NeuralObserver, KeypointsThatFitNoRigidViewOfTheObjectAreCaught) {
  const CameraModel camera = CameraModel::defaultCamera();
  for (const char* name : {"apriltag", "charging_port", "toy_horse"}) {
    const ObjectModel object = ObjectModel::loadByNameOrPath(name);
    const Pose oMc = lookAt(Eigen::Vector3d(0.03, -0.02, 0.25), Eigen::Vector3d(0.02, 0.01, 0.0), 0.7);
    Eigen::VectorXd pixels = projectPoints(camera, oMc, object.points()).pixels;
    EXPECT_LT(rigidReprojectionRmsPx(camera, object, pixels), 0.01) << name;
    pixels(2) += 30.0;  // the second keypoint on another feature
    EXPECT_GT(rigidReprojectionRmsPx(camera, object, pixels), ObserverRules().maximumReprojectionPx) << name;
  }
  // Three keypoints leave PnP nothing to check.
  ObjectModel triangle = ObjectModel::loadByNameOrPath("apriltag");
  triangle.keypoints.pop_back();
  Eigen::VectorXd three(6);
  three << 100, 100, 300, 120, 90, 400;
  EXPECT_EQ(rigidReprojectionRmsPx(camera, triangle, three), 0.0);
}

TEST(NeuralObserver, ViewsMoveOnlyTheAnchorsKeypointsTheyPlaceElsewhere) {
  Eigen::VectorXd truth(8);
  truth << 100, 100, 200, 100, 200, 200, 100, 200;
  std::vector<Eigen::VectorXd> views;
  for (int v = 0; v < 5; ++v) {
    Eigen::VectorXd seen = truth;
    seen(2) += 0.5 * (v - 2);  // small view-to-view scatter
    seen(7) -= 0.3 * (v - 2);
    views.push_back(seen);
  }
  Eigen::VectorXd anchor = views[0];
  views[0].segment<2>(0) += Eigen::Vector2d(12, 10);  // the anchor took an inner corner of the border
  views[1].segment<2>(4) += Eigen::Vector2d(-15, 0);  // another view a look-alike of the third corner
  const Eigen::VectorXd combined = NeuralObserver::combineViews(views);
  // The first corner takes the views' medoid, the truth here; the others
  // keep the anchor's positions exactly, their scatter and all.
  EXPECT_LT((combined.segment<2>(0) - truth.segment<2>(0)).norm(), 1e-9);
  EXPECT_EQ(combined.segment<6>(2), anchor.segment<6>(2));
  // With two views there is no majority: the anchor stands.
  EXPECT_EQ(NeuralObserver::combineViews({views[0], views[2]}), views[0]);
}

TEST(NeuralObserver, EachViewWithoutAPriorSeesTheTagWhereItIs) {
  // The shipped observer on lab renders at desired poses: a view whose
  // intrinsics or mapping back were wrong would be tens of pixels off.
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera;
  Renderer renderer(camera);
  const EpisodeSampler sampler(tag, camera, ProtocolConfig::simulation(), 3);
  NeuralObserver observer(std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_observer.hsm", tag, camera);
  const std::vector<NeuralObserver::View> views = NeuralObserver::defaultViewsWithoutPrior();
  std::vector<double> errorSum(views.size() + 1, 0.0);  // each view alone, then all of them
  const int images = 6;
  for (int i = 0; i < images; ++i) {
    renderer.setScene(buildScene(tag, {"lab", static_cast<std::uint64_t>(i), {}}));
    const Pose oMc = sampler.episode(i).oMd;
    const RgbImage image = renderer.render(oMc);
    const Eigen::VectorXd truth = projectPoints(camera, oMc, tag.points()).pixels;
    for (std::size_t v = 0; v <= views.size(); ++v) {
      if (v < views.size()) observer.setViewsWithoutPrior({views[v]});
      else observer.setViewsWithoutPrior(NeuralObserver::defaultViewsWithoutPrior());
      const Observation seen = observer.observe({&image, std::nullopt, std::nullopt});
      ASSERT_TRUE(seen.found) << "image " << i << ", view " << v << ": " << seen.message;
      errorSum[v] += (seen.pixels - truth).reshaped(2, 4).colwise().norm().mean() / images;
    }
  }
  for (std::size_t v = 0; v < views.size(); ++v) {
    std::printf("view %zu (scale %.2f, shift %.0f, %.0f): mean error %.2f px\n", v, views[v].scale, views[v].shift.x(),
                views[v].shift.y(), errorSum[v]);
    EXPECT_LT(errorSum[v], 3.5) << v;
  }
  std::printf("all views: mean error %.2f px\n", errorSum[views.size()]);
  // Together no less precise than the image alone.
  EXPECT_LE(errorSum[views.size()], errorSum[0] + 0.05);
  EXPECT_THROW(observer.setViewsWithoutPrior({}), InputError);
}

TEST(NeuralObserver, FromViewsSteeperThanItsTrainingItAnswersRightOrNotAtAll) {
  // The shipped observer learnt from renders within 35 degrees of the tag's
  // normal. On lab renders 45 to 65 degrees off: found where its training
  // reaches (within ObserverRules::beyondTrainingViewsDeg), each corner
  // visible; beyond, right or refused, never a wrong set.
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera;
  Renderer renderer(camera);
  renderer.setScene(buildScene(tag, {"lab", 2, {}}));
  NeuralObserver observer(std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_observer.hsm", tag, camera);
  const double believedDeg = observer.rules().viewLimitDeg(true);
  EXPECT_DOUBLE_EQ(believedDeg, NeuralObserver::kUnrecordedTrainingViewAngleDeg + ObserverRules().beyondTrainingViewsDeg);
  int found = 0;
  // At 75 degrees this model's heatmaps can form a false set that fits a
  // shallower rigid view (136 px off at heading 0): no rule on its answer
  // tells it from a right one. Only training images from such views cure that.
  for (double degrees : {45.0, 55.0, 65.0}) {
    for (double heading : {0.0, 2.0}) {
      const double tilt = degrees * M_PI / 180.0;
      const Eigen::Vector3d eye = tag.centroid() + 0.22 * Eigen::Vector3d(std::sin(tilt) * std::cos(heading),
                                                                        std::sin(tilt) * std::sin(heading), std::cos(tilt));
      const Pose oMc = lookAt(eye, tag.centroid(), 0.4);
      const RgbImage image = renderer.render(oMc);
      const Eigen::VectorXd truth = projectPoints(camera, oMc, tag.points()).pixels;
      const Observation seen = observer.observe({&image, std::nullopt, std::nullopt});
      if (degrees <= believedDeg) {
        EXPECT_TRUE(seen.found) << degrees << " degrees: " << seen.message;
      }
      if (!seen.found) {  // refused, with its reason: steeper than its training, or no rigid fit
        EXPECT_GT(degrees, believedDeg) << seen.message;
        continue;
      }
      ++found;
      EXPECT_LT((seen.pixels - truth).reshaped(2, 4).colwise().norm().maxCoeff(), 6.0) << degrees;
      for (Visibility v : seen.states) EXPECT_EQ(v, Visibility::Visible) << degrees;
    }
  }
  EXPECT_GE(found, 2);
  // A rules file can widen what it answers for, and it then answers for what it never learnt.
  ObserverRules trusting;
  trusting.beyondTrainingViewsDeg = 60.0;
  observer.setRules(trusting);
  EXPECT_DOUBLE_EQ(observer.rules().trainedViewAngleDeg, NeuralObserver::kUnrecordedTrainingViewAngleDeg);
  EXPECT_DOUBLE_EQ(observer.rules().viewLimitDeg(true), ObserverRules().maximumPlanarViewAngleDeg);
}

TEST(NeuralObserver, WrongModelsAreRefused) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera;
  // A controller model is not an observer.
  EXPECT_THROW(NeuralObserver(std::string(HYPERSERVO_RESOURCES) + "/models/apriltag_hpn.hsm", tag, camera), InputError);
  EXPECT_THROW(NeuralObserver("", tag, camera), InputError);
  // An observer for 5 keypoints is not one for the 4-corner tag.
  const fs::path dir = scratchFolder("hyperservo_observer_5");
  fs::create_directories(dir);
  const fs::path file = dir / "observer.hsm";
  ObserverNet net(ObserverSpec{"light", 5});
  ModelFile m;
  m.metadata = {{"format", "hyperservo-observer"}, {"backbone", "light"}, {"keypoints", 5}};
  net->exportTo(m);
  m.save(file.string());
  try {
    NeuralObserver(file.string(), tag, camera);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("finds 5 keypoints"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hyperservo
