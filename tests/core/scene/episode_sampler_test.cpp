// episode_sampler.cpp: poses within the protocol's ranges that see every
// keypoint, one seed one set of episodes, paper-real headings.
#include "scene/episode_sampler.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

class Sampler : public ::testing::TestWithParam<std::string> {
 protected:
  ObjectModel object = ObjectModel::loadByNameOrPath(GetParam());
  CameraModel camera = CameraModel::defaultCamera();
  ProtocolConfig protocol = ProtocolConfig::simulation();
};

TEST_P(Sampler, PosesRespectTheRangesLookAtTheCentroidAndSeeEveryKeypoint) {
  EpisodeSampler sampler(object, camera, protocol, 11);
  const Eigen::Vector3d c = object.centroid();
  double minRoll = 10, maxRoll = -10;
  for (int i = 0; i < 300; ++i) {
    const EpisodeSpec e = sampler.episode(i);
    EXPECT_EQ(e.index, i);
    const Eigen::Vector3d d = e.oMd.translation() - c, s = e.oMc0.translation() - c;
    EXPECT_LE(std::abs(d.x()), 0.05);
    EXPECT_LE(std::abs(d.y()), 0.05);
    EXPECT_GE(d.z(), 0.10);
    EXPECT_LE(d.z(), 0.20);
    EXPECT_LE(std::abs(s.x()), 0.10);
    EXPECT_LE(std::abs(s.y()), 0.10);
    EXPECT_GE(s.z(), 0.20);
    EXPECT_LE(s.z(), 0.40);
    for (const Pose& M : {e.oMd, e.oMc0}) {
      // The optical axis passes through the centroid.
      const Eigen::Vector3d cC = M.inverse() * c;
      EXPECT_NEAR(cC.x(), 0.0, 1e-12);
      EXPECT_NEAR(cC.y(), 0.0, 1e-12);
      EXPECT_GT(cC.z(), 0.0);
      const Projection p = projectPoints(camera, M, object.points());
      EXPECT_TRUE(p.allInImage);
      EXPECT_TRUE(protocol.insideWorkspace(M.translation()));
    }
    // Roll: angle of the camera x axis about the optical axis, relative to
    // the roll-free look-at frame.
    const Pose base = lookAt(e.oMd.translation(), c, 0.0);
    const Eigen::Matrix3d R = base.rotation().transpose() * e.oMd.rotation();
    const double roll = std::atan2(R(1, 0), R(0, 0));
    minRoll = std::min(minRoll, roll);
    maxRoll = std::max(maxRoll, roll);
  }
  // Uniform over [-π, π): 300 draws reach both ends.
  EXPECT_LT(minRoll, -3.0);
  EXPECT_GT(maxRoll, 3.0);
}

TEST_P(Sampler, OneSeedGivesTheSameEpisodes) {
  EpisodeSampler a(object, camera, protocol, 5), b(object, camera, protocol, 5), other(object, camera, protocol, 6);
  for (int i : {0, 1, 17, 499}) {
    const EpisodeSpec x = a.episode(i), y = b.episode(i), z = other.episode(i);
    EXPECT_EQ(x.oMd.matrix(), y.oMd.matrix());
    EXPECT_EQ(x.oMc0.matrix(), y.oMc0.matrix());
    EXPECT_EQ(x.noiseSeed, y.noiseSeed);
    EXPECT_NE(x.oMd.matrix(), z.oMd.matrix());
  }
  // Episodes do not depend on the order they are drawn in.
  EXPECT_EQ(a.episode(3).oMc0.matrix(), b.episode(3).oMc0.matrix());
  EXPECT_NE(a.episode(3).oMc0.matrix(), a.episode(4).oMc0.matrix());
}

TEST_P(Sampler, PaperRealHoldsTheInitialHeadingNearTheDesiredOne) {
  const ProtocolConfig paper = ProtocolConfig::paperReal();
  EpisodeSampler sampler(object, camera, paper, 11);
  auto heading = [](const Pose& M) { return std::atan2(M.linear()(1, 0), M.linear()(0, 0)); };
  double largest = 0.0, desiredMin = 10, desiredMax = -10;
  for (int i = 0; i < 300; ++i) {
    const EpisodeSpec e = sampler.episode(i);
    const double d = heading(e.oMd);
    double offset = heading(e.oMc0) - d;
    offset = std::atan2(std::sin(offset), std::cos(offset));
    largest = std::max(largest, std::abs(offset));
    desiredMin = std::min(desiredMin, d);
    desiredMax = std::max(desiredMax, d);
    const Eigen::Vector3d s = e.oMc0.translation() - object.centroid();
    EXPECT_LE(std::abs(s.x()), paper.initialXY);
    EXPECT_GE(s.z(), paper.initialZ - paper.initialZSpread);
    EXPECT_TRUE(projectPoints(camera, e.oMc0, object.points()).allInImage);
    // Still looking at the centroid.
    EXPECT_NEAR((e.oMc0.inverse() * object.centroid()).head<2>().norm(), 0.0, 1e-9);
  }
  EXPECT_LE(largest, paper.initialRollOffsetRad + 1e-9);
  EXPECT_GT(largest, 0.8 * paper.initialRollOffsetRad);  // the range is used, not just its centre
  // Desired poses stay arbitrary in roll.
  EXPECT_LT(desiredMin, -3.0);
  EXPECT_GT(desiredMax, 3.0);
}

INSTANTIATE_TEST_SUITE_P(BuiltIns, Sampler, ::testing::Values("apriltag", "charging_port", "toy_horse"));

}  // namespace
}  // namespace hyperservo
