#include "scene/collision_scene.h"

#include <btBulletCollisionCommon.h>

namespace hyperservo {

namespace {

btTransform toBullet(const Pose& pose) {
  const Eigen::Matrix3d rotation = pose.rotation();
  btMatrix3x3 basis(rotation(0, 0), rotation(0, 1), rotation(0, 2), rotation(1, 0), rotation(1, 1), rotation(1, 2),
                    rotation(2, 0), rotation(2, 1), rotation(2, 2));
  const Eigen::Vector3d translation = pose.translation();
  return btTransform(basis, btVector3(translation.x(), translation.y(), translation.z()));
}

// Reports whether any contact point has reached zero distance.
struct TouchCallback : btCollisionWorld::ContactResultCallback {
  bool touching = false;
  btScalar addSingleResult(btManifoldPoint& point, const btCollisionObjectWrapper*, int, int,
                           const btCollisionObjectWrapper*, int, int) override {
    if (point.getDistance() <= 0.0) touching = true;
    return 0;
  }
};

Pose fromBullet(const btTransform& transform) {
  Pose pose = Pose::Identity();
  const btMatrix3x3& basis = transform.getBasis();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) pose.matrix()(r, c) = basis[r][c];
  pose.translation() = Eigen::Vector3d(transform.getOrigin().x(), transform.getOrigin().y(), transform.getOrigin().z());
  return pose;
}

}  // namespace

struct CollisionScene::BulletWorld {
  btDefaultCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher{&configuration};
  btDbvtBroadphase broadphase;
  btCollisionWorld world{&dispatcher, &broadphase, &configuration};

  btStaticPlaneShape tableShape{btVector3(0, 0, 1), 0};
  btBoxShape objectShape;
  btSphereShape cameraShape;
  btCollisionObject table, object, camera;

  BulletWorld(const ObjectModel& model, double cameraRadius)
      : objectShape(btVector3(0.5 * (model.collisionMax.x() - model.collisionMin.x()),
                              0.5 * (model.collisionMax.y() - model.collisionMin.y()),
                              0.5 * (model.collisionMax.z() - model.collisionMin.z()))),
        cameraShape(cameraRadius) {
    // Bullet's default margin (4 cm) would swell a 2 mm tag plate.
    objectShape.setMargin(0.0);
    table.setCollisionShape(&tableShape);
    table.setCollisionFlags(btCollisionObject::CF_STATIC_OBJECT);
    const Eigen::Vector3d centre = 0.5 * (model.collisionMin + model.collisionMax);
    object.setCollisionShape(&objectShape);
    object.setWorldTransform(btTransform(btQuaternion::getIdentity(), btVector3(centre.x(), centre.y(), centre.z())));
    object.setCollisionFlags(btCollisionObject::CF_STATIC_OBJECT);
    camera.setCollisionShape(&cameraShape);
    camera.setCollisionFlags(btCollisionObject::CF_KINEMATIC_OBJECT);
    world.addCollisionObject(&table);
    world.addCollisionObject(&object);
    world.addCollisionObject(&camera);
  }
  ~BulletWorld() {
    world.removeCollisionObject(&camera);
    world.removeCollisionObject(&object);
    world.removeCollisionObject(&table);
  }
};

CollisionScene::CollisionScene(const ObjectModel& object, double cameraRadius)
    : world_(std::make_unique<BulletWorld>(object, cameraRadius)) {}

CollisionScene::~CollisionScene() = default;

void CollisionScene::setCameraPose(const Pose& oMc) {
  oMc_ = oMc;
  world_->camera.setWorldTransform(toBullet(oMc));
}

void CollisionScene::integrate(const Twist& cameraTwist, double dt) { setCameraPose(oMc_ * se3Exp(cameraTwist, dt)); }

bool CollisionScene::cameraInCollision() const {
  TouchCallback callback;
  world_->world.contactTest(&world_->camera, callback);
  return callback.touching;
}

std::vector<CollisionBody> CollisionScene::staticBodies() const {
  std::vector<CollisionBody> bodies;
  const btCollisionObjectArray& objects = world_->world.getCollisionObjectArray();
  for (int i = 0; i < objects.size(); ++i) {
    const btCollisionObject* object = objects[i];
    if (!object->isStaticObject()) continue;
    CollisionBody body;
    body.oMbody = fromBullet(object->getWorldTransform());
    if (const auto* plane = dynamic_cast<const btStaticPlaneShape*>(object->getCollisionShape())) {
      // Bullet's plane is n . x = c: move the frame there and turn its z onto n.
      const btVector3 planeNormal = plane->getPlaneNormal();
      const Eigen::Vector3d normal(planeNormal.x(), planeNormal.y(), planeNormal.z());
      body.shape = CollisionBody::Shape::Plane;
      body.oMbody.translation() += body.oMbody.linear() * (plane->getPlaneConstant() * normal);
      body.oMbody.linear() = body.oMbody.linear() *
                             Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), normal).toRotationMatrix();
    } else if (const auto* box = dynamic_cast<const btBoxShape*>(object->getCollisionShape())) {
      const btVector3 halfExtents = box->getHalfExtentsWithMargin();
      body.shape = CollisionBody::Shape::Box;
      body.halfExtents = Eigen::Vector3d(halfExtents.x(), halfExtents.y(), halfExtents.z());
    } else {
      continue;
    }
    bodies.push_back(body);
  }
  return bodies;
}

}  // namespace hyperservo
