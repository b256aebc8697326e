// observer_network.cpp: the spatial softmax, auto exposure, both backbones'
// heatmaps and strides, windowed passes and the inference copy.
#include "nn/observer_network.h"

#include "data/synthetic_dataset.h"
#include "observe/heatmap_decoding.h"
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
  for (const auto& [backbone, stride] :
       std::vector<std::pair<std::string, int>>{{"light", 4}, {"light", 8}, {"resnet18", 8}}) {
    ObserverSpec spec{backbone, 4};
    spec.stride = stride;
    ObserverNet net(spec);
    net->eval();
    torch::NoGradGuard noGrad;
    const torch::Tensor x = torch::rand({1, 3, 240, 320});
    const torch::Tensor full = net->forward(x);
    // Inside the map, on its edges and corners, one cell, past the map.
    const std::vector<HeatmapWindow> windows = {
        {10, 8, 30, 22}, {0, 0, 12, 9}, {50, 40, 80, 60}, {33, 17, 34, 18}, {-5, 20, 200, 25}};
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
      EXPECT_TRUE(torch::allclose(windowed.slice(3, 5, 17).slice(2, 4, 13), expected.slice(3, 5, 17).slice(2, 4, 13),
                                  1e-4, 1e-5))
          << "stride " << stride;
    }
  }
}

}  // namespace
}  // namespace hyperservo
