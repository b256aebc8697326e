#include "observe/observer.h"

#include "observe/apriltag_observer.h"
#include "observe/neural_observer.h"
#include "observe/unsupervised_observer.h"
#include "scene/object_pose.h"
#include "util/errors.h"

#include <cmath>
#include <limits>

namespace hyperservo {

namespace {

class GroundTruthObserver : public Observer {
 public:
  GroundTruthObserver(ObjectModel object, CameraModel camera) : object_(std::move(object)), camera_(camera) {}
  std::string name() const override { return "gt"; }
  Observation observe(const ObserverInput& input) override {
    Observation observation;
    if (!input.oMc) {
      observation.message = "the ground-truth observer needs the camera pose (simulation only)";
      return observation;
    }
    const Projection projection = projectPoints(camera_, *input.oMc, object_.points());
    observation.pixels = projection.pixels;
    observation.states.assign(object_.size(), Visibility::Unlabeled);
    for (std::size_t k = 0; k < object_.size(); ++k) {
      const bool inFront = projection.depths(static_cast<Eigen::Index>(k)) > 0;
      const Eigen::Vector2d uv(projection.pixels(2 * k), projection.pixels(2 * k + 1));
      if (inFront && camera_.inImage(uv)) observation.states[k] = Visibility::Visible;
    }
    observation.found = projection.allInFront;
    if (!observation.found) observation.message = "a keypoint is behind the camera";
    return observation;
  }

 private:
  ObjectModel object_;
  CameraModel camera_;
};

}  // namespace

ObserverFactory standardObserverFactory() {
  return [](const std::string& name, const ObjectModel& object, const CameraModel& camera,
            const std::string& modelFile) { return makeObserver(name, object, camera, modelFile); };
}

std::vector<std::string> observerNames() { return {"gt", "apriltag", "neural", "unsupervised"}; }

std::unique_ptr<Observer> makeObserver(const std::string& name, const ObjectModel& object, const CameraModel& camera,
                                       const std::string& modelFile, const ObserverRules& rules) {
  if (name != "neural" && name != "unsupervised" && !modelFile.empty())
    throw InputError::ofField("observer_model", ": observer \"" + name + "\" takes no model");
  if (name == "gt") return std::make_unique<GroundTruthObserver>(object, camera);
  if (name == "apriltag") return std::make_unique<AprilTagObserver>(object, camera);
  if (name == "neural") {
    auto neural = std::make_unique<NeuralObserver>(modelFile, object, camera);
    neural->setRules(rules);
    return neural;
  }
  if (name == "unsupervised") {
    if (modelFile.empty()) throw InputError::ofField("observer_model", ": the unsupervised observer needs its model");
    return std::make_unique<UnsupervisedObserver>(modelFile, camera);
  }
  throw InputError::ofField("observer", ": unknown observer \"" + name + "\" (gt, apriltag, neural, unsupervised)");
}

double viewAngleDeg(const ObjectModel& object, const Pose& cMo) {
  const Eigen::Vector3d direction = object.planeNormal().value_or(Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d axis = cMo.linear() * direction, towards = cMo.translation().normalized();
  return std::acos(std::min(1.0, std::abs(axis.dot(towards)))) * 180.0 / M_PI;
}

double rigidReprojectionRmsPx(const CameraModel& camera, const ObjectModel& object, const Eigen::VectorXd& pixels) {
  if (object.size() < 4) return 0.0;
  const std::optional<Pose> cMo = estimateObjectPose(camera, object, pixels);
  if (!cMo) return std::numeric_limits<double>::infinity();
  return rigidReprojectionRmsPx(camera, object, pixels, *cMo);
}

double rigidReprojectionRmsPx(const CameraModel& camera, const ObjectModel& object, const Eigen::VectorXd& pixels,
                              const Pose& cMo) {
  const Projection back = projectPoints(camera, cMo.inverse(), object.points());
  if (!back.allInFront) return std::numeric_limits<double>::infinity();
  return std::sqrt((back.pixels - pixels).squaredNorm() / static_cast<double>(object.size()));
}

}  // namespace hyperservo
