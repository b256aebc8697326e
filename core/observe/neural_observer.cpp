#include "observe/neural_observer.h"

#include "nn/observer_network.h"
#include "util/errors.h"

#include <opencv2/imgproc.hpp>

namespace hyperservo {

struct NeuralObserver::Network {
  ObserverSpec spec;
  ObserverNet net{nullptr};
};

NeuralObserver::NeuralObserver(const std::string& modelFile, const ObjectModel& object, const CameraModel& camera)
    : network_(std::make_unique<Network>()), object_(object), camera_(camera) {
  if (modelFile.empty()) throw InputError("--observer neural: needs a model (--observer-model FILE or --model FILE)");
  const ModelFile file = ModelFile::load(modelFile);
  network_->spec = observerSpecFromMetadata(file.metadata, modelFile);
  if (network_->spec.keypoints != static_cast<int>(object.size())) {
    throw InputError(modelFile + ": the observer finds " + std::to_string(network_->spec.keypoints) + " keypoints, object " +
                     object.name + " has " + std::to_string(object.size()));
  }
  network_->net = ObserverNet(network_->spec);
  network_->net->importFrom(file);
  network_->net->eval();
}

NeuralObserver::~NeuralObserver() = default;

Observation NeuralObserver::observe(const ObserverInput& input) {
  Observation o;
  const std::size_t n = object_.size();
  o.states.assign(n, Visibility::Unlabeled);
  o.pixels = Eigen::VectorXd::Constant(2 * n, std::numeric_limits<double>::quiet_NaN());
  if (!input.image || input.image->empty()) {
    o.message = "the neural observer needs an image";
    return o;
  }
  const ObserverSpec& spec = network_->spec;
  const RgbImage& image = *input.image;
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.data.data()));
  cv::Mat small;
  cv::resize(rgb, small, cv::Size(spec.inputWidth, spec.inputHeight), 0, 0, cv::INTER_AREA);
  torch::NoGradGuard noGrad;
  const torch::Tensor x = torch::from_blob(small.data, {1, small.rows, small.cols, 3}, torch::kUInt8)
                              .permute({0, 3, 1, 2}).to(torch::kFloat32).div(255.0);
  const torch::Tensor h = network_->net->forward(x);
  const torch::Tensor positions = heatmapPeakPositions(h, spec.stride)[0];  // [n, 2] input pixels
  const torch::Tensor peaks = std::get<0>(h[0].flatten(1).max(1));   // trained to peak at 1
  const double toCamera = static_cast<double>(image.width) / spec.inputWidth;
  int seen = 0;
  for (std::size_t k = 0; k < n; ++k) {
    o.pixels(2 * k) = (positions[k][0].item<double>() + 0.5) * toCamera - 0.5;
    o.pixels(2 * k + 1) = (positions[k][1].item<double>() + 0.5) * toCamera - 0.5;
    if (peaks[k].item<double>() >= kMinimumPeak) {
      o.states[k] = Visibility::Visible;
      ++seen;
    }
  }
  o.found = seen == static_cast<int>(n);
  if (!o.found) {
    o.message = std::to_string(n - seen) + " keypoint(s) below the confidence threshold";
    return o;
  }
  const double reprojectionPx = rigidReprojectionRmsPx(camera_, object_, o.pixels);
  if (reprojectionPx > kMaximumReprojectionPx) {
    o.found = false;
    o.message = "the keypoints fit no rigid view of the object (reprojection " + std::to_string(reprojectionPx) + " px)";
  }
  return o;
}

}  // namespace hyperservo
