#include "observe/unsupervised_observer.h"

#include "nn/keypoint_autoencoder.h"
#include "nn/model_file.h"
#include "util/errors.h"
#include "util/stage_clock.h"

#include <opencv2/imgproc.hpp>

#include <cmath>

namespace hyperservo {

struct UnsupervisedObserver::Network {
  KeypointAutoencoder net{nullptr};
};

UnsupervisedObserver::UnsupervisedObserver(const std::string& modelFile, const CameraModel& camera)
    : network_(std::make_unique<Network>()), camera_(camera) {
  const ModelFile file = ModelFile::load(modelFile);
  const KeypointAutoencoderSpec spec = keypointAutoencoderSpecFromMetadata(file.metadata, modelFile);
  const double modelAspect = static_cast<double>(spec.inputWidth) / spec.inputHeight;
  const double cameraAspect = static_cast<double>(camera.width) / camera.height;
  if (std::abs(modelAspect - cameraAspect) > 1e-3) {
    throw InputError(modelFile + ": the observer reads " + std::to_string(spec.inputWidth) + " x " +
                     std::to_string(spec.inputHeight) + " images, which a " + std::to_string(camera.width) + " x " +
                     std::to_string(camera.height) + " camera image cannot be resized to without distortion");
  }
  network_->net = KeypointAutoencoder(spec);
  network_->net->importFrom(file);
  network_->net->eval();
}

UnsupervisedObserver::~UnsupervisedObserver() = default;

int UnsupervisedObserver::keypoints() const { return network_->net->spec().keypoints; }

Observation UnsupervisedObserver::observe(const ObserverInput& input) {
  Observation observation;
  if (!input.image || input.image->empty()) {
    observation.message = "the unsupervised observer needs the camera image";
    return observation;
  }
  const RgbImage& image = *input.image;
  const KeypointAutoencoderSpec& spec = network_->net->spec();
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.data.data()));
  cv::Mat small;
  cv::resize(rgb, small, cv::Size(spec.inputWidth, spec.inputHeight), 0, 0, cv::INTER_AREA);
  torch::Tensor positions;
  {
    const StageTimer timer("network");
    torch::NoGradGuard noGrad;
    const torch::Tensor tensor = torch::from_blob(small.data, {1, small.rows, small.cols, 3}, torch::kUInt8)
                                     .permute({0, 3, 1, 2})
                                     .to(torch::kFloat32)
                                     .div(255.0);
    positions = network_->net->keypointPositions(tensor).to(torch::kFloat64).contiguous();
  }
  // Input pixel centres to camera pixel centres (both at integers).
  const double toCameraX = static_cast<double>(image.width) / spec.inputWidth;
  const double toCameraY = static_cast<double>(image.height) / spec.inputHeight;
  const double* values = positions.data_ptr<double>();
  observation.pixels.resize(2 * spec.keypoints);
  for (int k = 0; k < spec.keypoints; ++k) {
    observation.pixels(2 * k) = (values[2 * k] + 0.5) * toCameraX - 0.5;
    observation.pixels(2 * k + 1) = (values[2 * k + 1] + 0.5) * toCameraY - 0.5;
  }
  observation.states.assign(static_cast<std::size_t>(spec.keypoints), Visibility::Visible);
  observation.found = observation.pixels.allFinite();
  if (!observation.found) observation.message = "the network gave non-finite keypoints";
  return observation;
}

int unsupervisedObserverKeypoints(const std::string& modelFile) {
  return keypointAutoencoderSpecFromMetadata(ModelFile::load(modelFile).metadata, modelFile).keypoints;
}

}  // namespace hyperservo
