#include "render/apriltag_family.h"

#include "util/errors.h"

#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>

namespace hyperservo {

AprilTagFamily::AprilTagFamily(const std::string& name, const std::string& where) {
  if (name == "tag36h11")
    family_ = tag36h11_create(), destroy_ = tag36h11_destroy;
  else if (name == "tag25h9")
    family_ = tag25h9_create(), destroy_ = tag25h9_destroy;
  else if (name == "tag16h5")
    family_ = tag16h5_create(), destroy_ = tag16h5_destroy;
  else
    throw InputError(where + ": appearance.family: unknown AprilTag family \"" + name +
                     "\" (tag36h11, tag25h9, tag16h5)");
}

AprilTagFamily::~AprilTagFamily() { destroy_(family_); }

}  // namespace hyperservo
