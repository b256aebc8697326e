// collision_scene.cpp: the camera against the table and the object, and the
// twist integration.
#include "scene/collision_scene.h"

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

Pose cameraAt(double x, double y, double z) {
  return lookAt({x, y, z}, {x, y, 0.0}, 0.0);  // looking straight down
}

TEST(CollisionScene, CameraAboveTheObjectTouchesNothing) {
  CollisionScene scene(ObjectModel::loadByNameOrPath("apriltag"));
  scene.setCameraPose(cameraAt(0, 0, 0.15));
  EXPECT_FALSE(scene.cameraInCollision());
  scene.setCameraPose(cameraAt(0, 0, 0.03));  // 3 cm above a 2 mm plate, radius 2 cm
  EXPECT_FALSE(scene.cameraInCollision());
}

TEST(CollisionScene, CameraTouchingTableOrObjectCollides) {
  CollisionScene scene(ObjectModel::loadByNameOrPath("apriltag"));
  scene.setCameraPose(cameraAt(0, 0, 0.015));  // sphere reaches into the tag plate
  EXPECT_TRUE(scene.cameraInCollision());
  scene.setCameraPose(cameraAt(0.2, 0.2, 0.01));  // far from the tag, into the table
  EXPECT_TRUE(scene.cameraInCollision());
  scene.setCameraPose(cameraAt(0.2, 0.2, 0.03));
  EXPECT_FALSE(scene.cameraInCollision());

  CollisionScene horse(ObjectModel::loadByNameOrPath("toy_horse"));
  horse.setCameraPose(cameraAt(0.07, 0.045, 0.05));  // horse body reaches 4 cm
  EXPECT_TRUE(horse.cameraInCollision());
  horse.setCameraPose(cameraAt(0.07, 0.045, 0.07));
  EXPECT_FALSE(horse.cameraInCollision());
}

TEST(CollisionScene, IntegrateAppliesTheBodyTwistExponential) {
  CollisionScene scene(ObjectModel::loadByNameOrPath("apriltag"));
  const Pose start = cameraAt(0.01, 0.02, 0.3);
  scene.setCameraPose(start);
  Twist v;
  v << 0.1, -0.05, 0.15, 0.02, -0.1, 0.15;
  scene.integrate(v, 0.1);
  const Pose expected = start * se3Exp(v, 0.1);
  EXPECT_NEAR((scene.cameraPose().matrix() - expected.matrix()).norm(), 0.0, 1e-15);
  // Moving down along the optical axis (+z of a camera looking down) until the table.
  scene.setCameraPose(cameraAt(0.2, 0.0, 0.1));
  Twist down = Twist::Zero();
  down(2) = 0.15;
  int steps = 0;
  while (!scene.cameraInCollision() && steps < 100) {
    scene.integrate(down, 0.1);
    ++steps;
  }
  // 0.1 m down to a 2 cm sphere touching z = 0: 0.08 m at 1.5 cm per step.
  EXPECT_EQ(steps, 6);
}

TEST(CollisionScene, StaticBodiesAreTheTablePlaneAndTheObjectBox) {
  const ObjectModel object = ObjectModel::loadByNameOrPath("apriltag");
  const CollisionScene scene(object);
  const std::vector<CollisionBody> bodies = scene.staticBodies();
  ASSERT_EQ(bodies.size(), 2u);  // the camera is kinematic, not static
  int planes = 0, boxes = 0;
  for (const CollisionBody& b : bodies) {
    if (b.shape == CollisionBody::Shape::Plane) {
      ++planes;
      EXPECT_NEAR(b.oMbody.translation().z(), 0.0, 1e-12);
      EXPECT_TRUE(b.oMbody.linear().col(2).isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
    } else {
      ++boxes;
      EXPECT_TRUE(b.oMbody.translation().isApprox(0.5 * (object.collisionMin + object.collisionMax), 1e-6));
      EXPECT_TRUE(b.halfExtents.isApprox(0.5 * (object.collisionMax - object.collisionMin), 1e-6));
    }
  }
  EXPECT_EQ(planes, 1);
  EXPECT_EQ(boxes, 1);
}

}  // namespace
}  // namespace hyperservo
