// keypoint_autoencoder.cpp: the KOVIS-style bottleneck and losses, and that
// keypoints learnt without labels follow what moves in the image.
#include "nn/keypoint_autoencoder.h"

#include "util/errors.h"

#include <gtest/gtest.h>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>

namespace hyperservo {
namespace {

// A bottleneck of one image with keypoints at `pixels` (input pixels), each present.
KeypointBottleneck bottleneckAt(const std::vector<std::array<float, 2>>& pixels, int width, int height) {
  KeypointBottleneck b;
  const auto count = static_cast<int64_t>(pixels.size());
  b.positions = torch::empty({1, count, 2});
  for (int64_t k = 0; k < count; ++k) {
    b.positions[0][k][0] = pixels[k][0];
    b.positions[0][k][1] = pixels[k][1];
  }
  b.presence = torch::ones({1, count});
  const int64_t h = height / kKeypointMapStride, w = width / kKeypointMapStride;
  b.maps = torch::zeros({1, count, h, w});
  for (int64_t k = 0; k < count; ++k) {
    const auto x = static_cast<int64_t>(pixels[k][0] / kKeypointMapStride);
    const auto y = static_cast<int64_t>(pixels[k][1] / kKeypointMapStride);
    b.maps[0][k][y][x] = 1.0;
  }
  b.gaussians = b.maps;
  return b;
}

TEST(KeypointAutoencoder, ShapesFollowTheSpec) {
  KeypointAutoencoder net(KeypointAutoencoderSpec{5});
  const KeypointBottleneck b = net->encode(torch::rand({2, 3, 96, 128}), 2.5);
  EXPECT_EQ(b.positions.sizes(), (std::vector<int64_t>{2, 5, 2}));
  EXPECT_EQ(b.presence.sizes(), (std::vector<int64_t>{2, 5}));
  EXPECT_EQ(b.maps.sizes(), (std::vector<int64_t>{2, 5, 24, 32}));
  EXPECT_EQ(net->decode(b.maps).sizes(), (std::vector<int64_t>{2, 3, 48, 64}));  // depth, background, one part
  // Positions lie inside the image; presence in 0..1.
  EXPECT_GE(b.positions.min().item<double>(), -0.5);
  EXPECT_LE(b.positions.select(2, 0).max().item<double>(), 127.5);
  EXPECT_LE(b.presence.max().item<double>(), 1.0);
}

TEST(KeypointAutoencoder, SeparationPunishesKeypointsOnOneSpotAndInsideThoseOffTheObject) {
  const int width = 160, height = 120;
  const torch::Tensor rebuilt = torch::zeros({1, 3, 60, 80});
  const torch::Tensor depth = torch::zeros({1, 1, 60, 80});
  torch::Tensor mask = torch::zeros({1, 60, 80}, torch::kLong);
  mask.narrow(1, 20, 20).narrow(2, 20, 20).fill_(1);  // the object: input pixels 40..80 both ways
  const UnsupervisedLoss together = unsupervisedKeypointLoss(bottleneckAt({{{50, 50}}, {{51, 50}}}, width, height),
                                                             rebuilt, depth, mask, 1.0, width, height);
  const UnsupervisedLoss apart = unsupervisedKeypointLoss(bottleneckAt({{{45, 45}}, {{75, 75}}}, width, height),
                                                          rebuilt, depth, mask, 1.0, width, height);
  const UnsupervisedLoss outside = unsupervisedKeypointLoss(bottleneckAt({{{10, 10}}, {{150, 110}}}, width, height),
                                                            rebuilt, depth, mask, 1.0, width, height);
  EXPECT_GT(together.separation.item<double>(), 5.0 * apart.separation.item<double>());
  EXPECT_NEAR(apart.inside.item<double>(), 0.0, 1e-9);
  EXPECT_GT(outside.inside.item<double>(), 0.01);
}

TEST(KeypointAutoencoder, TheHardestCellsAloneCountWhenTheBootstrapNarrows) {
  const torch::Tensor rebuilt = torch::zeros({1, 3, 60, 80});
  torch::Tensor depth = torch::zeros({1, 1, 60, 80});
  depth[0][0][0][0] = 10.0;  // one badly rebuilt cell
  const torch::Tensor mask = torch::zeros({1, 60, 80}, torch::kLong);
  const KeypointBottleneck b = bottleneckAt({{{50, 50}}, {{100, 80}}}, 160, 120);
  const double all = unsupervisedKeypointLoss(b, rebuilt, depth, mask, 1.0, 160, 120).depth.item<double>();
  const double hardest = unsupervisedKeypointLoss(b, rebuilt, depth, mask, 1.0 / 4800, 160, 120).depth.item<double>();
  EXPECT_NEAR(hardest, 9.5, 1e-5);  // smooth L1 of 10
  EXPECT_NEAR(all, 9.5 / 4800, 1e-6);
}

// Images of a bright square on a dark field at random places, with its class map
// and a flat depth: after a short training, the keypoints' mean follows the
// square, which no label ever named.
TEST(KeypointAutoencoder, LearntKeypointsFollowTheObjectWithoutLabels) {
  torch::manual_seed(3);
  const int count = 96, width = 128, height = 96, side = 20;
  torch::Tensor images = torch::full({count, 3, height, width}, 0.1);
  torch::Tensor mask = torch::zeros({count, height / 2, width / 2}, torch::kLong);
  std::vector<std::array<double, 2>> centres;
  for (int i = 0; i < count; ++i) {
    const int x = 8 + (i * 37) % (width - side - 16), y = 8 + (i * 53) % (height - side - 16);
    images[i].narrow(1, y, side).narrow(2, x, side).fill_(0.9);
    mask[i].narrow(0, y / 2, side / 2).narrow(1, x / 2, side / 2).fill_(1);
    centres.push_back({x + 0.5 * (side - 1), y + 0.5 * (side - 1)});
  }
  const torch::Tensor depth = torch::zeros({count, 1, height / 2, width / 2});
  // One keypoint: the square's place is all there is to tell.
  KeypointAutoencoder net(KeypointAutoencoderSpec{1});
  // How far each keypoint is from riding on the square: the RMS (input
  // pixels) of its offset from the square's centre about that offset's mean,
  // averaged over keypoints. 0 for a keypoint fixed on the square; a keypoint
  // that stays put scores the squares' own spread.
  auto meanError = [&] {
    net->eval();
    torch::NoGradGuard noGrad;
    const torch::Tensor positions = net->keypointPositions(images);  // [count, K, 2]
    double total = 0.0;
    for (int64_t k = 0; k < positions.size(1); ++k) {
      Eigen::MatrixXd offsets(count, 2);
      for (int i = 0; i < count; ++i) {
        offsets(i, 0) = positions[i][k][0].item<double>() - centres[i][0];
        offsets(i, 1) = positions[i][k][1].item<double>() - centres[i][1];
      }
      total += std::sqrt((offsets.rowwise() - offsets.colwise().mean()).rowwise().squaredNorm().mean());
    }
    net->train();
    return total / static_cast<double>(positions.size(1));
  };
  const double untrained = meanError();
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(2e-3));
  const int batch = 16, steps = 60;
  for (int step = 0; step < steps; ++step) {
    const torch::Tensor index = torch::randint(count, {batch}, torch::kLong);
    const KeypointBottleneck b = net->encode(images.index_select(0, index), 1.5);
    const UnsupervisedLoss loss = unsupervisedKeypointLoss(b, net->decode(b.maps), depth.index_select(0, index),
                                                           mask.index_select(0, index), 1.0, width, height);
    optimizer.zero_grad();
    loss.total.backward();
    optimizer.step();
  }
  const double trained = meanError();
  std::printf("keypoints off the square: untrained %.1f px, trained %.1f px\n", untrained, trained);
  EXPECT_LT(trained, 0.2 * untrained);
  EXPECT_LT(trained, 4.0);  // 0.7 px when written
}

// A bright pixel of a turned image lies where turnedPositions puts it.
TEST(KeypointAutoencoder, ATurnedImageAndItsTurnedPositionsAgree) {
  const int width = 128, height = 96;
  torch::Tensor image = torch::zeros({1, 3, height, width});
  image[0].narrow(1, 30, 2).narrow(2, 80, 2).fill_(1.0);  // a 2 x 2 spot at x 80.5, y 30.5
  for (double angle : {0.5, M_PI / 2, -2.0}) {
    const torch::Tensor angles = torch::tensor({angle});
    const torch::Tensor turned = turnedImages(image, angles)[0][0];
    const torch::Tensor ys = torch::arange(height).view({height, 1}).to(torch::kFloat32);
    const torch::Tensor xs = torch::arange(width).view({1, width}).to(torch::kFloat32);
    const double mass = turned.sum().item<double>();
    const double x = (turned * xs).sum().item<double>() / mass, y = (turned * ys).sum().item<double>() / mass;
    const torch::Tensor expected =
        turnedPositions(torch::tensor({80.5f, 30.5f}).view({1, 1, 2}), angles, width, height);
    EXPECT_NEAR(x, expected[0][0][0].item<double>(), 0.3) << angle;
    EXPECT_NEAR(y, expected[0][0][1].item<double>(), 0.3) << angle;
  }
  // The loss: 0 for agreeing keypoints, in image halves otherwise.
  const torch::Tensor p = torch::tensor({10.0f, 20.0f}).view({1, 1, 2});
  EXPECT_NEAR(turnEquivarianceLoss(p, p, width, height).item<double>(), 0.0, 1e-12);
  EXPECT_NEAR(turnEquivarianceLoss(p + torch::tensor({64.0f, 0.0f}).view({1, 1, 2}), p, width, height).item<double>(),
              1.0, 1e-6);
}

// Six cameras (640 x 480 seen at 128 x 96) that look at the object's origin
// from different sides, and the input pixels [6, K, 2] where they see `points`.
struct SixViews {
  ViewPoses views;
  torch::Tensor pixels;
};
SixViews sixViewsOf(const std::vector<Eigen::Vector3d>& points) {
  SixViews out;
  ViewPoses& views = out.views;
  views.fx = views.fy = 415.7;
  views.cx = 320.0;
  views.cy = 240.0;
  views.cameraPerInputX = views.cameraPerInputY = 5.0;
  const std::vector<Eigen::Vector3d> centres = {{0.0, 0.0, 0.3},   {0.15, 0.0, 0.25}, {0.0, -0.2, 0.2},
                                                {-0.1, 0.1, 0.28}, {0.2, 0.2, 0.15},  {-0.05, -0.1, 0.35}};
  const auto count = static_cast<int64_t>(centres.size());
  const auto keypoints = static_cast<int64_t>(points.size());
  views.rotations = torch::empty({count, 3, 3});
  views.centres = torch::empty({count, 3});
  out.pixels = torch::empty({count, keypoints, 2});
  for (int64_t i = 0; i < count; ++i) {
    // Each camera's columns are its axes in the object's frame.
    const Eigen::Vector3d forward = -centres[i].normalized();
    const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitY()).normalized();
    const Eigen::Vector3d down = forward.cross(right);
    Eigen::Matrix3d oRc;
    oRc << right, down, forward;
    for (int r = 0; r < 3; ++r) {
      views.centres[i][r] = centres[i][r];
      for (int c = 0; c < 3; ++c) views.rotations[i][r][c] = oRc(r, c);
    }
    for (int64_t k = 0; k < keypoints; ++k) {
      const Eigen::Vector3d inCamera = oRc.transpose() * (points[k] - centres[i]);
      out.pixels[i][k][0] = (views.fx * inCamera.x() / inCamera.z() + views.cx + 0.5) / 5.0 - 0.5;
      out.pixels[i][k][1] = (views.fy * inCamera.y() / inCamera.z() + views.cy + 0.5) / 5.0 - 0.5;
    }
  }
  return out;
}

// Detections that are one object point's projections agree; a keypoint
// fixed off the centre of images that look at different sides, or one detection off, does not.
TEST(KeypointAutoencoder, MultiViewConsistencyHoldsForAPointOfTheObjectAlone) {
  const int width = 128, height = 96;
  const SixViews six = sixViewsOf({Eigen::Vector3d(0.01, -0.02, 0.03)});
  const ViewPoses& views = six.views;
  const torch::Tensor& onThePoint = six.pixels;
  const int64_t count = onThePoint.size(0);
  EXPECT_LT(multiViewConsistencyLoss(onThePoint, triangulatedObjectPoints(onThePoint, views), views, width, height)
                .item<double>(),
            1e-8);
  torch::Tensor oneOff = onThePoint.clone();
  oneOff[2][0][0] += 4.0;  // 4 input pixels, 0.0625 image halves
  const double off =
      multiViewConsistencyLoss(oneOff, triangulatedObjectPoints(oneOff, views), views, width, height).item<double>();
  EXPECT_GT(off, 1e-4);
  EXPECT_LT(off, 0.0625 * 0.0625);
  const torch::Tensor fixedInTheImage = torch::tensor({20.0f, 15.0f}).view({1, 1, 2}).repeat({count, 1, 1});
  EXPECT_GT(
      multiViewConsistencyLoss(fixedInTheImage, triangulatedObjectPoints(fixedInTheImage, views), views, width, height)
          .item<double>(),
      10.0 * off);
}

// The rays of two object points' projections meet at those points; the spread
// is near 1 for two keypoints on one point, and its gradient on the
// detections moves their points apart.
TEST(KeypointAutoencoder, ObjectSpreadPushesTwoKeypointsOnOnePointApart) {
  const Eigen::Vector3d first(0.01, -0.02, 0.03), second(-0.03, 0.02, 0.05);
  const SixViews apart = sixViewsOf({first, second});
  const torch::Tensor points = triangulatedObjectPoints(apart.pixels, apart.views);
  for (int r = 0; r < 3; ++r) {
    EXPECT_NEAR(points[0][r].item<double>(), first[r], 1e-4);
    EXPECT_NEAR(points[1][r].item<double>(), second[r], 1e-4);
  }
  // Each view counts the pair's offset across its line of sight to their middle.
  const double scale = 0.02;
  double expected = 0.0;
  const int64_t views = apart.views.centres.size(0);
  for (int64_t i = 0; i < views; ++i) {
    const Eigen::Vector3d centre(apart.views.centres[i][0].item<double>(), apart.views.centres[i][1].item<double>(),
                                 apart.views.centres[i][2].item<double>());
    const Eigen::Vector3d sight = (0.5 * (first + second) - centre).normalized();
    const Eigen::Vector3d offset = second - first;
    expected += std::exp(-(offset - offset.dot(sight) * sight).norm() / scale) / static_cast<double>(views);
  }
  EXPECT_NEAR(objectPointSpreadLoss(points, apart.views.centres, scale).item<double>(), expected, 1e-3);

  torch::Tensor together = sixViewsOf({first, first}).pixels;
  together.select(1, 1).add_(0.05);  // two detections a twentieth of a pixel apart
  together.requires_grad_(true);
  const torch::Tensor spread =
      objectPointSpreadLoss(triangulatedObjectPoints(together, apart.views), apart.views.centres, scale);
  EXPECT_GT(spread.item<double>(), 0.9);
  spread.backward();
  const torch::Tensor stepped = (together - 20.0 * together.grad()).detach();
  const torch::Tensor movedPoints = triangulatedObjectPoints(stepped, apart.views);
  const torch::Tensor startPoints = triangulatedObjectPoints(together.detach(), apart.views);
  EXPECT_GT((movedPoints[0] - movedPoints[1]).norm().item<double>(),
            2.0 * (startPoints[0] - startPoints[1]).norm().item<double>());
}

TEST(KeypointAutoencoder, ObjectBreadthPushesThreeKeypointsOnOneLineOffIt) {
  const Eigen::Vector3d a(-0.03, 0.0, 0.02), b(0.0, 0.0, 0.02), c(0.03, 0.0, 0.02), off(0.0, 0.02, 0.0);
  const Eigen::Vector3d apex = b + off;
  // A triangle: each view's narrower extent across its line of sight, from Eigen.
  const SixViews triangle = sixViewsOf({a, apex, c});
  const torch::Tensor points = triangulatedObjectPoints(triangle.pixels, triangle.views);
  const double scale = 0.02;
  double expected = 0.0;
  const int64_t views = triangle.views.centres.size(0);
  const Eigen::Vector3d mean = (a + apex + c) / 3.0;
  for (int64_t i = 0; i < views; ++i) {
    const Eigen::Vector3d centre(triangle.views.centres[i][0].item<double>(),
                                 triangle.views.centres[i][1].item<double>(),
                                 triangle.views.centres[i][2].item<double>());
    const Eigen::Vector3d sight = (mean - centre).normalized();
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3d& p : {a, apex, c}) {
      const Eigen::Vector3d offset = p - mean;
      const Eigen::Vector3d across = offset - offset.dot(sight) * sight;
      covariance += across * across.transpose() / 3.0;
    }
    const double narrower = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance).eigenvalues()(1);
    expected += std::exp(-std::sqrt(narrower + 1e-6) / scale) / static_cast<double>(views);
  }
  EXPECT_NEAR(objectPointBreadthLoss(points, triangle.views.centres, scale).item<double>(), expected, 1e-3);

  // Three on one line, the middle a millimetre off it: the gradient moves it further off.
  const Eigen::Vector3d nearlyOnTheLine = b + 0.05 * off;
  torch::Tensor lined = sixViewsOf({a, nearlyOnTheLine, c}).pixels.clone().requires_grad_(true);
  const torch::Tensor breadth =
      objectPointBreadthLoss(triangulatedObjectPoints(lined, triangle.views), triangle.views.centres, scale);
  EXPECT_GT(breadth.item<double>(), 0.9);
  breadth.backward();
  auto offLine = [&](const torch::Tensor& pixels) {
    const torch::Tensor p = triangulatedObjectPoints(pixels, triangle.views);
    return (p[1] - 0.5 * (p[0] + p[2])).norm().item<double>();
  };
  EXPECT_GT(offLine((lined - 40.0 * lined.grad()).detach()), 1.5 * offLine(lined.detach()));
}

TEST(KeypointAutoencoder, MetadataOfAnotherModelOrABadFieldNamesTheFile) {
  try {
    keypointAutoencoderSpecFromMetadata({{"format", "hyperservo-observer"}}, "m.hsm");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("m.hsm: not an unsupervised observer model"), std::string::npos);
  }
  try {
    keypointAutoencoderSpecFromMetadata({{"format", kUnsupervisedObserverFormat}, {"keypoints", -2}}, "m.hsm");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("metadata.keypoints"), std::string::npos);
  }
}

}  // namespace
}  // namespace hyperservo
