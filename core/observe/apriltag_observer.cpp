#include "observe/apriltag_observer.h"

#include "util/errors.h"

#include "render/apriltag_family.h"

#include <apriltag/apriltag.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace hyperservo {

namespace {
// libapriltag's corner i is keypoint kCornerToKeypoint[i] of an apriltag
// object model (corner_1..4 = (-,-), (+,-), (+,+), (-,+) in the object frame,
// the tag image's top row towards +y). Checked on renders by the tests.
constexpr int kCornerToKeypoint[4] = {0, 1, 2, 3};
}  // namespace

struct AprilTagObserver::Detector {
  explicit Detector(const ObjectModel& object)
      : family(object.appearance.value("family", std::string("tag36h11")), object.sourceFile) {}
  ~Detector() {
    if (detector) apriltag_detector_destroy(detector);
  }
  AprilTagFamily family;
  apriltag_detector_t* detector = nullptr;
};

AprilTagObserver::AprilTagObserver(const ObjectModel& object, const CameraModel& camera)
    : object_(object), camera_(camera) {
  const nlohmann::json& appearance = object.appearance;
  if (appearance.value("type", "") != "apriltag" || object.size() != 4) {
    throw InputError::ofField("observer", " apriltag: object " + object.name +
                                              " is not an AprilTag (its appearance.type is \"" +
                                              appearance.value("type", "") + "\")");
  }
  detector_ = std::make_unique<Detector>(object);
  id_ = appearance.value("id", 0);
  detector_->detector = apriltag_detector_create();
  apriltag_detector_add_family(detector_->detector, detector_->family.get());
  // Quads are found at half resolution, then edges are refined on the full image
  // (measured on renders: the same sub-pixel corners, several times faster).
  detector_->detector->quad_decimate = 2.0f;
  detector_->detector->quad_sigma = 0.0f;
  detector_->detector->refine_edges = 1;
  detector_->detector->nthreads = 1;
}

AprilTagObserver::~AprilTagObserver() = default;

Observation AprilTagObserver::observe(const ObserverInput& input) {
  Observation observation;
  observation.states.assign(4, Visibility::Unlabeled);
  observation.pixels = Eigen::VectorXd::Constant(8, std::numeric_limits<double>::quiet_NaN());
  if (!input.image || input.image->empty()) {
    observation.message = "the AprilTag observer needs an image";
    return observation;
  }
  const RgbImage& image = *input.image;
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.data.data()));
  cv::Mat gray;
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
  image_u8_t im{gray.cols, gray.rows, static_cast<int32_t>(gray.step), gray.data};
  zarray_t* detections = apriltag_detector_detect(detector_->detector, &im);
  const apriltag_detection_t* best = nullptr;
  for (int i = 0; i < zarray_size(detections); ++i) {
    apriltag_detection_t* detection = nullptr;
    zarray_get(detections, i, &detection);
    if (detection->id == id_ && (!best || detection->decision_margin > best->decision_margin)) best = detection;
  }
  if (best) {
    for (int i = 0; i < 4; ++i) {
      const int keypoint = kCornerToKeypoint[i];
      // libapriltag puts pixel centres at +0.5 (pixel (0, 0) spans [0, 1)); ours,
      // like OpenCV's, are at integers.
      observation.pixels(2 * keypoint) = best->p[i][0] - 0.5;
      observation.pixels(2 * keypoint + 1) = best->p[i][1] - 0.5;
      observation.states[keypoint] = Visibility::Visible;
    }
    observation.found = true;
  } else {
    observation.message = "no " + object_.appearance.value("family", std::string("tag36h11")) + " tag with id " +
                          std::to_string(id_) + " in the image";
  }
  apriltag_detections_destroy(detections);
  return observation;
}

}  // namespace hyperservo
