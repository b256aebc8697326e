#include "scene/keypoint_visibility.h"

namespace hyperservo {

Visibility nextVisibility(Visibility visibility) {
  switch (visibility) {
    case Visibility::Visible:
      return Visibility::Occluded;
    case Visibility::Occluded:
      return Visibility::Unlabeled;
    case Visibility::Unlabeled:
      return Visibility::Visible;
  }
  return Visibility::Visible;
}

const char* visibilityName(Visibility visibility) {
  switch (visibility) {
    case Visibility::Visible:
      return "visible";
    case Visibility::Occluded:
      return "occluded";
    case Visibility::Unlabeled:
      return "unlabelled";
  }
  return "?";
}

}  // namespace hyperservo
