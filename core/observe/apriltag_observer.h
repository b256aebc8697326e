#pragma once
// AprilTag corners as keypoints (libapriltag): the tag of the object's family
// and id, its four outer corners in the object model's keypoint order,
// refined to sub-pixel.

#include "observe/observer.h"

namespace hyperservo {

class AprilTagObserver : public Observer {
 public:
  // Throws InputError unless the object is an AprilTag with 4 keypoints.
  AprilTagObserver(const ObjectModel& object, const CameraModel& camera);
  ~AprilTagObserver() override;
  std::string name() const override { return "apriltag"; }
  Observation observe(const ObserverInput& input) override;

 private:
  struct Detector;
  std::unique_ptr<Detector> detector_;
  ObjectModel object_;
  CameraModel camera_;
  int id_ = 0;
};

}  // namespace hyperservo
