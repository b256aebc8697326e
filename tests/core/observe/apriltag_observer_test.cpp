// apriltag_observer.cpp: libapriltag finds the rendered tag's corners where
// they project, finds nothing in an image without the tag, and refuses an
// object that is not a tag.
#include "observe/apriltag_observer.h"

#include "render/renderer.h"
#include "util/errors.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

TEST(AprilTagObserver, FindsTheRenderedTagsCornersWhereTheyProject) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera = CameraModel::defaultCamera();
  Renderer renderer(camera);
  renderer.setScene(buildScene(tag, {SceneKind::Plain, 0, {}}));
  AprilTagObserver observer(tag, camera);
  for (const Pose& oMc :
       {lookAt({0.02, -0.03, 0.3}, tag.centroid(), 0.5), lookAt({-0.05, 0.04, 0.22}, tag.centroid(), -2.0)}) {
    const RgbImage image = renderer.render(oMc);
    ObserverInput input;
    input.image = &image;
    const Observation seen = observer.observe(input);
    ASSERT_TRUE(seen.found);
    const Eigen::VectorXd truth = projectPoints(camera, oMc, tag.points()).pixels;
    EXPECT_LT((seen.pixels - truth).cwiseAbs().maxCoeff(), 1.5) << (seen.pixels - truth).transpose();
  }
  // Looking away from the tag: the table alone.
  const RgbImage away = renderer.render(lookAt({0.4, 0.4, 0.3}, {0.8, 0.8, 0.0}, 0.0));
  ObserverInput input;
  input.image = &away;
  EXPECT_FALSE(observer.observe(input).found);
}

TEST(AprilTagObserver, AnObjectThatIsNotATagIsRefusedNamingTheObserver) {
  try {
    AprilTagObserver observer(ObjectModel::loadByNameOrPath("toy_horse"), CameraModel::defaultCamera());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "observer");
    EXPECT_NE(std::string(e.what()).find("is not an AprilTag"), std::string::npos);
  }
}

}  // namespace
}  // namespace hyperservo
