#include "observe/neural_observer.h"

#include "nn/observer_network.h"
#include "observe/heatmap_decoding.h"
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
  if (!input.image || input.image->empty()) {
    Observation o;
    o.states.assign(object_.size(), Visibility::Unlabeled);
    o.pixels = Eigen::VectorXd::Constant(2 * object_.size(), std::numeric_limits<double>::quiet_NaN());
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
  return decodeHeatmaps(h[0], spec.stride, static_cast<double>(image.width) / spec.inputWidth, camera_, object_,
                        input.previousPixels);
}

}  // namespace hyperservo
