// geometry/pnp.h: the pose of known points from their exact projections, P3P's
// solutions for three points, and no pose where a pixel is missing.
#include "geometry/pnp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace hyperservo {
namespace {

Pose cameraPose() {
  Pose cMo = Pose::Identity();
  cMo.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.3, -1.0, 0.5).normalized()).toRotationMatrix();
  cMo.translation() = Eigen::Vector3d(0.02, -0.01, 0.3);
  return cMo;
}

Eigen::VectorXd pixelsOf(const CameraModel& camera, const Pose& cMo, const std::vector<Eigen::Vector3d>& points) {
  Eigen::VectorXd pixels(2 * points.size());
  for (std::size_t i = 0; i < points.size(); ++i) pixels.segment<2>(2 * i) = *camera.project(cMo * points[i]);
  return pixels;
}

TEST(Pnp, RecoversThePoseOfFourOrMorePointsFromTheirProjections) {
  const CameraModel camera;
  const std::vector<Eigen::Vector3d> points = {
      {0, 0, 0}, {0.05, 0, 0}, {0.05, 0.04, 0.01}, {0, 0.04, 0.02}, {0.02, 0.02, 0.03}};
  const Pose truth = cameraPose();
  const std::optional<Pose> cMo = estimatePose(camera, points, pixelsOf(camera, truth, points));
  ASSERT_TRUE(cMo);
  EXPECT_LT((cMo->translation() - truth.translation()).norm(), 1e-6);
  EXPECT_LT(rotationAngle(cMo->inverse() * truth), 1e-6);
  EXPECT_EQ(estimatePoses(camera, points, pixelsOf(camera, truth, points)).size(), 1u);
}

TEST(Pnp, ThreePointsGiveP3PsSolutionsWithTheTrueOneAmongThem) {
  const CameraModel camera;
  const std::vector<Eigen::Vector3d> points = {{0, 0, 0}, {0.05, 0, 0}, {0.01, 0.04, 0.0}};
  const Pose truth = cameraPose();
  const std::vector<Pose> poses = estimatePoses(camera, points, pixelsOf(camera, truth, points));
  ASSERT_GE(poses.size(), 1u);
  EXPECT_LE(poses.size(), 4u);
  double closest = std::numeric_limits<double>::infinity();
  for (const Pose& p : poses) closest = std::min(closest, (p.translation() - truth.translation()).norm());
  EXPECT_LT(closest, 1e-5);
}

TEST(Pnp, AMissingPixelGivesNoPose) {
  const CameraModel camera;
  const std::vector<Eigen::Vector3d> points = {{0, 0, 0}, {0.05, 0, 0}, {0.05, 0.04, 0.01}, {0, 0.04, 0.02}};
  Eigen::VectorXd pixels = pixelsOf(camera, cameraPose(), points);
  pixels(3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(estimatePose(camera, points, pixels));
  EXPECT_TRUE(estimatePoses(camera, points, pixels).empty());
}

}  // namespace
}  // namespace hyperservo
