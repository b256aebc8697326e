#include "robot/camera_source.h"

#include "render/renderer.h"
#include "robot/robot.h"
#include "util/errors.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <filesystem>

namespace hyperservo {

namespace {

class SimulatedCameraSource : public CameraSource {
 public:
  SimulatedCameraSource(const CameraModel& camera, const SimulatedCameraSetup& setup)
      : setup_(setup), renderer_(camera) {
    renderer_.setScene(buildScene(setup.object, setup.style));
  }
  std::string name() const override { return "sim"; }
  std::optional<RgbImage> grab() override {
    pose_ = setup_.workcell.cameraInObject(setup_.robot->state().bMe);
    return renderer_.render(*pose_);
  }
  std::optional<Pose> lastTruePose() const override { return pose_; }

 private:
  SimulatedCameraSetup setup_;
  Renderer renderer_;
  std::optional<Pose> pose_;
};

RgbImage checkedFrame(const cv::Mat& bgr, const CameraModel& camera, const std::string& where) {
  if (bgr.cols != camera.width || bgr.rows != camera.height) {
    throw InputError(where + ": frame is " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                     ", the camera file says " + std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  cv::Mat rgb;
  if (bgr.channels() == 1)
    cv::cvtColor(bgr, rgb, cv::COLOR_GRAY2RGB);
  else
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  RgbImage image(rgb.cols, rgb.rows);
  for (int y = 0; y < rgb.rows; ++y)
    std::copy_n(rgb.ptr<std::uint8_t>(y), rgb.cols * 3, image.data.data() + std::size_t(y) * rgb.cols * 3);
  return image;
}

class VideoCaptureSource : public CameraSource {
 public:
  VideoCaptureSource(const std::string& spec, const CameraModel& camera, bool device, const std::string& target)
      : spec_(spec), camera_(camera) {
    if (device) {
      int index = 0;
      try {
        std::size_t used = 0;
        index = std::stoi(target, &used);
        if (used != target.size() || index < 0) throw std::invalid_argument(target);
      } catch (const std::exception&) {
        throw InputError::ofField("camera", " " + spec + ": expected v4l2:N with N a device number (/dev/videoN)");
      }
      capture_.open(index, cv::CAP_V4L2);
      if (capture_.isOpened()) {
        capture_.set(cv::CAP_PROP_FRAME_WIDTH, camera.width);
        capture_.set(cv::CAP_PROP_FRAME_HEIGHT, camera.height);
      }
    } else {
      if (!std::filesystem::exists(target)) throw InputError::ofField("camera", " " + spec + ": no such file");
      capture_.open(target);
    }
    if (!capture_.isOpened())
      throw InputError::ofField("camera", " " + spec + ": cannot open it (OpenCV VideoCapture)");
  }
  std::string name() const override { return spec_; }
  std::optional<RgbImage> grab() override {
    cv::Mat frame;
    if (!capture_.read(frame) || frame.empty()) return std::nullopt;
    return namingField("camera", [&] { return checkedFrame(frame, camera_, spec_); });
  }

 private:
  std::string spec_;
  CameraModel camera_;
  cv::VideoCapture capture_;
};

class ImageFolderSource : public CameraSource {
 public:
  ImageFolderSource(const std::string& spec, const CameraModel& camera, const std::string& folder)
      : spec_(spec), camera_(camera), files_(namingField("camera", [&] { return listImageFiles(folder, spec); })) {}
  std::string name() const override { return spec_; }
  std::optional<RgbImage> grab() override {
    if (next_ >= files_.size()) return std::nullopt;
    return loadCameraImage(files_[next_++], camera_);
  }

 private:
  std::string spec_;
  CameraModel camera_;
  std::vector<std::string> files_;
  std::size_t next_ = 0;
};

}  // namespace

std::unique_ptr<CameraSource> makeCameraSource(const std::string& spec, const CameraModel& camera,
                                               const std::optional<SimulatedCameraSetup>& sim) {
  if (spec == "sim") {
    if (!sim || !sim->robot)
      throw InputError::ofField("camera",
                                " sim: the simulated camera needs the simulated scene (robot sim or the emulator)");
    return std::make_unique<SimulatedCameraSource>(camera, *sim);
  }
  const std::size_t colon = spec.find(':');
  const std::string kind = spec.substr(0, colon), target = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (colon != std::string::npos && !target.empty()) {
    if (kind == "v4l2") return std::make_unique<VideoCaptureSource>(spec, camera, true, target);
    if (kind == "file") return std::make_unique<VideoCaptureSource>(spec, camera, false, target);
    if (kind == "folder") return std::make_unique<ImageFolderSource>(spec, camera, target);
  }
  throw InputError::ofField("camera", ": unknown camera \"" + spec + "\" (sim, v4l2:N, file:PATH, folder:PATH)");
}

}  // namespace hyperservo
