// observer.cpp: observers by name (the factory the pages take), and names or
// models that do not fit refused naming their field.
#include "observe/observer.h"

#include "util/errors.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

TEST(Observer, TheGroundTruthObserverProjectsTheObjectAtTheTruePose) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera = CameraModel::defaultCamera();
  const Pose oMc = lookAt({0.03, -0.02, 0.3}, tag.centroid(), 0.4);
  for (const ObserverFactory& make : {ObserverFactory(standardObserverFactory())}) {
    const std::unique_ptr<Observer> observer = make("gt", tag, camera, "");
    ObserverInput input;
    input.oMc = oMc;
    const Observation seen = observer->observe(input);
    ASSERT_TRUE(seen.found);
    EXPECT_TRUE(seen.pixels.isApprox(projectPoints(camera, oMc, tag.points()).pixels, 1e-12));
  }
  const std::vector<std::string> names = observerNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "neural"), names.end());
}

TEST(Observer, AnUnknownNameOrAModelForAnObserverThatTakesNoneNamesItsField) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const CameraModel camera = CameraModel::defaultCamera();
  try {
    makeObserver("sift", tag, camera);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "observer");
    EXPECT_NE(std::string(e.what()).find("unknown observer \"sift\""), std::string::npos);
  }
  try {
    makeObserver("apriltag", tag, camera, "model.hsm");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "observer_model");
  }
  // The AprilTag detector only for tags.
  EXPECT_THROW(makeObserver("apriltag", ObjectModel::loadByNameOrPath("charging_port"), camera), InputError);
}

}  // namespace
}  // namespace hyperservo
