// renderer.cpp: the tag's corners, holes and marks centred on the keypoints,
// tables under any face, and the GL context left clean.
#include "render/renderer.h"

#include "observe/observer.h"
#include "scene/episode_sampler.h"

#include <gtest/gtest.h>

#include <GL/osmesa.h>

#include <cmath>
#include <iostream>
#include <thread>

namespace hyperservo {
namespace {

// Centroid of dark pixels (gray < threshold) in a window around a pixel.
Eigen::Vector2d darkCentroid(const RgbImage& image, const Eigen::Vector2d& around, int radius, int threshold) {
  double sx = 0, sy = 0, sw = 0;
  for (int y = static_cast<int>(around.y()) - radius; y <= static_cast<int>(around.y()) + radius; ++y) {
    for (int x = static_cast<int>(around.x()) - radius; x <= static_cast<int>(around.x()) + radius; ++x) {
      if (x < 0 || y < 0 || x >= image.width || y >= image.height) continue;
      const std::uint8_t* p = image.pixel(x, y);
      const double gray = (p[0] + p[1] + p[2]) / 3.0;
      const double w = std::max(0.0, threshold - gray);
      sx += w * x, sy += w * y, sw += w;
    }
  }
  return {sx / sw, sy / sw};
}

class RendererSupersampling : public ::testing::TestWithParam<int> {};

TEST_P(RendererSupersampling, AprilTagCornersFoundWhereTheyProject) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera;
  Renderer renderer(camera, GetParam());
  renderer.setScene(buildScene(tag, {SceneKind::Plain, 0, {}}));
  auto observer = makeObserver("apriltag", tag, camera);
  const EpisodeSampler sampler(tag, camera, ProtocolConfig::simulation(), 5);
  double sum = 0, worst = 0, sumDx = 0, sumDy = 0;
  int found = 0, corners = 0;
  for (int i = 0; i < 40; ++i) {
    const Pose oMc = sampler.episode(i).oMd;  // 10-20 cm from the tag
    const RgbImage image = renderer.render(oMc);
    const Observation seen = observer->observe({&image, std::nullopt});
    ASSERT_TRUE(seen.found) << i << ": " << seen.message;
    ++found;
    const Projection truth = projectPoints(camera, oMc, tag.points());
    for (int k = 0; k < 4; ++k) {
      const double dx = seen.pixels(2 * k) - truth.pixels(2 * k), dy = seen.pixels(2 * k + 1) - truth.pixels(2 * k + 1);
      sumDx += dx, sumDy += dy;
      const double e = std::hypot(dx, dy);
      sum += e, worst = std::max(worst, e);
      ++corners;
    }
  }
  std::cout << "supersampling " << GetParam() << ": AprilTag corners on plain renders: mean " << sum / corners
            << " px, worst " << worst << " px, bias (" << sumDx / corners << ", " << sumDy / corners << ") over "
            << corners << " corners\n";
  EXPECT_EQ(found, 40);
  EXPECT_LT(sum / corners, 0.5);
}

INSTANTIATE_TEST_SUITE_P(Renderer, RendererSupersampling, ::testing::Values(1, 2));

TEST(Renderer, ChargingPortHolesAndHorseMarksAreCentredOnTheKeypoints) {
  const CameraModel camera;
  for (const char* name : {"charging_port", "toy_horse"}) {
    const ObjectModel object = ObjectModel::loadByNameOrPath(name);
    Renderer renderer(camera);
    renderer.setScene(buildScene(object, {SceneKind::Plain, 0, {}}));
    // Straight above the keypoints' centroid, 15 cm: every mark faces the camera.
    const Eigen::Vector3d c = object.centroid();
    const Pose oMc = lookAt(c + Eigen::Vector3d(0.0, 0.0, 0.15), c, 0.0);
    const RgbImage image = renderer.render(oMc);
    const Projection truth = projectPoints(camera, oMc, object.points());
    double worst = 0;
    for (std::size_t k = 0; k < object.size(); ++k) {
      const Eigen::Vector2d uv(truth.pixels(2 * k), truth.pixels(2 * k + 1));
      const Eigen::Vector2d seen = darkCentroid(image, uv, 12, 20);  // marks are ~10 px in radius here
      worst = std::max(worst, (seen - uv).norm());
      std::cout << "  " << object.keypoints[k].name << ": (" << (seen - uv).transpose() << ")\n";
    }
    std::printf("%s: worst mark centroid offset %.3f px\n", name, worst);
    EXPECT_LT(worst, 0.5) << name;
  }
}

TEST(Renderer, AnObjectStandingOnAnotherFaceHasTheTableAndTheLightUnderAndOverThatFace) {
  // The toy horse is modelled lying on its flank (-z); standing, its hooves (-y) rest on the table.
  const ObjectModel horse = ObjectModel::loadByNameOrPath("toy_horse");
  for (const Eigen::Vector3d& up : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(-1, 0, 0)}) {
    for (const SceneKind kind : {SceneKind::Plain, SceneKind::Lab}) {
      const RenderScene scene = buildScene(horse, {kind, 4, {}, up});
      const Eigen::Vector3f u = up.cast<float>();
      double lowestObject = 1e9, lowestTable = 1e9, highestTable = -1e9;
      for (std::size_t m = 1; m < scene.meshes.size(); ++m)
        for (const auto& p : scene.meshes[m].positions)
          lowestObject = std::min(lowestObject, static_cast<double>(p.dot(u)));
      for (const auto& p : scene.meshes[0].positions) {  // the table
        lowestTable = std::min(lowestTable, static_cast<double>(p.dot(u)));
        highestTable = std::max(highestTable, static_cast<double>(p.dot(u)));
      }
      EXPECT_NEAR(highestTable - lowestTable, 0.0, 1e-5)
          << up.transpose() << " " << sceneKindName(kind);  // flat across up
      EXPECT_NEAR(lowestTable, std::min(lowestObject, up.z() > 0.5 ? 0.0 : lowestObject), 1e-5) << up.transpose();
      for (const auto& n : scene.meshes[0].normals) EXPECT_GT(n.dot(u), 0.99f) << up.transpose();  // facing up
      EXPECT_GT(scene.light.direction.normalized().dot(u), 0.3f)
          << up.transpose() << " " << sceneKindName(kind);  // lit from above
    }
  }
}

// Mesa keeps one current context per thread for OSMesa and GLX alike: a
// renderer that left its context current on the caller's thread would take
// over the frames of a Qt window drawn on that thread (the workbench's crash).
TEST(Renderer, LeavesNoContextCurrentOnTheCallersThread) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera = CameraModel::defaultCamera();
  const EpisodeSpec e = EpisodeSampler(tag, camera, ProtocolConfig::simulation(), 3).episode(0);
  ASSERT_EQ(OSMesaGetCurrentContext(), nullptr);
  {
    Renderer renderer(camera);
    EXPECT_EQ(OSMesaGetCurrentContext(), nullptr);
    renderer.setScene(buildScene(tag, {SceneKind::Lab, 1, {}}));
    const RgbImage image = renderer.render(e.oMc0);
    EXPECT_EQ(OSMesaGetCurrentContext(), nullptr);
    EXPECT_TRUE(std::isfinite(renderer.surfaceDepth(camera.cx, camera.cy)));
    // The next frame from another thread is the one a second renderer draws on this thread.
    RgbImage fromThread;
    std::thread([&] { fromThread = renderer.render(e.oMc0); }).join();
    Renderer twin(camera);
    twin.setScene(buildScene(tag, {SceneKind::Lab, 1, {}}));
    EXPECT_EQ(twin.render(e.oMc0).data, image.data);
    EXPECT_EQ(twin.render(e.oMc0).data, fromThread.data);
    EXPECT_EQ(OSMesaGetCurrentContext(), nullptr);
  }
  EXPECT_EQ(OSMesaGetCurrentContext(), nullptr);
}

// The water cup: each keypoint lies on the surface the camera sees from a
// view on its side (the depth buffer there is the keypoint's depth), and the
// depth map is surfaceDepth's at every pixel.
TEST(Renderer, WaterCupKeypointsLieOnItsVisibleSurfaceAndTheDepthMapIsSurfaceDepths) {
  const ObjectModel cup = ObjectModel::loadByNameOrPath("water_cup");
  const CameraModel camera;
  Renderer renderer(camera);
  renderer.setScene(buildScene(cup, {SceneKind::Plain, 0, {}}));
  // From above the handle's side (its lower end hides under the loop), and
  // from above the far side (the handle hides behind the cup): the rim's
  // three points and the handle's two upper ones are in sight.
  const std::pair<Eigen::Vector3d, int> views[] = {{Eigen::Vector3d(0.22, 0.02, 0.2), 5},
                                                   {Eigen::Vector3d(-0.2, 0.03, 0.25), 3}};
  for (const auto& [eye, seen] : views) {
    const Pose oMc = lookAt(eye, cup.centroid(), 0.0);
    renderer.render(oMc);
    const Projection projection = projectPoints(camera, oMc, cup.points());
    int onSurface = 0;
    for (std::size_t k = 0; k < cup.size(); ++k) {
      const double depth = renderer.surfaceDepth(projection.pixels(2 * k), projection.pixels(2 * k + 1));
      if (std::abs(depth - projection.depths(static_cast<Eigen::Index>(k))) < 0.006) ++onSurface;
    }
    EXPECT_GE(onSurface, seen) << "eye " << eye.transpose();
    const std::vector<float> map = renderer.depthMap();
    ASSERT_EQ(map.size(), static_cast<std::size_t>(camera.width * camera.height));
    for (const Eigen::Vector2i pixel : {Eigen::Vector2i(320, 240), Eigen::Vector2i(100, 400), Eigen::Vector2i(5, 5)}) {
      EXPECT_FLOAT_EQ(map[pixel.y() * camera.width + pixel.x()],
                      static_cast<float>(renderer.surfaceDepth(pixel.x(), pixel.y())));
    }
  }
}

}  // namespace
}  // namespace hyperservo
