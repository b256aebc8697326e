// motion_labels.cpp: frames labelled from the robot's motion by the majority
// view, and what is not labelled.
#include "train/motion_labels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace hyperservo {
namespace {

// An approach like a servo episode's: from 30 cm, turning, down to 15 cm.
std::vector<Pose> approach(int frames) {
  std::vector<Pose> oMc;
  for (int i = 0; i < frames; ++i) {
    const double t = static_cast<double>(i) / (frames - 1);
    oMc.push_back(lookAt({0.06 * (1 - t), -0.04 + 0.05 * t, 0.30 - 0.15 * t}, {0.005 * t, 0, 0}, 0.8 * t - 0.4));
  }
  return oMc;
}

// The robot's fixed frame, somewhere away from the object.
const Pose kBaseMobject = [] {
  Pose p = Pose::Identity();
  p.linear() = thetaUToRotation(Eigen::Vector3d(0.3, -0.2, 1.1));
  p.translation() = Eigen::Vector3d(0.45, -0.1, 0.02);
  return p;
}();

double worstLabelErrorPx(const MotionLabels& labels, const std::vector<Eigen::VectorXd>& truth) {
  double worst = 0;
  for (std::size_t i = 0; i < truth.size(); ++i)
    worst = std::max(worst, (labels.pixels[i] - truth[i]).cwiseAbs().maxCoeff());
  return worst;
}

TEST(MotionLabels, FramesTheObserverMissedOrGotWrongAreLabelledByTheMajorityView) {
  const CameraModel camera = CameraModel::defaultCamera();
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const std::vector<Pose> oMc = approach(40);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<MotionLabelFrame> frames;
  std::vector<Eigen::VectorXd> truth;
  for (std::size_t i = 0; i < oMc.size(); ++i) {
    const Projection p = projectPoints(camera, oMc[i], tag.points());
    ASSERT_TRUE(p.allInImage);
    truth.push_back(p.pixels);
    MotionLabelFrame f;
    f.bMc = kBaseMobject * oMc[i];
    if (i % 8 == 3) {
      // Missed.
    } else if (i % 8 == 5) {
      // A quarter turn of the square's corners: a rigid view, the wrong one,
      // and every such frame agrees with the others like it.
      Eigen::VectorXd turned(8);
      for (int k = 0; k < 4; ++k) turned.segment<2>(2 * k) = p.pixels.segment<2>(2 * ((k + 1) % 4));
      f.observed = turned;
    } else {
      Eigen::VectorXd seen = p.pixels;
      for (Eigen::Index k = 0; k < seen.size(); ++k) seen(k) += noise(rng);
      f.observed = seen;
    }
    frames.push_back(f);
  }
  const MotionLabels labels = labelFromMotion(camera, tag, frames);
  ASSERT_TRUE(labels.found) << labels.message;
  EXPECT_EQ(labels.observedFrames, 35);
  EXPECT_EQ(labels.inlierFrames, 30);  // the 5 quarter turns disagree
  ASSERT_EQ(labels.pixels.size(), frames.size());
  // Every frame, the missed and the wrong ones too, within a pixel of the
  // truth: 30 views of 1 px noise average out.
  EXPECT_LT(worstLabelErrorPx(labels, truth), 1.0);
  EXPECT_LT((labels.bMo.translation() - kBaseMobject.translation()).norm(), 2e-3);
  EXPECT_LT(rotationAngle(kBaseMobject.inverse() * labels.bMo), 0.02);
}

TEST(MotionLabels, AnObjectTheObserverRarelyAgreesOnIsNotLabelled) {
  const CameraModel camera = CameraModel::defaultCamera();
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const std::vector<Pose> oMc = approach(20);
  std::vector<MotionLabelFrame> frames;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> anywhere(50.0, 400.0);
  for (std::size_t i = 0; i < oMc.size(); ++i) {
    MotionLabelFrame f;
    f.bMc = kBaseMobject * oMc[i];
    Eigen::VectorXd seen = projectPoints(camera, oMc[i], tag.points()).pixels;
    // Half the frames see something else: a random quadrilateral each time.
    if (i % 2 == 1)
      for (Eigen::Index k = 0; k < seen.size(); ++k) seen(k) = anywhere(rng);
    f.observed = seen;
    frames.push_back(f);
  }
  MotionLabelOptions strict;
  strict.minimumInlierShare = 0.6;
  const MotionLabels refused = labelFromMotion(camera, tag, frames, strict);
  EXPECT_FALSE(refused.found);
  EXPECT_EQ(refused.inlierFrames, 10);
  EXPECT_NE(refused.message.find("agree"), std::string::npos) << refused.message;
  EXPECT_TRUE(labelFromMotion(camera, tag, frames).found);  // half agree: the default share

  std::vector<MotionLabelFrame> few(frames.begin(), frames.begin() + 3);
  const MotionLabels tooFew = labelFromMotion(camera, tag, few);
  EXPECT_FALSE(tooFew.found);
  EXPECT_NE(tooFew.message.find("3 frames"), std::string::npos) << tooFew.message;
}

TEST(MotionLabels, AKeypointOutsideTheImageIsNotLabelled) {
  const CameraModel camera = CameraModel::defaultCamera();
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  std::vector<MotionLabelFrame> frames;
  for (const Pose& oMc : approach(10))
    frames.push_back({kBaseMobject * oMc, projectPoints(camera, oMc, tag.points()).pixels});
  // One more frame, unobserved, looking past the tag so that corners leave the image.
  const Pose aside = lookAt({0.0, 0.0, 0.1}, {0.06, 0.0, 0.0}, 0.0);
  frames.push_back({kBaseMobject * aside, std::nullopt});
  const MotionLabels labels = labelFromMotion(camera, tag, frames);
  ASSERT_TRUE(labels.found) << labels.message;
  const Projection truth = projectPoints(camera, aside, tag.points());
  int outside = 0;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d uv = truth.pixels.segment<2>(2 * k);
    if (camera.inImage(uv)) {
      EXPECT_LT((labels.pixels.back().segment<2>(2 * k) - uv).norm(), 1e-3);
    } else {
      ++outside;
      EXPECT_TRUE(std::isnan(labels.pixels.back()(2 * k)));
    }
  }
  EXPECT_GT(outside, 0);
  EXPECT_LT(outside, 4);
}

}  // namespace
}  // namespace hyperservo
