#pragma once
// Unsupervised keypoints in the manner of KOVIS (Puang et al., IROS 2020), in
// LibTorch: an encoder turns an image into K maps, a spatial softmax into K
// keypoints (and a presence each), and a decoder must rebuild the scene's
// depth and a segmentation of the object's parts from Gaussians drawn at
// those keypoints alone. So the keypoints are whatever lets the decoder rebuild the view; no label
// names them. Include only from core's sources and tests; widgets see
// UnsupervisedObserver (observe/unsupervised_observer.h).
//
//   KeypointAutoencoder net(KeypointAutoencoderSpec{8});
//   KeypointBottleneck b = net->encode(images, /*precision=*/2.5);  // b.positions: [B, K, 2] input pixels
//   torch::Tensor rebuilt = net->decode(b.maps);                     // [B, 2 + parts, H/2, W/2]: depth, classes

#include "nn/model_file.h"

#include <torch/torch.h>

#include <string>

namespace hyperservo {

struct KeypointAutoencoderSpec {
  int keypoints = 8;
  // The object's parts (its meshes: the cup's body and handle) that the
  // decoder segments, besides the background, as KOVIS segments its
  // objects: a part that breaks the object's symmetry is what makes the
  // keypoints turn with it.
  int parts = 1;
  int inputWidth = 128, inputHeight = 96;  // the camera image is resized to this
};

// The input sizes the network takes; a model file and a training run are held to the same rule.
inline bool keypointAutoencoderTakesInput(int width, int height) { return width % 32 == 0 && height % 8 == 0; }

// A keypoint map cell, and a cell of the rebuilt depth and segmentation, in input pixels.
constexpr int kKeypointMapStride = 4;
constexpr int kReconstructionStride = 2;
// The rebuilt depth is (Z - kDepthCentreM) / kDepthScaleM, Z clipped to
// [kDepthNearM, kDepthFarM] (background: far).
constexpr double kDepthNearM = 0.05, kDepthFarM = 0.6, kDepthCentreM = 0.3, kDepthScaleM = 0.15;

// The maps' logits are scaled by this before the spatial softmax: a softmax
// that is not peaked puts its expected position between the peak and the
// image centre, and the network learns to sharpen it only slowly.
constexpr double kKeypointLogitScale = 4.0;

struct KeypointBottleneck {
  torch::Tensor positions;  // [B, K, 2]: (x, y) in input pixels, pixel centres at integers
  torch::Tensor presence;   // [B, K], 0..1: the sigmoid of each map's strongest logit
  torch::Tensor maps;       // [B, K, h, w]: a Gaussian at each keypoint, times its presence
  torch::Tensor gaussians;  // [B, K, h, w]: the same Gaussians, whatever the presence
};

class KeypointAutoencoderImpl : public torch::nn::Module {
 public:
  explicit KeypointAutoencoderImpl(const KeypointAutoencoderSpec& spec);
  // images: [B, 3, H, W] in 0..1. precision: the Gaussians' exp(-precision d^2), d in map cells.
  KeypointBottleneck encode(const torch::Tensor& images, double precision);
  // The keypoints alone (no Gaussians): what the observer needs.
  torch::Tensor keypointPositions(const torch::Tensor& images);
  // [B, 1 + 1 + parts, H/2, W/2]: normalized depth, then the logits of background and each part.
  torch::Tensor decode(const torch::Tensor& maps);
  const KeypointAutoencoderSpec& spec() const { return spec_; }
  void exportTo(ModelFile& file);
  void importFrom(const ModelFile& file);  // throws InputError on missing or mis-shaped tensors

 private:
  torch::Tensor keypointLogits(const torch::Tensor& images);
  KeypointAutoencoderSpec spec_;
  torch::nn::Sequential fine_{nullptr}, stride8_{nullptr}, stride16_{nullptr}, coarse_{nullptr}, head_{nullptr};
  torch::nn::Sequential decodeIn_{nullptr}, decodeDown_{nullptr}, decodeMid_{nullptr}, decodeOut_{nullptr};
};
TORCH_MODULE(KeypointAutoencoder);

// Throws InputError naming the file: not an unsupervised observer model, or a bad field.
KeypointAutoencoderSpec keypointAutoencoderSpecFromMetadata(const nlohmann::json& metadata, const std::string& file);
inline constexpr const char* kUnsupervisedObserverFormat = "hyperservo-unsupervised-observer";

// KOVIS's losses, our weights: depth (smooth L1) and segmentation (cross
// entropy over background and parts), each over the keepShare hardest cells
// of every image (KOVIS's bootstrap);
// separation, exp(-separationSharpness d) for each pair of keypoints (d in
// image halves; KOVIS's sharpness is 20), so that two keypoints do not sit on
// one spot; inside, the Gaussians' mass off the object, so that keypoints lie
// on it. Neither is weighed by presence: keypoints dodged both by fading.
struct UnsupervisedLoss {
  torch::Tensor depth, segmentation, separation, inside, total;
};
// depthTarget [B, 1, H/2, W/2] normalized; classTarget [B, H/2, W/2] long:
// 0 background, 1 + i part i.
UnsupervisedLoss unsupervisedKeypointLoss(const KeypointBottleneck& bottleneck, const torch::Tensor& rebuilt,
                                          const torch::Tensor& depthTarget, const torch::Tensor& classTarget,
                                          double keepShare, int inputWidth, int inputHeight,
                                          const torch::Tensor& classWeights = {}, double separationSharpness = 20.0);

// Images [B, 3, H, W] turned about their centre by angles [B] (radians, from
// the image's +x axis towards its +y axis, which points down), zero outside;
// and where input pixel positions [B, K, 2] go under that turn.
torch::Tensor turnedImages(const torch::Tensor& images, const torch::Tensor& angles);
torch::Tensor turnedPositions(const torch::Tensor& positions, const torch::Tensor& angles, int width, int height);
// Ours, beyond KOVIS: the keypoints of a turned image should be the turned
// keypoints (the camera's roll about its axis is free in the protocol). The
// mean squared distance in image halves.
torch::Tensor turnEquivarianceLoss(const torch::Tensor& positionsOfTurned, const torch::Tensor& turnedOriginals,
                                   int width, int height);

// The true camera poses of a batch's views, in the object's frame
// (rotations oRc [B, 3, 3], centres [B, 3]), and the pinhole that turns input
// pixels into rays.
struct ViewPoses {
  torch::Tensor rotations, centres;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;        // camera pixels
  double cameraPerInputX = 1.0, cameraPerInputY = 1.0;  // camera pixels per input pixel
};
// Ours, beyond KOVIS: a keypoint should be one point of the object in every
// view. Its rays over the batch meet (least squares) in a point, `points`
// (triangulatedObjectPoints of these detections, held fixed here); the loss
// is the mean squared distance, in image halves, of each detection to that
// point's projection. The poses are the renderer's, not labels.
torch::Tensor multiViewConsistencyLoss(const torch::Tensor& positions, const torch::Tensor& points,
                                       const ViewPoses& views, int width, int height);
// The point of the object's frame nearest each keypoint's rays over the batch
// (least squares), [K, 3] in metres; differentiable in the positions.
torch::Tensor triangulatedObjectPoints(const torch::Tensor& positions, const ViewPoses& views);
// Ours, beyond KOVIS: distinct keypoints should be distinct points of the
// object as the views see it, not one point seen K times nor points one
// behind another. Over views (camera centres [B, 3]) and pairs, the mean of
// exp(-d / scale), d the pair's distance across the view's line of sight.
torch::Tensor objectPointSpreadLoss(const torch::Tensor& points, const torch::Tensor& centres, double scaleMetres);
// Ours, beyond KOVIS: keypoints on one line leave the turn about that line
// unseen, so they should span a plane as each view sees it. Over views, the
// mean of exp(-w / scale), w the standard deviation of the points across the
// view's line of sight along their narrower direction there.
torch::Tensor objectPointBreadthLoss(const torch::Tensor& points, const torch::Tensor& centres, double scaleMetres);

}  // namespace hyperservo
