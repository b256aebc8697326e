#pragma once
// Cameras behind one interface: simulated (renders the scene at the robot's
// camera pose), a V4L2 device or a video file (OpenCV VideoCapture), and an
// image folder (files in name order). Every frame is checked against the
// camera JSON's size.
//
//   std::unique_ptr<CameraSource> cam = makeCameraSource("v4l2:0", camera);
//   std::optional<RgbImage> frame = cam->grab();   // nullopt: the stream ended

#include "geometry/camera.h"
#include "render/image.h"
#include "render/scene.h"
#include "robot/workcell.h"
#include "scene/object_model.h"

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace hyperservo {

class Robot;
class Renderer;

class CameraSource {
 public:
  virtual ~CameraSource() = default;
  virtual std::string name() const = 0;
  // The next frame; nullopt when a file or folder has no more. Throws
  // InputError for a frame of the wrong size or an unreadable file.
  virtual std::optional<RgbImage> grab() = 0;
  // The true camera pose of the last frame, when the source knows it (sim).
  virtual std::optional<Pose> lastTruePose() const { return std::nullopt; }
};

// What the simulated camera needs: the robot it rides on and the scene.
struct SimulatedCameraSetup {
  const Robot* robot = nullptr;
  ObjectModel object;
  Workcell workcell;
  SceneStyle style;
};

// spec: sim | v4l2:N | file:PATH | folder:PATH. Throws InputError naming
// the spec for an unknown kind, a device or file that cannot be opened.
std::unique_ptr<CameraSource> makeCameraSource(const std::string& spec, const CameraModel& camera,
                                               const std::optional<SimulatedCameraSetup>& sim = std::nullopt);
// Builds a camera source from its spec, as makeCameraSource does (a page takes one from outside).
using CameraSourceFactory = std::function<std::unique_ptr<CameraSource>(
    const std::string& spec, const CameraModel& camera, const std::optional<SimulatedCameraSetup>& sim)>;

}  // namespace hyperservo
