#include "observe/neural_observer.h"

#include "nn/observer_network.h"
#include "nn/observer_spec.h"
#include "observe/heatmap_decoding.h"
#include "util/errors.h"
#include "util/stage_clock.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <limits>

namespace hyperservo {

namespace {

// Per keypoint, the detection nearest (summed distance) to all the others:
// one view's look-alike corner does not move it, unlike a mean.
Eigen::VectorXd keypointMedoids(const std::vector<Eigen::VectorXd>& detections) {
  Eigen::VectorXd medoids = detections.front();
  for (Eigen::Index k = 0; k < medoids.size(); k += 2) {
    double smallest = std::numeric_limits<double>::infinity();
    for (const Eigen::VectorXd& p : detections) {
      double sum = 0;
      for (const Eigen::VectorXd& q : detections) sum += (p.segment<2>(k) - q.segment<2>(k)).norm();
      if (sum < smallest) smallest = sum, medoids.segment<2>(k) = p.segment<2>(k);
    }
  }
  return medoids;
}

// One view of the camera image, ready for the network: the view's image
// resized to the network's input, the camera that sees it and how its pixels
// map back to the camera image's.
struct PreparedView {
  torch::Tensor input;  // [1, 3, h, w], 0..1
  CameraModel camera;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
  double scale = 1.0;
};

HeatmapWindow trackingWindow(const ObserverSpec& spec, const Eigen::VectorXd& previous, double toCamera,
                             double trackingRadiusPx) {
  // Every cell the decoding reads with a prior: each maximum within
  // trackingRadiusPx of a keypoint's last position, and the cell beside it
  // that refines it.
  const int stride = spec.stride;
  const double reach = trackingRadiusPx + 2.0 * stride * toCamera;
  const Eigen::Map<const Eigen::Matrix2Xd> points(previous.data(), 2, previous.size() / 2);
  const Eigen::Vector2d low = points.rowwise().minCoeff().array() - reach,
                        high = points.rowwise().maxCoeff().array() + reach;
  auto cell = [&](double cameraPixel) { return toInputPixel(cameraPixel, toCamera) / stride; };
  return {static_cast<int64_t>(std::floor(cell(low.x()))), static_cast<int64_t>(std::floor(cell(low.y()))),
          static_cast<int64_t>(std::ceil(cell(high.x()))) + 1, static_cast<int64_t>(std::ceil(cell(high.y()))) + 1};
}

PreparedView prepare(const cv::Mat& rgb, const NeuralObserver::View& view, const ObserverSpec& spec,
                     const CameraModel& camera) {
  // The view's image: the camera image scaled by view.scale about its centre
  // and moved by view.shift, which a camera with these intrinsics sees.
  PreparedView prepared;
  const Eigen::Vector2d centre(0.5 * (rgb.cols - 1), 0.5 * (rgb.rows - 1));
  prepared.offset = (1.0 - view.scale) * centre + view.shift;
  prepared.scale = view.scale;
  prepared.camera = camera;
  const bool identity = view.scale == 1.0 && view.shift.isZero();
  cv::Mat warped;  // never `= rgb`: warpAffine would write into the caller's image
  if (!identity) {
    const Eigen::Vector2d& offset = prepared.offset;
    const cv::Mat move = (cv::Mat_<double>(2, 3) << view.scale, 0, offset.x(), 0, view.scale, offset.y());
    cv::warpAffine(rgb, warped, move, rgb.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    CameraModel& viewCamera = prepared.camera;
    viewCamera.fx *= view.scale, viewCamera.fy *= view.scale;
    viewCamera.cx = view.scale * viewCamera.cx + offset.x();
    viewCamera.cy = view.scale * viewCamera.cy + offset.y();
  }
  cv::Mat small;
  cv::resize(identity ? rgb : warped, small, cv::Size(spec.inputWidth, spec.inputHeight), 0, 0, cv::INTER_AREA);
  prepared.input = torch::from_blob(small.data, {1, small.rows, small.cols, 3}, torch::kUInt8)
                       .permute({0, 3, 1, 2})
                       .to(torch::kFloat32)
                       .div(255.0);
  return prepared;
}

torch::Tensor runNetwork(ObserverNet& net, const torch::Tensor& inputs, const std::optional<HeatmapWindow>& window) {
  const StageTimer timer("network");
  if (!window) return net->forward(inputs);
  return net->forwardWindow(inputs, *window);
}

Observation decodeView(const torch::Tensor& heatmaps, const PreparedView& view, double toCamera, int stride,
                       const ObjectModel& object, const std::optional<Eigen::VectorXd>& prior,
                       const ObserverRules& rules) {
  const StageTimer timer("decode");
  std::optional<Eigen::VectorXd> viewPrior = prior;
  if (viewPrior) {
    for (Eigen::Index i = 0; i < viewPrior->size(); i += 2)
      viewPrior->segment<2>(i) = view.scale * viewPrior->segment<2>(i) + view.offset;
  }
  Observation observation = decodeHeatmaps(heatmaps, stride, toCamera, view.camera, object, viewPrior, rules);
  for (Eigen::Index i = 0; i < observation.pixels.size(); i += 2)
    observation.pixels.segment<2>(i) = (observation.pixels.segment<2>(i) - view.offset) / view.scale;
  return observation;
}

}  // namespace

Eigen::VectorXd NeuralObserver::combineViews(const std::vector<Eigen::VectorXd>& detections, double disagreementPx) {
  Eigen::VectorXd combined = detections.front();
  if (detections.size() < 3) return combined;
  const Eigen::VectorXd medoids = keypointMedoids(detections);
  for (Eigen::Index k = 0; k < combined.size(); k += 2) {
    if ((combined.segment<2>(k) - medoids.segment<2>(k)).norm() > disagreementPx)
      combined.segment<2>(k) = medoids.segment<2>(k);
  }
  return combined;
}

struct NeuralObserver::Network {
  ObserverSpec spec;
  ObserverNet net{nullptr};
};

NeuralObserver::NeuralObserver(const std::string& modelFile, const ObjectModel& object, const CameraModel& camera)
    : network_(std::make_unique<Network>()), object_(object), camera_(camera) {
  if (modelFile.empty()) throw InputError::ofField("observer", " neural: needs a model file (observer_model)");
  const ModelFile file = ModelFile::load(modelFile);
  network_->spec = observerSpecFromMetadata(file.metadata, modelFile);
  if (network_->spec.keypoints != static_cast<int>(object.size())) {
    throw InputError(modelFile + ": the observer finds " + std::to_string(network_->spec.keypoints) +
                     " keypoints, object " + object.name + " has " + std::to_string(object.size()));
  }
  network_->net = ObserverNet(network_->spec);
  network_->net->importFrom(file);
  network_->net->freezeForInference();
  rules_.trainedViewAngleDeg = recordedTrainingViewAngleDeg(file.metadata).value_or(kUnrecordedTrainingViewAngleDeg);
  rules_.learntOccludedPeak = learntOccludedPeak(file.metadata);
}

void NeuralObserver::setRules(const ObserverRules& rules) {
  const double trained = rules_.trainedViewAngleDeg, occludedPeak = rules_.learntOccludedPeak;
  rules_ = rules;
  rules_.trainedViewAngleDeg = trained;
  rules_.learntOccludedPeak = occludedPeak;
}

std::vector<NeuralObserver::View> NeuralObserver::defaultViewsWithoutPrior() {
  // Half a heatmap cell is 4 camera pixels at stride 4 (a 640x480 camera at 320x240).
  return {{1.0, {0, 0}}, {0.8, {0, 0}}, {1.25, {0, 0}}, {0.7, {0, 0}},
          {1.4, {0, 0}}, {1.0, {4, 4}}, {0.9, {2, 2}},  {1.1, {-2, 2}}};
}

void NeuralObserver::setViewsWithoutPrior(std::vector<View> views) {
  if (views.empty()) throw InputError("the neural observer needs at least one view of an image");
  viewsWithoutPrior_ = std::move(views);
}

NeuralObserver::~NeuralObserver() = default;

Observation NeuralObserver::observe(const ObserverInput& input) {
  if (!input.image || input.image->empty()) {
    Observation observation;
    observation.states.assign(object_.size(), Visibility::Unlabeled);
    observation.pixels = Eigen::VectorXd::Constant(2 * object_.size(), std::numeric_limits<double>::quiet_NaN());
    observation.message = "the neural observer needs an image";
    return observation;
  }
  const RgbImage& image = *input.image;
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.data.data()));
  torch::NoGradGuard noGrad;
  const ObserverSpec& spec = network_->spec;
  const double toCamera = static_cast<double>(rgb.cols) / spec.inputWidth;
  if (input.previousPixels) {
    const StageTimer timer("observe_tracked");
    const PreparedView view = prepare(rgb, View{}, spec, camera_);
    std::optional<HeatmapWindow> window;
    if (input.previousPixels->allFinite() &&
        input.previousPixels->size() == static_cast<Eigen::Index>(2 * object_.size()))
      window = trackingWindow(spec, *input.previousPixels, toCamera, rules_.trackingRadiusPx);
    const torch::Tensor heatmaps = runNetwork(network_->net, view.input, window);
    return decodeView(heatmaps[0], view, toCamera, spec.stride, object_, input.previousPixels, rules_);
  }
  const StageTimer timer("observe_views");
  // Without a prior: every view of viewsWithoutPrior_ (see its declaration),
  // one pass each (a batch of them runs slower than the passes one by one).
  Observation anchor;
  std::vector<Eigen::VectorXd> found;
  for (std::size_t v = 0; v < viewsWithoutPrior_.size(); ++v) {
    const PreparedView view = prepare(rgb, viewsWithoutPrior_[v], spec, camera_);
    const torch::Tensor heatmaps = runNetwork(network_->net, view.input, std::nullopt);
    Observation observation =
        decodeView(heatmaps[0], view, toCamera, spec.stride, object_,
                   anchor.found ? std::optional<Eigen::VectorXd>(anchor.pixels) : std::nullopt, rules_);
    if (v == 0 || (observation.found && found.empty())) anchor = observation;  // found nowhere: the image's own message
    if (observation.found) found.push_back(std::move(observation.pixels));
  }
  if (found.empty()) return anchor;
  const Eigen::VectorXd combined =
      combineViews(found, rules_.viewDisagreementPx);  // the anchor's own pixels with fewer than 3
  if (object_.size() >= 4 && rigidReprojectionRmsPx(camera_, object_, combined) > rules_.maximumReprojectionPx)
    return anchor;
  anchor.pixels = combined;
  return anchor;
}

}  // namespace hyperservo
