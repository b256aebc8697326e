#pragma once
// The keypoint error near the goal, measured against the desired image.
//
//   DesiredImageRegistration registration(camera, object);
//   registration.setDesired(desiredImage, desiredObservation.pixels);
//   ...
//   const RegisteredKeypoints r = registration.refine(frame, seen.pixels);
//   controller.velocity({r.pixels, ...});  // r.registered: measured against I*
//
// An observer errs by a few pixels per keypoint, differently on the desired
// image and on a frame near it, so s - s* near the goal is mostly the two
// errors, and the camera can settle a centimetre away where they cancel. Near
// the goal the frame looks like the desired image, so each desired keypoint's
// image motion can be measured directly: pyramidal Lucas-Kanade (OpenCV)
// tracks the desired keypoints from the desired image into the frame,
// starting at the observer's keypoints, and the frame's keypoints become
// s* + (tracked - s*): their error is the image motion, without the
// observer's bias. Used only when every keypoint passes the checks below
// (the forward-backward check of KLT trackers); otherwise the observer's
// keypoints stand. A frame the observer missed can be registered from the
// last frame's keypoints, so near the goal a dropped detection does not stop
// the servo. No Qt, no torch.

#include "geometry/camera.h"
#include "observe/observer.h"
#include "render/image.h"
#include "scene/object_model.h"

#include <Eigen/Core>

#include <memory>
#include <optional>
#include <string>

namespace hyperservo {

struct DesiredRegistrationOptions {
  int windowPx = 15;      // Lucas-Kanade window, pixels a side
  int pyramidLevels = 3;  // levels above the image (displacements to ~15 * 2^3 px)
  // Tracked back from the frame to the desired image, each keypoint must land
  // within this of where it started: a window that slid off its feature does not.
  double maxForwardBackwardPx = 0.25;
  // Each tracked keypoint within this of the observer's: the observer errs by
  // a few pixels, a track that jumped to a look-alike by more.
  double maxDisagreementPx = 20.0;
  // The registered keypoints must fit a rigid view of the object (PnP
  // reprojection RMS), as the neural observer's own detections must.
  double maxReprojectionPx = 6.0;
};

struct RegisteredKeypoints {
  Eigen::VectorXd pixels;   // 2n: registered, or the observer's unchanged
  bool registered = false;  // whether pixels are s* + the measured image motion
  std::string why;          // when not registered: which check failed
};

class DesiredImageRegistration {
 public:
  DesiredImageRegistration(CameraModel camera, ObjectModel object, DesiredRegistrationOptions options = {});
  ~DesiredImageRegistration();
  DesiredImageRegistration(const DesiredImageRegistration&) = delete;
  DesiredImageRegistration& operator=(const DesiredImageRegistration&) = delete;

  // The desired image and the keypoints observed in it (2n, finite). Throws
  // InputError for an image whose size is not the camera's or pixels of the
  // wrong size.
  void setDesired(const RgbImage& image, const Eigen::VectorXd& pixels);
  void clear();  // no desired image: refine() passes the observer's keypoints through
  bool hasDesired() const;

  // `observed`: the observer's keypoints in `frame` (2n), or, for a frame it
  // missed, the last frame's (a tracker's prior: the checks then hold the
  // track to them). Returns them registered against the desired image when
  // every check passes, else unchanged.
  RegisteredKeypoints refine(const RgbImage& frame, const Eigen::VectorXd& observed) const;
  // One frame of a servo loop: refine() from the observer's keypoints when it
  // found the object, else from the last frame's `previous`; nullopt for a
  // missed frame that does not register (or has no previous keypoints).
  std::optional<RegisteredKeypoints> frameKeypoints(const RgbImage& frame, const Observation& seen,
                                                    const std::optional<Eigen::VectorXd>& previous) const;

 private:
  struct Desired;
  CameraModel camera_;
  ObjectModel object_;
  DesiredRegistrationOptions options_;
  std::unique_ptr<Desired> desired_;
};

}  // namespace hyperservo
