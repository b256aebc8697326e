// images_in_the_loop.cpp: each pose rendered and read by a real observer (the
// AprilTag detector) gives the keypoints where they project, nothing where the
// tag is out of view, and, with a registration, counted registered frames.
#include "eval/images_in_the_loop.h"

#include <gtest/gtest.h>

#include "observe/apriltag_observer.h"
#include "observe/desired_registration.h"
#include "render/renderer.h"

namespace hyperservo {
namespace {

struct RenderedTag {
  CameraModel camera = CameraModel::defaultCamera();
  ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  Renderer renderer{camera};
  AprilTagObserver observer{tag, camera};
  RenderedTag() { renderer.setScene(buildScene(tag, {SceneKind::Lab, 2, {}})); }

  double largestErrorPx(const Eigen::VectorXd& pixels, const Pose& oMc) const {
    const Projection truth = projectPoints(camera, oMc, tag.points());
    return (pixels - truth.pixels).cwiseAbs().maxCoeff();
  }
};

TEST(ImagesInTheLoop, TheObserverFindsTheKeypointsWhereTheyProject) {
  RenderedTag scene;
  EpisodeOptions options;
  observeRenderedImages(options, scene.renderer, scene.observer);
  ASSERT_TRUE(options.observe);
  EXPECT_FALSE(options.observeDesired);
  const Pose oMc = lookAt({0.03, -0.02, 0.25}, {0, 0, 0}, 0.4);
  const std::optional<Eigen::VectorXd> seen = options.observe(oMc, std::nullopt);
  ASSERT_TRUE(seen.has_value());
  EXPECT_LT(scene.largestErrorPx(*seen, oMc), 1.5);
}

TEST(ImagesInTheLoop, ATagOutOfViewGivesNoKeypoints) {
  RenderedTag scene;
  EpisodeOptions options;
  observeRenderedImages(options, scene.renderer, scene.observer);
  const Pose awayFromTheTag = lookAt({0.3, 0.3, 0.25}, {0.6, 0.6, 0.0}, 0.0);
  EXPECT_FALSE(options.observe(awayFromTheTag, std::nullopt).has_value());
}

TEST(ImagesInTheLoop, WithARegistrationEachFrameIsRegisteredAgainstTheDesiredImage) {
  RenderedTag scene;
  DesiredImageRegistration registration(scene.camera, scene.tag);
  RegistrationCounts counts;
  EpisodeOptions options;
  observeRenderedImages(options, scene.renderer, scene.observer, &registration, &counts);
  ASSERT_TRUE(options.observeDesired);
  const Pose oMd = lookAt({0.02, 0.01, 0.22}, {0, 0, 0}, -0.2);
  const std::optional<Eigen::VectorXd> desired = options.observeDesired(oMd, std::nullopt);
  ASSERT_TRUE(desired.has_value());
  EXPECT_LT(scene.largestErrorPx(*desired, oMd), 1.5);
  // A frame a little off the desired pose: registered, and near the truth.
  const Pose oMc = lookAt({0.024, 0.008, 0.222}, {0, 0, 0}, -0.18);
  const std::optional<Eigen::VectorXd> seen = options.observe(oMc, desired);
  ASSERT_TRUE(seen.has_value());
  EXPECT_LT(scene.largestErrorPx(*seen, oMc), 1.5);
  EXPECT_EQ(counts.observedFrames, 1);
  EXPECT_EQ(counts.registeredFrames, 1);
  EXPECT_EQ(counts.bridgedFrames, 0);
}

}  // namespace
}  // namespace hyperservo
