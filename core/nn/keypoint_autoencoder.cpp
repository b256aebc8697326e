#include "nn/keypoint_autoencoder.h"
#include "nn/module_tensors.h"

#include "util/errors.h"

#include <vector>

namespace hyperservo {

namespace nn = torch::nn;

namespace {

// Appends convolution, batch norm and ReLU to `layers` (flat: Sequentials do not nest).
void addConvBnRelu(nn::Sequential& layers, int in, int out, int kernel, int stride = 1, int dilation = 1) {
  layers->push_back(nn::Conv2d(nn::Conv2dOptions(in, out, kernel)
                                   .stride(stride)
                                   .padding(dilation * (kernel / 2))
                                   .dilation(dilation)
                                   .bias(false)));
  layers->push_back(nn::BatchNorm2d(out));
  layers->push_back(nn::ReLU(true));
}

torch::Tensor resizedTo(const torch::Tensor& input, const torch::Tensor& like) {
  return torch::nn::functional::interpolate(input, torch::nn::functional::InterpolateFuncOptions()
                                                       .size(std::vector<int64_t>{like.size(2), like.size(3)})
                                                       .mode(torch::kBilinear)
                                                       .align_corners(false));
}

}  // namespace

KeypointAutoencoderImpl::KeypointAutoencoderImpl(const KeypointAutoencoderSpec& spec) : spec_(spec) {
  // Encoder: stride-4 features, with context from strides 8, 16 and 32
  // brought back to them. A point of a symmetric body (a rim point at some
  // angle from the handle) is placed by fine features read against each scale.
  fine_ = nn::Sequential();
  addConvBnRelu(fine_, 3, 16, 3, 2);
  addConvBnRelu(fine_, 16, 16, 3);
  addConvBnRelu(fine_, 16, 32, 3, 2);
  addConvBnRelu(fine_, 32, 32, 3);
  stride8_ = nn::Sequential();
  addConvBnRelu(stride8_, 32, 48, 3, 2);
  addConvBnRelu(stride8_, 48, 48, 3);
  stride16_ = nn::Sequential();
  addConvBnRelu(stride16_, 48, 64, 3, 2);
  addConvBnRelu(stride16_, 64, 64, 3);
  coarse_ = nn::Sequential();
  addConvBnRelu(coarse_, 64, 64, 3, 2);
  addConvBnRelu(coarse_, 64, 64, 3, 1, 2);
  head_ = nn::Sequential();
  addConvBnRelu(head_, 32 + 48 + 64 + 64, 48, 3);
  addConvBnRelu(head_, 48, 32, 3);
  head_->push_back(nn::Conv2d(nn::Conv2dOptions(32, spec.keypoints, 1)));
  register_module("fine", fine_);
  register_module("stride8", stride8_);
  register_module("stride16", stride16_);
  register_module("coarse", coarse_);
  register_module("head", head_);

  // Decoder: from the K Gaussian maps down to stride 32 and back, then up to
  // the reconstruction's stride 2.
  decodeIn_ = nn::Sequential();
  addConvBnRelu(decodeIn_, spec.keypoints, 32, 3);
  decodeDown_ = nn::Sequential();
  addConvBnRelu(decodeDown_, 32, 48, 3, 2);
  addConvBnRelu(decodeDown_, 48, 64, 3, 2);
  addConvBnRelu(decodeDown_, 64, 64, 3, 2);
  addConvBnRelu(decodeDown_, 64, 64, 3, 1, 2);
  decodeMid_ = nn::Sequential();
  addConvBnRelu(decodeMid_, 32 + 64, 32, 3);
  decodeOut_ = nn::Sequential();
  addConvBnRelu(decodeOut_, 32, 16, 3);
  decodeOut_->push_back(nn::Conv2d(nn::Conv2dOptions(16, 2 + spec.parts, 3).padding(1)));
  register_module("decode_in", decodeIn_);
  register_module("decode_down", decodeDown_);
  register_module("decode_mid", decodeMid_);
  register_module("decode_out", decodeOut_);
}

torch::Tensor KeypointAutoencoderImpl::keypointLogits(const torch::Tensor& images) {
  const torch::Tensor input = (images - 0.45) / 0.25;
  const torch::Tensor fine = fine_->forward(input);
  const torch::Tensor at8 = stride8_->forward(fine);
  const torch::Tensor at16 = stride16_->forward(at8);
  const torch::Tensor at32 = coarse_->forward(at16);
  return kKeypointLogitScale *
         head_->forward(torch::cat({fine, resizedTo(at8, fine), resizedTo(at16, fine), resizedTo(at32, fine)}, 1));
}

namespace {

// Expected cell (x, y) of each map under its spatial softmax: [B, K, 2].
torch::Tensor softArgmaxCells(const torch::Tensor& logits) {
  const int64_t batch = logits.size(0), count = logits.size(1), height = logits.size(2), width = logits.size(3);
  const torch::Tensor probabilities = torch::softmax(logits.reshape({batch, count, -1}), -1).reshape_as(logits);
  const torch::Tensor xs = torch::arange(width, logits.options()).view({1, 1, 1, width});
  const torch::Tensor ys = torch::arange(height, logits.options()).view({1, 1, height, 1});
  const torch::Tensor expectedX = (probabilities * xs).sum({2, 3});
  const torch::Tensor expectedY = (probabilities * ys).sum({2, 3});
  return torch::stack({expectedX, expectedY}, -1);
}

// Map cells to input pixels: cell c covers pixels [c s, (c + 1) s).
torch::Tensor cellsToPixels(const torch::Tensor& cells) { return (cells + 0.5) * kKeypointMapStride - 0.5; }

}  // namespace

KeypointBottleneck KeypointAutoencoderImpl::encode(const torch::Tensor& images, double precision) {
  const torch::Tensor logits = keypointLogits(images);
  const int64_t batch = logits.size(0), count = logits.size(1), height = logits.size(2), width = logits.size(3);
  KeypointBottleneck out;
  const torch::Tensor cells = softArgmaxCells(logits);
  out.positions = cellsToPixels(cells);
  out.presence = torch::sigmoid(std::get<0>(logits.reshape({batch, count, -1}).max(-1)));
  const torch::Tensor xs = torch::arange(width, logits.options()).view({1, 1, 1, width});
  const torch::Tensor ys = torch::arange(height, logits.options()).view({1, 1, height, 1});
  const torch::Tensor dx = xs - cells.select(-1, 0).view({batch, count, 1, 1});
  const torch::Tensor dy = ys - cells.select(-1, 1).view({batch, count, 1, 1});
  out.gaussians = torch::exp(-precision * (dx * dx + dy * dy));
  out.maps = out.gaussians * out.presence.view({batch, count, 1, 1});
  return out;
}

torch::Tensor KeypointAutoencoderImpl::keypointPositions(const torch::Tensor& images) {
  return cellsToPixels(softArgmaxCells(keypointLogits(images)));
}

torch::Tensor KeypointAutoencoderImpl::decode(const torch::Tensor& maps) {
  const torch::Tensor in = decodeIn_->forward(maps);
  const torch::Tensor context = resizedTo(decodeDown_->forward(in), in);
  const torch::Tensor middle = decodeMid_->forward(torch::cat({in, context}, 1));
  const torch::Tensor up = torch::nn::functional::interpolate(middle, torch::nn::functional::InterpolateFuncOptions()
                                                                          .scale_factor(std::vector<double>{2.0, 2.0})
                                                                          .mode(torch::kBilinear)
                                                                          .align_corners(false));
  return decodeOut_->forward(up);
}

void KeypointAutoencoderImpl::exportTo(ModelFile& file) { exportModuleTensors(*this, file); }

void KeypointAutoencoderImpl::importFrom(const ModelFile& file) { importModuleTensors(*this, file, "observer"); }

KeypointAutoencoderSpec keypointAutoencoderSpecFromMetadata(const nlohmann::json& metadata, const std::string& file) {
  if (metadata.value("format", "") != kUnsupervisedObserverFormat) {
    throw InputError(file + ": not an unsupervised observer model (format \"" + metadata.value("format", "") +
                     "\", expected \"" + kUnsupervisedObserverFormat + "\")");
  }
  KeypointAutoencoderSpec spec;
  auto positive = [&](const char* key, int fallback) {
    const auto field = metadata.find(key);
    if (field == metadata.end()) return fallback;
    if (!field->is_number_integer() || field->get<int>() < 1) {
      throw InputError(file + ": metadata." + key + ": expected a positive integer, got " + field->dump());
    }
    return field->get<int>();
  };
  spec.keypoints = positive("keypoints", 0);
  spec.parts = positive("parts", 1);
  spec.inputWidth = positive("input_width", spec.inputWidth);
  spec.inputHeight = positive("input_height", spec.inputHeight);
  if (spec.keypoints < 1) throw InputError(file + ": metadata.keypoints: missing");
  if (!keypointAutoencoderTakesInput(spec.inputWidth, spec.inputHeight)) {
    throw InputError(file + ": metadata.input_width, input_height: expected multiples of 32 and 8, got " +
                     std::to_string(spec.inputWidth) + " x " + std::to_string(spec.inputHeight));
  }
  return spec;
}

UnsupervisedLoss unsupervisedKeypointLoss(const KeypointBottleneck& bottleneck, const torch::Tensor& rebuilt,
                                          const torch::Tensor& depthTarget, const torch::Tensor& classTarget,
                                          double keepShare, int inputWidth, int inputHeight,
                                          const torch::Tensor& classWeights, double separationSharpness) {
  namespace F = torch::nn::functional;
  const int64_t batch = rebuilt.size(0);
  const int64_t cells = depthTarget[0].numel();
  const int64_t kept = std::max<int64_t>(1, static_cast<int64_t>(keepShare * static_cast<double>(cells)));
  auto hardest = [&](const torch::Tensor& perCell) {
    return std::get<0>(perCell.reshape({batch, -1}).topk(kept, -1, true, false)).mean();
  };
  UnsupervisedLoss loss;
  loss.depth = hardest(
      F::smooth_l1_loss(rebuilt.narrow(1, 0, 1), depthTarget, F::SmoothL1LossFuncOptions().reduction(torch::kNone)));
  F::CrossEntropyFuncOptions crossEntropy = F::CrossEntropyFuncOptions().reduction(torch::kNone);
  if (classWeights.defined()) crossEntropy.weight(classWeights);
  loss.segmentation = hardest(F::cross_entropy(rebuilt.narrow(1, 1, rebuilt.size(1) - 1), classTarget, crossEntropy));

  // Positions in image halves (-1..1 across each axis), as KOVIS measures them.
  const torch::Tensor scale =
      torch::tensor({2.0 / inputWidth, 2.0 / inputHeight}, bottleneck.positions.options()).view({1, 1, 2});
  const torch::Tensor normalized = bottleneck.positions * scale;
  const int64_t count = normalized.size(1);
  std::vector<torch::Tensor> pairs;
  for (int64_t i = 0; i + 1 < count; ++i) {
    for (int64_t j = i + 1; j < count; ++j) {
      const torch::Tensor distance = (normalized.select(1, i) - normalized.select(1, j)).norm(2, -1);
      pairs.push_back(torch::exp(-separationSharpness * distance).mean());
    }
  }
  loss.separation = pairs.empty() ? torch::zeros({}, rebuilt.options()) : torch::stack(pairs).mean();
  const torch::Tensor background = classTarget.eq(0).to(torch::kFloat32).unsqueeze(1);
  const torch::Tensor outside =
      F::interpolate(background, F::InterpolateFuncOptions()
                                     .size(std::vector<int64_t>{bottleneck.maps.size(2), bottleneck.maps.size(3)})
                                     .mode(torch::kArea));
  loss.inside = 50.0 * (bottleneck.gaussians * outside).mean();
  loss.total = loss.depth + loss.segmentation + loss.separation + loss.inside;
  return loss;
}

torch::Tensor turnedImages(const torch::Tensor& images, const torch::Tensor& angles) {
  // affine_grid maps each output pixel to the input pixel it samples, in
  // normalized coordinates (x / (W / 2), y / (H / 2) about the centre): the
  // turn by -angle there, with the aspect ratio undone.
  const double width = static_cast<double>(images.size(3)), height = static_cast<double>(images.size(2));
  const torch::Tensor cosine = torch::cos(angles), sine = torch::sin(angles);
  const torch::Tensor zero = torch::zeros_like(angles);
  const torch::Tensor theta = torch::stack({torch::stack({cosine, sine * (height / width), zero}, -1),
                                            torch::stack({-sine * (width / height), cosine, zero}, -1)},
                                           1);
  namespace F = torch::nn::functional;
  const torch::Tensor grid = F::affine_grid(theta, images.sizes(), false);
  return F::grid_sample(images, grid, F::GridSampleFuncOptions().mode(torch::kBilinear).align_corners(false));
}

torch::Tensor turnedPositions(const torch::Tensor& positions, const torch::Tensor& angles, int width, int height) {
  const torch::Tensor centre =
      torch::tensor({0.5 * (width - 1), 0.5 * (height - 1)}, positions.options()).view({1, 1, 2});
  const torch::Tensor relative = positions - centre;
  const torch::Tensor cosine = torch::cos(angles).view({-1, 1}), sine = torch::sin(angles).view({-1, 1});
  const torch::Tensor across = relative.select(-1, 0), down = relative.select(-1, 1);
  return torch::stack({cosine * across - sine * down, sine * across + cosine * down}, -1) + centre;
}

torch::Tensor turnEquivarianceLoss(const torch::Tensor& positionsOfTurned, const torch::Tensor& turnedOriginals,
                                   int width, int height) {
  const torch::Tensor scale = torch::tensor({2.0 / width, 2.0 / height}, positionsOfTurned.options()).view({1, 1, 2});
  return ((positionsOfTurned - turnedOriginals) * scale).pow(2).sum(-1).mean();
}

torch::Tensor triangulatedObjectPoints(const torch::Tensor& positions, const ViewPoses& views) {
  const torch::Tensor cameraX = (positions.select(-1, 0) + 0.5) * views.cameraPerInputX - 0.5;
  const torch::Tensor cameraY = (positions.select(-1, 1) + 0.5) * views.cameraPerInputY - 0.5;
  const torch::Tensor rays =
      torch::stack({(cameraX - views.cx) / views.fx, (cameraY - views.cy) / views.fy, torch::ones_like(cameraX)},
                   -1);  // [B, K, 3], camera frame
  // The point nearest every ray: sum of (I - d d^T)(X - c) = 0.
  const torch::Tensor directions = torch::nn::functional::normalize(
      torch::einsum("bij,bkj->bki", {views.rotations, rays}), torch::nn::functional::NormalizeFuncOptions().dim(-1));
  const torch::Tensor eye = torch::eye(3, positions.options()).view({1, 1, 3, 3});
  const torch::Tensor across = eye - directions.unsqueeze(-1) * directions.unsqueeze(-2);      // [B, K, 3, 3]
  const torch::Tensor system = across.sum(0) + 1e-9 * eye.squeeze(0);                          // [K, 3, 3]
  const torch::Tensor target = torch::einsum("bkij,bj->bki", {across, views.centres}).sum(0);  // [K, 3]
  return torch::linalg::solve(system, target.unsqueeze(-1), true).squeeze(-1);
}

namespace {

// Each view's unit line of sight to the points' middle (held fixed): [B, 3].
torch::Tensor linesOfSight(const torch::Tensor& points, const torch::Tensor& centres) {
  return torch::nn::functional::normalize(points.detach().mean(0).unsqueeze(0) - centres,
                                          torch::nn::functional::NormalizeFuncOptions().dim(-1));
}

}  // namespace

torch::Tensor objectPointSpreadLoss(const torch::Tensor& points, const torch::Tensor& centres, double scaleMetres) {
  const int64_t count = points.size(0);
  if (count < 2) return torch::zeros({}, points.options());
  // A pair's distance is the part of its offset across each view's line of sight.
  const torch::Tensor sight = linesOfSight(points, centres);
  const torch::Tensor offsets = points.unsqueeze(0) - points.unsqueeze(1);     // [K, K, 3]
  const torch::Tensor along = torch::einsum("ijc,bc->bij", {offsets, sight});  // [B, K, K]
  const torch::Tensor across = (offsets.pow(2).sum(-1).unsqueeze(0) - along.pow(2)).clamp_min(0.0);
  const torch::Tensor distances = (across + 1e-12).sqrt();
  const torch::Tensor pairs = torch::triu(torch::ones({count, count}, points.options()), 1).unsqueeze(0);
  return (torch::exp(-distances / scaleMetres) * pairs).sum() / (pairs.sum() * centres.size(0));
}

torch::Tensor objectPointBreadthLoss(const torch::Tensor& points, const torch::Tensor& centres, double scaleMetres) {
  const int64_t count = points.size(0);
  if (count < 3) return torch::zeros({}, points.options());
  const torch::Tensor sight = linesOfSight(points, centres);
  const torch::Tensor offsets = points - points.mean(0, true);  // [K, 3]
  // Offsets with the part along each view's line of sight taken out: [B, K, 3].
  const torch::Tensor along = torch::einsum("kc,bc->bk", {offsets, sight});
  const torch::Tensor across = offsets.unsqueeze(0) - along.unsqueeze(-1) * sight.unsqueeze(1);
  const torch::Tensor covariance = torch::einsum("bki,bkj->bij", {across, across}) / static_cast<double>(count);
  // Ascending: ~0 along the line of sight, then the narrower and the wider extent across it.
  const torch::Tensor narrower = torch::linalg::eigvalsh(covariance, "L").select(-1, 1).clamp_min(0.0);
  // 1 mm keeps the root's gradient finite for points on one line.
  return torch::exp(-(narrower + 1e-6).sqrt() / scaleMetres).mean();
}

torch::Tensor multiViewConsistencyLoss(const torch::Tensor& positions, const torch::Tensor& points,
                                       const ViewPoses& views, int width, int height) {
  const int64_t batch = positions.size(0);
  // Held fixed: the detections move to the point, not the point to them.
  const torch::Tensor meeting = points.detach();
  // Its projection in each view: cX = oRc^T (X - c).
  const torch::Tensor inCamera =
      torch::einsum("bji,bkj->bki", {views.rotations, meeting.unsqueeze(0) - views.centres.view({batch, 1, 3})});
  const torch::Tensor depth = inCamera.select(-1, 2);
  const torch::Tensor inFront = depth.gt(1e-2).to(positions.dtype());
  const torch::Tensor safeDepth = depth.clamp_min(1e-2);
  const torch::Tensor projectedX =
      ((views.fx * inCamera.select(-1, 0) / safeDepth + views.cx) + 0.5) / views.cameraPerInputX - 0.5;
  const torch::Tensor projectedY =
      ((views.fy * inCamera.select(-1, 1) / safeDepth + views.cy) + 0.5) / views.cameraPerInputY - 0.5;
  const torch::Tensor squared = ((positions.select(-1, 0) - projectedX) * (2.0 / width)).pow(2) +
                                ((positions.select(-1, 1) - projectedY) * (2.0 / height)).pow(2);
  return (squared * inFront).sum() / inFront.sum().clamp_min(1.0);
}

}  // namespace hyperservo
