#pragma once
// A libapriltag tag family by name (tag36h11, tag25h9, tag16h5), destroyed
// with the function that matches its constructor. The renderer draws its
// codes, the AprilTag observer detects them.
//
//   AprilTagFamily family("tag36h11", object.sourceFile);
//   apriltag_to_image(family.get(), id);

#include <apriltag/apriltag.h>

#include <string>

namespace hyperservo {

class AprilTagFamily {
 public:
  // Throws InputError "<where>: appearance.family: unknown AprilTag family ...".
  AprilTagFamily(const std::string& name, const std::string& where);
  ~AprilTagFamily();
  AprilTagFamily(const AprilTagFamily&) = delete;
  AprilTagFamily& operator=(const AprilTagFamily&) = delete;
  apriltag_family_t* get() const { return family_; }

 private:
  apriltag_family_t* family_ = nullptr;
  void (*destroy_)(apriltag_family_t*) = nullptr;
};

}  // namespace hyperservo
