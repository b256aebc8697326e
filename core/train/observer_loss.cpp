#include "train/observer_loss.h"

#include "data/annotations.h"
#include "observe/heatmap_decoding.h"
#include "render/image.h"
#include "util/errors.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>

namespace hyperservo {

namespace fs = std::filesystem;

cv::Mat toMat(const RgbImage& image) {
  return cv::Mat(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.data.data())).clone();
}

ObserverBatch makeObserverBatch(const std::vector<ObserverSample>& samples, double occludedPeak) {
  const int64_t batchSize = static_cast<int64_t>(samples.size());
  const int height = samples[0].image.rows, width = samples[0].image.cols;
  const int64_t keypointCount = static_cast<int64_t>(samples[0].keypoints.size());
  ObserverBatch batch;
  batch.images = torch::empty({batchSize, height, width, 3}, torch::kUInt8);
  batch.targets = torch::zeros({batchSize, keypointCount, 2});
  batch.mask = torch::zeros({batchSize, keypointCount});
  batch.peaks = torch::ones({batchSize, keypointCount});
  for (int64_t i = 0; i < batchSize; ++i) {
    std::memcpy(batch.images[i].data_ptr(), samples[i].image.data, static_cast<std::size_t>(height) * width * 3);
    for (int64_t k = 0; k < keypointCount; ++k) {
      batch.targets[i][k][0] = samples[i].keypoints[k].x;
      batch.targets[i][k][1] = samples[i].keypoints[k].y;
      batch.mask[i][k] = samples[i].labeled[k] ? 1.0f : 0.0f;
      if (k < static_cast<int64_t>(samples[i].occluded.size()) && samples[i].occluded[k])
        batch.peaks[i][k] = static_cast<float>(occludedPeak);
    }
  }
  batch.images = batch.images.permute({0, 3, 1, 2}).to(torch::kFloat32).div_(255.0);
  return batch;
}

// The paper's loss per keypoint: gamma_h * sum (g - h)^2 + gamma_k * |s - E[x]|^2,
// s and E[x] in camera pixels; g a Gaussian peaking at 1 on the keypoint (at
// batch.peaks for a hidden one), h the
// regressed heatmap, E[x] its spatial-softmax position. The error reported is
// the observer's: at the heatmap's refined peak.
ObserverLossTerms observerLoss(const torch::Tensor& heatmaps, const ObserverBatch& batch, const ObserverSpec& spec,
                               double gammaHeatmap, double gammaKeypoint, double sigmaPx, double toCamera) {
  const int64_t rows = heatmaps.size(2), cols = heatmaps.size(3);
  const torch::Tensor xs = torch::arange(cols).to(torch::kFloat32) * spec.stride + 0.5 * (spec.stride - 1);
  const torch::Tensor ys = torch::arange(rows).to(torch::kFloat32) * spec.stride + 0.5 * (spec.stride - 1);
  const torch::Tensor tx = batch.targets.select(2, 0).unsqueeze(2).unsqueeze(3);  // [B,n,1,1]
  const torch::Tensor ty = batch.targets.select(2, 1).unsqueeze(2).unsqueeze(3);
  torch::Tensor target = batch.peaks.unsqueeze(2).unsqueeze(3) *
                         torch::exp(-((xs.view({1, 1, 1, cols}) - tx).pow(2) + (ys.view({1, 1, rows, 1}) - ty).pow(2)) /
                                    (2 * sigmaPx * sigmaPx));
  const torch::Tensor heatmapTerm = (target - heatmaps).pow(2).flatten(2).sum(2);  // [B,n]
  const torch::Tensor positions = heatmapPositions(heatmaps, spec.stride);         // input pixels
  const torch::Tensor offset = (positions - batch.targets) * toCamera;             // camera pixels
  const torch::Tensor keypointTerm = offset.pow(2).sum(2);
  const torch::Tensor perKeypoint = gammaHeatmap * heatmapTerm + gammaKeypoint * keypointTerm;
  const torch::Tensor valid = batch.mask.sum().clamp_min(1.0);
  ObserverLossTerms terms;
  terms.total = (perKeypoint * batch.mask).sum() / valid;
  // The reported error is the one the observer makes: at the refined peak.
  const torch::Tensor peakOffset = (heatmapPeakPositions(heatmaps.detach(), spec.stride) - batch.targets) * toCamera;
  terms.errorPx = (peakOffset.pow(2).sum(2).sqrt() * batch.mask).sum().item<double>();
  terms.count = batch.mask.sum().item<double>();
  return terms;
}

ObserverSample labelledSample(const cv::Mat& inputImage, const Eigen::VectorXd& cameraPixels, const CameraModel& camera,
                              const ObjectModel& object, const std::vector<bool>& occluded) {
  const double toCamera = static_cast<double>(camera.width) / inputImage.cols;
  // Camera pixel centres at integers -> input pixel centres at integers.
  auto toInput = [toCamera](double pixelU, double pixelV) {
    return cv::Point2f(static_cast<float>(toInputPixel(pixelU, toCamera)),
                       static_cast<float>(toInputPixel(pixelV, toCamera)));
  };
  ObserverSample sample;
  sample.image = inputImage;
  for (Eigen::Index k = 0; 2 * k + 1 < cameraPixels.size(); ++k) {
    const double pixelU = cameraPixels(2 * k), pixelV = cameraPixels(2 * k + 1);
    const bool labelled = std::isfinite(pixelU) && std::isfinite(pixelV);
    sample.keypoints.push_back(labelled ? toInput(pixelU, pixelV) : cv::Point2f(0, 0));
    sample.labeled.push_back(labelled);
    sample.occluded.push_back(labelled && static_cast<std::size_t>(k) < occluded.size() &&
                              occluded[static_cast<std::size_t>(k)]);
  }
  for (const cv::Point2f& p : projectedObjectOutline(camera, object, cameraPixels))
    sample.outline.push_back(toInput(p.x, p.y));
  return sample;
}

void loadObserverSamples(const std::string& annotationsFile, const std::string& imagesDir, const ObjectModel& object,
                         const CameraModel& camera, const ObserverSpec& spec, int count,
                         std::vector<ObserverSample>& train, std::vector<ObserverSample>& validation) {
  // Data: the labelled images of the file (the first `count` of them, as the
  // paper's n annotations), by the file's 80/20 split.
  const AnnotationSet annotations = AnnotationSet::loadCoco(annotationsFile, object);
  int used = 0;
  for (int i = 0; i < annotations.size(); ++i) {
    const AnnotatedImage& labels = annotations.image(i);
    if (labels.labeledCount() == 0) continue;
    if (count > 0 && used >= count) break;
    ++used;
    const bool isValidation = labels.split == Split::Validation;
    const std::string file = (fs::path(imagesDir) / labels.file).string();
    const RgbImage image = loadCameraImage(file, camera);
    cv::Mat small;
    cv::resize(toMat(image), small, cv::Size(spec.inputWidth, spec.inputHeight), 0, 0, cv::INTER_AREA);
    Eigen::VectorXd labelledPixels(2 * labels.keypoints.size());
    std::vector<bool> occluded(labels.keypoints.size());
    for (std::size_t k = 0; k < labels.keypoints.size(); ++k) {
      const KeypointLabel& label = labels.keypoints[k];
      labelledPixels(2 * k) = label.labeled() ? label.u : std::nan("");
      labelledPixels(2 * k + 1) = label.labeled() ? label.v : std::nan("");
      occluded[k] = label.visibility == Visibility::Occluded;
    }
    (isValidation ? validation : train).push_back(labelledSample(small, labelledPixels, camera, object, occluded));
  }
  if (train.empty()) throw InputError(annotationsFile + ": no labelled training images");
  if (validation.empty()) {
    // A tiny set may have no validation image: hold out the last training one.
    validation.push_back(train.back());
    if (train.size() > 1) train.pop_back();
  }
}

}  // namespace hyperservo
