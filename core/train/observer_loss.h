#pragma once
// Stage 2's data and loss, shared by the observer trainer and the end-to-end
// trainer (LibTorch: include only from core's training sources).
//
//   loadObserverSamples(annotations, images, object, camera, spec, 0, train, validation);
//   ObserverBatch b = makeObserverBatch(samples);
//   ObserverLossTerms t = observerLoss(net->forward(b.images), b, spec, 10.0, 1e-5, 8.0, 2.0);

#include "geometry/camera.h"
#include "nn/observer_network.h"
#include "render/image.h"
#include "scene/object_model.h"
#include "train/observer_augmentation.h"

#include <torch/torch.h>

#include <string>
#include <vector>

namespace hyperservo {

struct ObserverBatch {
  torch::Tensor images, targets, mask;  // [B,3,H,W] in 0..1, [B,n,2] input pixels, [B,n]
  torch::Tensor peaks;                  // [B,n]: the target Gaussian's height, 1 or occludedPeak
};
// occludedPeak: the target height of a keypoint labelled hidden (1: as a seen one).
ObserverBatch makeObserverBatch(const std::vector<ObserverSample>& samples, double occludedPeak = 1.0);

struct ObserverLossTerms {
  torch::Tensor total;
  double errorPx = 0.0;  // summed over labelled keypoints, camera pixels
  double count = 0.0;    // labelled keypoints
};

// The paper's loss per keypoint: gamma_h * sum (g - h)^2 + gamma_k * |s - E[x]|^2,
// s and E[x] in camera pixels (input pixels times toCamera); g a Gaussian of
// sigmaPx input pixels peaking on the keypoint at the batch's peak (1, or
// lower for a hidden keypoint).
ObserverLossTerms observerLoss(const torch::Tensor& heatmaps, const ObserverBatch& batch, const ObserverSpec& spec,
                               double gammaHeatmap, double gammaKeypoint, double sigmaPx, double toCamera);

// The labelled images of a COCO file at the network's input size (the first
// `count` labelled ones when count > 0), split by the file's train/validation
// split; a set without validation images holds out its last training image.
void loadObserverSamples(const std::string& annotationsFile, const std::string& imagesDir, const ObjectModel& object,
                         const CameraModel& camera, const ObserverSpec& spec, int count,
                         std::vector<ObserverSample>& train, std::vector<ObserverSample>& validation);

// A sample of an image already at the network's input size, labelled by
// keypoints in camera pixels (NaN: not labelled): the keypoints in input
// pixels, and the object's outline where they fit a rigid view.
// `occluded` (empty, or one flag per keypoint): the keypoints labelled hidden.
ObserverSample labelledSample(const cv::Mat& inputImage, const Eigen::VectorXd& cameraPixels, const CameraModel& camera,
                              const ObjectModel& object, const std::vector<bool>& occluded = {});

cv::Mat toMat(const RgbImage& image);

}  // namespace hyperservo
