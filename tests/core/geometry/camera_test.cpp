// camera.cpp: the pinhole projection, visibility, the interaction matrix,
// distortion, and camera files read, refused and written.
#include "geometry/camera.h"

#include "util/errors.h"
#include "util/json_io.h"
#include "util/resources.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

std::string writeTemp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / ("hyperservo_camera_" + name);
  std::ofstream(path) << text;
  return path.string();
}

std::string errorOf(const std::string& text) {
  try {
    CameraModel::load(writeTemp("bad.json", text));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Camera, DefaultFileHasTheDesignValues) {
  const CameraModel c = CameraModel::load(resourcePath("cameras/default.json"));
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
  EXPECT_DOUBLE_EQ(c.fx, 415.7);
  EXPECT_DOUBLE_EQ(c.fy, 415.7);
  EXPECT_DOUBLE_EQ(c.cx, 320.0);
  EXPECT_DOUBLE_EQ(c.cy, 240.0);
  EXPECT_FALSE(c.hasDistortion());
  // A 60° vertical field of view: fy = (480 / 2) / tan(30°).
  EXPECT_NEAR(c.fy, 240.0 / std::tan(30.0 * M_PI / 180.0), 0.05);
}

TEST(Camera, ProjectsKnownPoints) {
  const CameraModel c = CameraModel::defaultCamera();
  const auto centre = c.project({0, 0, 1});
  ASSERT_TRUE(centre);
  EXPECT_DOUBLE_EQ(centre->x(), 320.0);
  EXPECT_DOUBLE_EQ(centre->y(), 240.0);
  const auto p = c.project({0.1, -0.05, 0.5});
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->x(), 320.0 + 415.7 * 0.2, 1e-12);
  EXPECT_NEAR(p->y(), 240.0 - 415.7 * 0.1, 1e-12);
  EXPECT_FALSE(c.project({0, 0, -1}));
  EXPECT_FALSE(c.project({0, 0, 0}));
}

TEST(Camera, ProjectPointsReportsVisibility) {
  const CameraModel c = CameraModel::defaultCamera();
  const std::vector<Eigen::Vector3d> points{{0, 0, 0}, {0.05, 0, 0}, {0, 0.05, 0}};
  Pose oMc = Pose::Identity();
  oMc.translation() = Eigen::Vector3d(0, 0, -0.3);  // camera 0.3 m in front, looking along +z
  Projection p = projectPoints(c, oMc, points);
  EXPECT_TRUE(p.allInImage);
  EXPECT_NEAR(p.depths(1), 0.3, 1e-15);
  EXPECT_NEAR(p.pixels(2), 320.0 + 415.7 * 0.05 / 0.3, 1e-9);
  oMc.translation() = Eigen::Vector3d(0, 0, 0.3);  // now the points are behind
  p = projectPoints(c, oMc, points);
  EXPECT_FALSE(p.allInFront);
  EXPECT_FALSE(p.allInImage);
  oMc.translation() = Eigen::Vector3d(-0.5, 0, -0.3);  // in front but far to the side
  p = projectPoints(c, oMc, points);
  EXPECT_TRUE(p.allInFront);
  EXPECT_FALSE(p.allInImage);
}

// d(x, y)/dt = L [v; w] for a camera moving with body twist [v; w].
TEST(Camera, InteractionMatrixMatchesNumericalDifferentiation) {
  const Eigen::Vector3d cP(0.04, -0.07, 0.35);
  const Eigen::Matrix<double, 2, 6> L = pointInteractionMatrix(cP.x() / cP.z(), cP.y() / cP.z(), cP.z());
  const double h = 1e-6;
  for (int k = 0; k < 6; ++k) {
    Twist e = Twist::Zero();
    e(k) = 1.0;
    auto normalized = [&](double t) {
      const Eigen::Vector3d moved = se3Exp(e, t).inverse() * cP;  // point in the moved camera
      return Eigen::Vector2d(moved.x() / moved.z(), moved.y() / moved.z());
    };
    const Eigen::Vector2d derivative = (normalized(h) - normalized(-h)) / (2 * h);
    EXPECT_NEAR((derivative - L.col(k)).norm(), 0.0, 1e-7) << "column " << k;
  }
}

TEST(Camera, DistortionRoundTrip) {
  CameraModel c = CameraModel::defaultCamera();
  c.distortion = {-0.2, 0.05, 0.001, -0.002, 0.0};
  const Eigen::Vector3d cP(0.1, 0.07, 0.4);
  const auto uv = c.project(cP);
  ASSERT_TRUE(uv);
  EXPECT_GT((*uv - Eigen::Vector2d(320 + 415.7 * 0.25, 240 + 415.7 * 0.175)).norm(), 1.0);
  const Eigen::Vector2d x = c.pixelToNormalized(*uv);
  EXPECT_NEAR(x.x(), 0.25, 1e-9);
  EXPECT_NEAR(x.y(), 0.175, 1e-9);
}

TEST(Camera, BadFilesNameTheField) {
  EXPECT_NE(errorOf("{").find("not valid JSON"), std::string::npos);
  EXPECT_NE(errorOf(R"({"width":640,"height":480,"fx":415.7,"cx":320,"cy":240})").find("fy: missing"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"width":640,"height":480,"fx":"big","fy":1,"cx":320,"cy":240})").find("fx: expected a number"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"width":0,"height":480,"fx":1,"fy":1,"cx":320,"cy":240})").find("width"), std::string::npos);
  EXPECT_NE(errorOf(R"({"width":640,"height":480,"fx":-3,"fy":1,"cx":320,"cy":240})").find("fx: expected a positive"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"width":640,"height":480,"fx":1,"fy":1,"cx":320,"cy":1e999})").find("cy: expected a finite"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"width":640,"height":480,"fx":1,"fy":1,"cx":320,"cy":2,"distortion":[1,2]})")
                .find("distortion: expected 5"),
            std::string::npos);
  EXPECT_NE(errorOf("[]").find("expected an object"), std::string::npos);
  EXPECT_THROW(CameraModel::load("/nonexistent/camera.json"), InputError);
}

TEST(Camera, JsonRoundTrip) {
  CameraModel c = CameraModel::defaultCamera();
  c.fx = 500;
  c.distortion = {0.1, 0, 0, 0, 0};
  const CameraModel back = CameraModel::load(writeTemp("rt.json", c.toJson()));
  EXPECT_DOUBLE_EQ(back.fx, 500);
  EXPECT_DOUBLE_EQ(back.distortion[0], 0.1);
}

}  // namespace
}  // namespace hyperservo
