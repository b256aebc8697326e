#pragma once
// The neural observer (paper's NO, DESIGN §5) in LibTorch: RGB image ->
// n heatmaps -> spatial softmax -> n keypoints. Include only from core's
// sources and tests; widgets see NeuralObserver (observe/neural_observer.h).
//
//   ObserverNet net(ObserverSpec{"light", 4});
//   torch::Tensor heatmaps = net->forward(images);               // [B, n, h, w]
//   torch::Tensor pixels = heatmapPositions(heatmaps, 8);        // [B, n, 2], input pixels

#include "nn/model_file.h"
#include "nn/observer_spec.h"

#include <torch/torch.h>

#include <string>
#include <vector>

namespace hyperservo {

// The network regresses heatmaps that peak at 1 on each keypoint (the
// paper's h, trained against a Gaussian g); keypoint positions come from a
// spatial softmax of the heatmap sharpened by this temperature.
constexpr double kSoftmaxTemperature = 25.0;

// The observer's input stage, as a camera's auto exposure: an image ([B, 3,
// h, w], 0..1) whose brightest surfaces (the 99.5th percentile of luminance)
// lie below kAutoExposureTarget is brightened until they reach it, by at most
// kAutoExposureMaxGain; a well-lit image passes unchanged. A dim scene (the
// unseen scene's weak, low light) then looks like the lab's to the detector.
constexpr double kAutoExposurePercentile = 0.995;
constexpr double kAutoExposureTarget = 240.0 / 255.0;
constexpr double kAutoExposureMaxGain = 4.0;
torch::Tensor autoExposed(const torch::Tensor& images);

// Probabilities over each map (softmax over its h*w cells).
torch::Tensor spatialSoftmax(const torch::Tensor& logits);
// The keypoint positions of heatmaps by spatial softmax, [B, n, 2] in input
// pixels: the paper's differentiable estimate, used by the training loss.
torch::Tensor heatmapPositions(const torch::Tensor& heatmaps, int stride);
// The keypoint positions at each map's peak refined below one cell by a
// parabola through the log of the peak and its neighbours along each axis
// (exact for the Gaussian the network is trained to output). A sharpened
// softmax snaps to cell centres (+-stride/2 pixels of error); this does not.
torch::Tensor heatmapPeakPositions(const torch::Tensor& heatmaps, int stride);

// A local maximum of one keypoint's heatmap, refined as heatmapPeakPositions
// refines the global one; x, y in input pixels.
struct HeatmapPeak {
  double x = 0, y = 0, value = 0;
};
// heatmapPeakPositions and each map's peak value for one image's [n, h, w]
// maps, as plain loops without autograd (a decoded frame's dozen small tensor
// operations cost more than the loops).
std::vector<HeatmapPeak> heatmapStrongestPeaks(const torch::Tensor& heatmaps, int stride);
// For each map of `heatmaps` ([n, h, w], one image), its local maxima (over
// the 8 neighbours) of at least `minimumValue`, strongest first, at most
// `perKeypoint` of them.
std::vector<std::vector<HeatmapPeak>> heatmapLocalPeaks(const torch::Tensor& heatmaps, int stride, double minimumValue,
                                                        int perKeypoint);
// Expected position of each heatmap under its probabilities, in input pixels
// (pixel centres at integers): [B, n, 2] as (x, y).
torch::Tensor expectedPositions(const torch::Tensor& probabilities, int stride);

// Heatmap cells [x0, x1) x [y0, y1), clamped to the map by forwardWindow.
struct HeatmapWindow {
  int64_t x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

class ObserverNetImpl : public torch::nn::Module {
 public:
  explicit ObserverNetImpl(const ObserverSpec& spec);
  torch::Tensor forward(const torch::Tensor& images);  // [B, 3, H, W] in 0..1 -> heatmaps [B, n, h, w]
  // forward() inside `window` and 0 outside it. The light backbone computes
  // its stride-8 and stride-32 features over the whole image and its fusion
  // and head only over the window and a margin of kWindowMarginCells, so each
  // cell inside is forward()'s (to float rounding) at a fraction of the cost:
  // a tracker's search around the last keypoints. ResNet-18: forward() masked.
  torch::Tensor forwardWindow(const torch::Tensor& images, HeatmapWindow window);
  static constexpr int64_t kWindowMarginCells = 3;  // stride-8 cells
  // For an inference-only copy (NeuralObserver's): eval mode, each batch norm
  // folded into its convolution, weights and activations channels last (what
  // oneDNN runs fastest). The outputs stay forward()'s to float rounding; the
  // copy must not be trained after.
  void freezeForInference();
  const ObserverSpec& spec() const { return spec_; }
  void exportTo(ModelFile& file);
  void importFrom(const ModelFile& file);  // throws InputError on missing or mis-shaped tensors

 private:
  // The backbone's input: autoExposed, standardised (channels last when frozen).
  torch::Tensor networkInput(const torch::Tensor& images) const;
  ObserverSpec spec_;
  bool frozen_ = false;
  torch::nn::Sequential backbone_{nullptr};
  torch::nn::Sequential head_{nullptr};
};
TORCH_MODULE(ObserverNet);

ObserverSpec observerSpecFromMetadata(const nlohmann::json& metadata, const std::string& file);

}  // namespace hyperservo
