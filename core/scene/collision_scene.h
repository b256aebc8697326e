#pragma once
// Bullet collision world of a servo episode: the table plane (z = 0 of the
// object frame), the object's collision box and the camera as a kinematic
// body. The camera moves by integrating its body twist:
//
//   CollisionScene scene(object);
//   scene.setCameraPose(oMc0);
//   scene.integrate(v, 0.1);            // oMc <- oMc * exp(0.1 * [v; w])
//   if (scene.cameraInCollision()) ...

#include "geometry/se3.h"
#include "scene/object_model.h"

#include <memory>
#include <vector>

namespace hyperservo {

// A static body of the collision world, as Bullet holds it (object frame):
// a plane through oMbody's origin with normal oMbody's z, or a box of
// halfExtents about oMbody.
struct CollisionBody {
  enum class Shape { Plane, Box } shape = Shape::Box;
  Pose oMbody = Pose::Identity();
  Eigen::Vector3d halfExtents = Eigen::Vector3d::Zero();
};

class CollisionScene {
 public:
  // `cameraRadius`: the camera housing, modelled as a sphere (metres).
  explicit CollisionScene(const ObjectModel& object, double cameraRadius = 0.02);
  ~CollisionScene();
  CollisionScene(const CollisionScene&) = delete;
  CollisionScene& operator=(const CollisionScene&) = delete;

  void setCameraPose(const Pose& oMc);
  const Pose& cameraPose() const { return oMc_; }
  // One simulation step of the kinematic camera body.
  void integrate(const Twist& cameraTwist, double dt);
  // True when the camera body touches the table or the object.
  bool cameraInCollision() const;
  // The table and the object read back from the Bullet world (what a 3D view draws).
  std::vector<CollisionBody> staticBodies() const;

 private:
  struct BulletWorld;
  std::unique_ptr<BulletWorld> world_;
  Pose oMc_ = Pose::Identity();
};

}  // namespace hyperservo
