#pragma once
// Stage 2's augmentation (paper Sec. V): background replacement outside the
// object (its projected collision box where the labels give its pose; else
// the keypoints' hull, widened) by procedural smooth, striped, cluttered,
// grainy or printed backgrounds (domain randomisation) or photographs; a random
// rotation, scale, shift and slight perspective (one homography); light
// gain/offset and tint, blur and sensor noise. Keypoints
// move with the image and those pushed out of it become unlabelled.
//
//   ObserverSample s{image, keypoints, labeled};
//   ObserverSample a = augmentSample(s, random);   // s is left untouched

#include "geometry/camera.h"
#include "scene/object_model.h"
#include "util/seeded_random.h"

#include <opencv2/core.hpp>

#include <vector>

namespace hyperservo {

struct ObserverSample {
  cv::Mat image;                       // network input size, RGB
  std::vector<cv::Point2f> keypoints;  // input pixels
  std::vector<bool> labeled;
  // Labelled as hidden (COCO v = 1): trained towards a lower peak, so the
  // observer tells a hidden keypoint from a seen one. Empty: none hidden.
  std::vector<bool> occluded;
  // The object's silhouette bound (input pixels, convex): what background
  // replacement keeps. Empty: unknown, keep the keypoints' hull, widened.
  std::vector<cv::Point2f> outline;
};

// The object's collision box projected at the pose PnP estimates from its
// keypoints (camera pixels, every one labelled), as a convex hull in camera
// pixels. Empty when the object has no box, PnP finds no pose, the keypoints
// fit no rigid view (over maxRigidPx), or the box reaches behind the camera.
std::vector<cv::Point2f> projectedObjectOutline(const CameraModel& camera, const ObjectModel& object,
                                                const Eigen::VectorXd& pixels, double maxRigidPx = 3.0);

// Photographs for background replacement (DESIGN §5: real pictures, such as
// Debian's plasma-workspace-wallpapers), decoded once and kept at most
// kMaximumWidth wide; each replacement takes a random region of one.
class BackgroundPhotos {
 public:
  static constexpr int kMaximumWidth = 960;
  BackgroundPhotos() = default;
  explicit BackgroundPhotos(const std::vector<std::string>& files);  // InputError naming an unreadable file
  bool empty() const { return photos_.empty(); }
  std::size_t size() const { return photos_.size(); }
  // A random region of a random photo (a third to all of its height, maybe
  // mirrored), resized to w x h, RGB.
  cv::Mat randomRegion(SeededRandom& random, int width, int height) const;

 private:
  std::vector<cv::Mat> photos_;
};

// The procedural backgrounds of the replacement (domain randomisation): smooth
// shading, stripes and grids, clutter, grain, and printed text.
enum class BackgroundKind { Smooth, Stripes, Clutter, Grain, Print };
cv::Mat proceduralBackground(BackgroundKind kind, SeededRandom& random, int width, int height);  // w x h, RGB

// With photos, half of the background replacements use one of them, the
// other half a procedural background. With turnShare > 0, that share of the
// samples is also turned in the image plane by an angle uniform in
// [-180, 180] degrees about the labelled keypoints' centre (so the object
// stays in view): which keypoint is which must then come from the object's
// appearance, not from the image's up, as on a camera that rolls freely.
ObserverSample augmentSample(const ObserverSample& in, SeededRandom& random, const BackgroundPhotos* photos = nullptr,
                             double turnShare = 0.0);

}  // namespace hyperservo
