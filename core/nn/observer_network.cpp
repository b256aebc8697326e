#include "nn/observer_network.h"
#include "nn/module_tensors.h"

#include "util/errors.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace hyperservo {

namespace nn = torch::nn;

namespace {

// Convolution, batch norm, ReLU (a module, since Sequentials do not nest).
struct ConvBnReluImpl : nn::Module {
  ConvBnReluImpl(int in, int out, int kernel, int stride, int dilation = 1)
      : stride_(stride), padding_(dilation * (kernel / 2)), dilation_(dilation) {
    conv = register_module("conv", nn::Conv2d(nn::Conv2dOptions(in, out, kernel)
                                                  .stride(stride)
                                                  .padding(dilation * (kernel / 2))
                                                  .dilation(dilation)
                                                  .bias(false)));
    bn = register_module("bn", nn::BatchNorm2d(out));
  }
  torch::Tensor forward(const torch::Tensor& input) {
    if (!foldedWeight.defined()) return torch::relu(bn(conv(input)));
    // oneDNN directly: LibTorch's dispatch sends the dilated convolution to
    // its slow reference loop.
    return at::mkldnn_convolution(input, foldedWeight, foldedBias, {padding_, padding_}, {stride_, stride_},
                                  {dilation_, dilation_}, 1)
        .relu_();
  }
  // The batch norm's running statistics folded into the convolution's weights
  // (channels last), for inference: one convolution in place of two passes.
  void fold() {
    torch::NoGradGuard noGrad;
    const torch::Tensor scale = bn->weight / torch::sqrt(bn->running_var + bn->options.eps());
    foldedWeight = (conv->weight * scale.view({-1, 1, 1, 1})).contiguous(torch::MemoryFormat::ChannelsLast);
    foldedBias = bn->bias - bn->running_mean * scale;
  }
  nn::Conv2d conv{nullptr};
  nn::BatchNorm2d bn{nullptr};
  torch::Tensor foldedWeight, foldedBias;
  int64_t stride_, padding_, dilation_;
};
TORCH_MODULE(ConvBnRelu);
ConvBnRelu convBnRelu(int in, int out, int kernel, int stride, int dilation = 1) {
  return ConvBnRelu(in, out, kernel, stride, dilation);
}

// ResNet's basic block: two 3x3 convolutions and a shortcut.
struct BasicBlockImpl : nn::Module {
  BasicBlockImpl(int in, int out, int stride) {
    conv1 = register_module("conv1", nn::Conv2d(nn::Conv2dOptions(in, out, 3).stride(stride).padding(1).bias(false)));
    bn1 = register_module("bn1", nn::BatchNorm2d(out));
    conv2 = register_module("conv2", nn::Conv2d(nn::Conv2dOptions(out, out, 3).padding(1).bias(false)));
    bn2 = register_module("bn2", nn::BatchNorm2d(out));
    if (stride != 1 || in != out) {
      downsample = register_module(
          "downsample",
          nn::Sequential(nn::Conv2d(nn::Conv2dOptions(in, out, 1).stride(stride).bias(false)), nn::BatchNorm2d(out)));
    }
  }
  torch::Tensor forward(const torch::Tensor& input) {
    torch::Tensor output = torch::relu(bn1(conv1(input)));
    output = bn2(conv2(output));
    return torch::relu(output + (downsample ? downsample->forward(input) : input));
  }
  nn::Conv2d conv1{nullptr}, conv2{nullptr};
  nn::BatchNorm2d bn1{nullptr}, bn2{nullptr};
  nn::Sequential downsample{nullptr};
};
TORCH_MODULE(BasicBlock);

// The light backbone: stride-8 features joined with stride-32 context, so
// each heatmap cell sees the whole object (which corner is which depends on
// the tag's code, not on the corner's own neighbourhood). At stride 4 the
// joined features are upsampled once more and joined with the stride-4
// features, for a heatmap twice as fine (the 600-annotation model: 2.5 px on
// held-out lab renders at stride 8, 16 camera pixels per cell; 1.6 px at 4).
struct LightBackboneImpl : nn::Module {
  explicit LightBackboneImpl(int stride) : stride_(stride) {
    fine = register_module("fine",
                           nn::Sequential(ConvBnRelu(3, 24, 3, 2), ConvBnRelu(24, 32, 3, 2), ConvBnRelu(32, 64, 3, 2)));
    coarse = register_module(
        "coarse", nn::Sequential(ConvBnRelu(64, 96, 3, 2), ConvBnRelu(96, 128, 3, 2), ConvBnRelu(128, 128, 3, 1, 2)));
    fuse = register_module("fuse", ConvBnRelu(64 + 128, 96, 3, 1));
    if (stride == 4)
      refine = register_module("refine", nn::Sequential(ConvBnRelu(96 + 32, 48, 1, 1), ConvBnRelu(48, 48, 3, 1)));
  }
  static int outputChannels(int stride) { return stride == 4 ? 48 : 96; }
  // The features over stride-8 cells [x0, x1) x [y0, y1) (stride-4 cells
  // twice those at stride 4), exact away from a cut edge by the margin the
  // caller keeps: fuse's and refine's 3x3 convolutions and the 2x upsampling
  // see zeros and clamped values there instead of the neighbours.
  torch::Tensor forwardRegion(const torch::Tensor& input, int64_t x0, int64_t y0, int64_t x1, int64_t y1) {
    const torch::Tensor f4 = fine[1]->as<ConvBnRelu>()->forward(fine[0]->as<ConvBnRelu>()->forward(input));
    const torch::Tensor f8 = fine[2]->as<ConvBnRelu>()->forward(f4);
    const torch::Tensor coarseUp = resizedTo(coarse->forward(f8), f8);
    auto cut = [](const torch::Tensor& tensor, int64_t a0, int64_t b0, int64_t a1, int64_t b1) {
      return tensor.slice(3, a0, a1).slice(2, b0, b1);
    };
    const torch::Tensor joined = fuse->forward(torch::cat({cut(f8, x0, y0, x1, y1), cut(coarseUp, x0, y0, x1, y1)}, 1));
    if (stride_ != 4) return joined;
    const torch::Tensor f4Cut = cut(f4, 2 * x0, 2 * y0, 2 * x1, 2 * y1);
    return refine->forward(torch::cat({f4Cut, resizedTo(joined, f4Cut)}, 1));
  }
  torch::Tensor forward(const torch::Tensor& input) {
    const torch::Tensor f4 = fine[1]->as<ConvBnRelu>()->forward(fine[0]->as<ConvBnRelu>()->forward(input));
    const torch::Tensor f8 = fine[2]->as<ConvBnRelu>()->forward(f4);
    const torch::Tensor coarseOut = coarse->forward(f8);
    const torch::Tensor joined = fuse->forward(torch::cat({f8, resizedTo(coarseOut, f8)}, 1));
    if (stride_ != 4) return joined;
    return refine->forward(torch::cat({f4, resizedTo(joined, f4)}, 1));
  }
  static torch::Tensor resizedTo(const torch::Tensor& input, const torch::Tensor& like) {
    return torch::nn::functional::interpolate(input, torch::nn::functional::InterpolateFuncOptions()
                                                         .size(std::vector<int64_t>{like.size(2), like.size(3)})
                                                         .mode(torch::kBilinear)
                                                         .align_corners(false));
  }
  int stride_;
  nn::Sequential fine{nullptr}, coarse{nullptr}, refine{nullptr};
  ConvBnRelu fuse{nullptr};
};
TORCH_MODULE(LightBackbone);

}  // namespace

torch::Tensor spatialSoftmax(const torch::Tensor& logits) {
  const auto sizes = logits.sizes();
  return torch::softmax(logits.flatten(2), 2).view(sizes);
}

torch::Tensor expectedPositions(const torch::Tensor& probabilities, int stride) {
  const int64_t rows = probabilities.size(2), cols = probabilities.size(3);
  const auto options = probabilities.options();
  // Cell j covers input pixels [j*stride, (j+1)*stride): its centre is at j*stride + (stride-1)/2.
  const torch::Tensor xs = torch::arange(cols, options) * stride + 0.5 * (stride - 1);
  const torch::Tensor ys = torch::arange(rows, options) * stride + 0.5 * (stride - 1);
  const torch::Tensor xMean = (probabilities.sum(2) * xs).sum(2);  // [B, n]
  const torch::Tensor yMean = (probabilities.sum(3) * ys).sum(2);
  return torch::stack({xMean, yMean}, 2);
}

torch::Tensor heatmapPositions(const torch::Tensor& heatmaps, int stride) {
  return expectedPositions(spatialSoftmax(kSoftmaxTemperature * heatmaps), stride);
}

namespace {

// Input-pixel positions of the cells (py, px) of [B, n, h, w] maps, given as
// [B, n, P] indices: [B, n, P, 2], each refined along each axis by the
// parabola through the log of the cell and of its two neighbours (through a
// replicated border, so a peak on the edge has them too). Differentiable in
// the map's values.
torch::Tensor refinedCellPositions(const torch::Tensor& heatmaps, const torch::Tensor& py, const torch::Tensor& px,
                                   int stride) {
  const int64_t cols = heatmaps.size(3);
  const torch::Tensor padded =
      torch::nn::functional::pad(heatmaps, torch::nn::functional::PadFuncOptions({1, 1, 1, 1}).mode(torch::kReplicate));
  const torch::Tensor flat = padded.flatten(2).clamp_min(1e-6).log();
  auto at = [&](int dy, int dx) { return flat.gather(2, (py + 1 + dy) * (cols + 2) + px + 1 + dx); };
  const torch::Tensor centre = at(0, 0);
  auto offset = [&](const torch::Tensor& before, const torch::Tensor& after) {
    const torch::Tensor curvature = 2 * centre - before - after;
    return torch::where(curvature > 1e-6, (after - before) / (2 * curvature.clamp_min(1e-6)), torch::zeros_like(centre))
        .clamp(-0.5, 0.5);
  };
  const torch::Tensor xRefined = (px.to(heatmaps.dtype()) + offset(at(0, -1), at(0, 1))) * stride + 0.5 * (stride - 1);
  const torch::Tensor yRefined = (py.to(heatmaps.dtype()) + offset(at(-1, 0), at(1, 0))) * stride + 0.5 * (stride - 1);
  return torch::stack({xRefined, yRefined}, 3);
}

}  // namespace

torch::Tensor heatmapPeakPositions(const torch::Tensor& heatmaps, int stride) {
  const int64_t cols = heatmaps.size(3);
  const torch::Tensor peak = heatmaps.flatten(2).argmax(2, /*keepdim=*/true);  // [B, n, 1]
  const torch::Tensor py = torch::div(peak, cols, "floor"), px = peak - py * cols;
  return refinedCellPositions(heatmaps, py, px, stride).squeeze(2);
}

std::vector<HeatmapPeak> heatmapStrongestPeaks(const torch::Tensor& heatmaps, int stride) {
  const torch::Tensor maps = heatmaps.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  const int64_t mapCount = maps.size(0), rows = maps.size(1), cols = maps.size(2);
  const float* data = maps.data_ptr<float>();
  std::vector<HeatmapPeak> peaks(static_cast<std::size_t>(mapCount));
  for (int64_t k = 0; k < mapCount; ++k) {
    const float* map = data + k * rows * cols;
    int64_t best = 0;  // the first maximum in scan order, as argmax's
    for (int64_t i = 1; i < rows * cols; ++i)
      if (map[i] > map[best]) best = i;
    const int64_t py = best / cols, px = best % cols;
    // refinedCellPositions' parabola through the log of the peak and its
    // neighbours, in the same float arithmetic, with a replicated border.
    auto logAt = [&](int64_t row, int64_t col) {
      return std::log(
          std::max(map[std::clamp<int64_t>(row, 0, rows - 1) * cols + std::clamp<int64_t>(col, 0, cols - 1)], 1e-6f));
    };
    const float centre = logAt(py, px);
    auto offset = [&](float before, float after) {
      const float curvature = 2 * centre - before - after;
      return curvature > 1e-6f ? std::clamp((after - before) / (2 * std::max(curvature, 1e-6f)), -0.5f, 0.5f) : 0.0f;
    };
    const float peakX =
        (static_cast<float>(px) + offset(logAt(py, px - 1), logAt(py, px + 1))) * static_cast<float>(stride) +
        0.5f * static_cast<float>(stride - 1);
    const float peakY =
        (static_cast<float>(py) + offset(logAt(py - 1, px), logAt(py + 1, px))) * static_cast<float>(stride) +
        0.5f * static_cast<float>(stride - 1);
    peaks[static_cast<std::size_t>(k)] = {peakX, peakY, map[best]};
  }
  return peaks;
}

std::vector<std::vector<HeatmapPeak>> heatmapLocalPeaks(const torch::Tensor& heatmaps, int stride, double minimumValue,
                                                        int perKeypoint) {
  const torch::Tensor maps = heatmaps.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  const int64_t mapCount = maps.size(0), rows = maps.size(1), cols = maps.size(2);
  const auto values = maps.accessor<double, 3>();
  std::vector<std::vector<HeatmapPeak>> all(static_cast<std::size_t>(mapCount));
  for (int64_t k = 0; k < mapCount; ++k) {
    std::vector<int64_t> ys, xs;
    for (int64_t y = 0; y < rows; ++y)
      for (int64_t x = 0; x < cols; ++x) {
        const double value = values[k][y][x];
        if (value < minimumValue) continue;
        bool isMaximum = true;
        for (int64_t yy = std::max<int64_t>(0, y - 1); yy <= std::min(rows - 1, y + 1) && isMaximum; ++yy)
          for (int64_t xx = std::max<int64_t>(0, x - 1); xx <= std::min(cols - 1, x + 1) && isMaximum; ++xx) {
            // A plateau's first cell in scan order wins, as argmax's does.
            const bool before = yy < y || (yy == y && xx < x);
            isMaximum = (yy == y && xx == x) || values[k][yy][xx] < value || (values[k][yy][xx] == value && !before);
          }
        if (isMaximum) {
          ys.push_back(y);
          xs.push_back(x);
        }
      }
    std::vector<HeatmapPeak>& peaks = all[static_cast<std::size_t>(k)];
    if (ys.empty()) continue;
    const auto count = static_cast<int64_t>(ys.size());
    const torch::Tensor positions =
        refinedCellPositions(maps.slice(0, k, k + 1).unsqueeze(0), torch::tensor(ys).view({1, 1, count}),
                             torch::tensor(xs).view({1, 1, count}), stride)[0][0];  // [P, 2]
    const auto refined = positions.accessor<double, 2>();
    for (int64_t i = 0; i < count; ++i) peaks.push_back({refined[i][0], refined[i][1], values[k][ys[i]][xs[i]]});
    std::stable_sort(peaks.begin(), peaks.end(),
                     [](const HeatmapPeak& lhs, const HeatmapPeak& rhs) { return lhs.value > rhs.value; });
    if (static_cast<int>(peaks.size()) > perKeypoint) peaks.resize(static_cast<std::size_t>(std::max(0, perKeypoint)));
  }
  return all;
}

ObserverNetImpl::ObserverNetImpl(const ObserverSpec& spec) : spec_(spec) {
  int channels = 0;
  checkObserverArchitecture(spec.backbone, spec.stride);
  if (spec.backbone == "light") {
    backbone_ = nn::Sequential(LightBackbone(spec.stride));
    channels = LightBackboneImpl::outputChannels(spec.stride);
  } else {  // resnet18
    // ResNet-18 (He et al. 2016) to layer3 (stride 16), then 2x upsampling to stride 8.
    backbone_ = nn::Sequential(
        nn::Conv2d(nn::Conv2dOptions(3, 64, 7).stride(2).padding(3).bias(false)), nn::BatchNorm2d(64), nn::ReLU(true),
        nn::MaxPool2d(nn::MaxPool2dOptions(3).stride(2).padding(1)), BasicBlock(64, 64, 1), BasicBlock(64, 64, 1),
        BasicBlock(64, 128, 2), BasicBlock(128, 128, 1), BasicBlock(128, 256, 2), BasicBlock(256, 256, 1),
        BasicBlock(256, 512, 1), BasicBlock(512, 512, 1),
        nn::Upsample(
            nn::UpsampleOptions().scale_factor(std::vector<double>{2, 2}).mode(torch::kBilinear).align_corners(false)),
        convBnRelu(512, 128, 3, 1));
    channels = 128;
  }
  const int hidden = spec.stride == 4 ? 48 : 64;  // the stride-4 head has 4x the cells
  head_ = nn::Sequential(convBnRelu(channels, hidden, 3, 1), nn::Conv2d(nn::Conv2dOptions(hidden, spec.keypoints, 1)));
  register_module("backbone", backbone_);
  register_module("head", head_);
}

torch::Tensor autoExposed(const torch::Tensor& images) {
  // The brightness of each image's brightest surfaces (its 99.5th percentile
  // of luminance, no gradient: a camera's exposure setting, not a feature).
  const torch::Tensor luminance = images.detach().mean(1).flatten(1);
  const int64_t rank =
      std::max<int64_t>(1, static_cast<int64_t>(std::ceil(kAutoExposurePercentile * luminance.size(1))));
  const torch::Tensor bright = std::get<0>(luminance.kthvalue(rank, 1));
  const torch::Tensor gain = (kAutoExposureTarget / bright.clamp_min(1e-3)).clamp(1.0, kAutoExposureMaxGain);
  return (images * gain.view({-1, 1, 1, 1})).clamp(0.0, 1.0);
}

namespace {

// Per-channel standardisation (ImageNet statistics, so a user's pretrained
// weights see what they expect).
constexpr float kChannelMean[3] = {0.485f, 0.456f, 0.406f};
constexpr float kChannelStd[3] = {0.229f, 0.224f, 0.225f};

// autoExposed(images) standardised, as tensor operations (any device, gradients).
torch::Tensor standardized(const torch::Tensor& images) {
  const auto options = images.options();
  const torch::Tensor mean =
      torch::tensor({kChannelMean[0], kChannelMean[1], kChannelMean[2]}, options).view({1, 3, 1, 1});
  const torch::Tensor std = torch::tensor({kChannelStd[0], kChannelStd[1], kChannelStd[2]}, options).view({1, 3, 1, 1});
  return (autoExposed(images) - mean) / std;
}

// The same for inference on the CPU in one pass per image, written channels
// last: the tensor operations' five passes and their k-th value took a
// quarter of a tracked frame's network time.
torch::Tensor standardizedChannelsLast(const torch::Tensor& images) {
  const torch::Tensor in = images.contiguous();
  const int64_t batch = in.size(0), height = in.size(2), width = in.size(3), pixels = height * width;
  torch::Tensor out =
      torch::empty({batch, 3, height, width}, in.options().memory_format(torch::MemoryFormat::ChannelsLast));
  const int64_t rank = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(kAutoExposurePercentile * pixels)));
  std::vector<float> luminance(static_cast<std::size_t>(pixels));
  for (int64_t b = 0; b < batch; ++b) {
    const float* red = in.data_ptr<float>() + b * 3 * pixels;
    const float* green = red + pixels;
    const float* blue = green + pixels;
    for (int64_t i = 0; i < pixels; ++i) luminance[static_cast<std::size_t>(i)] = (red[i] + green[i] + blue[i]) / 3.0f;
    std::nth_element(luminance.begin(), luminance.begin() + (rank - 1), luminance.end());
    const float bright = std::max(luminance[static_cast<std::size_t>(rank - 1)], 1e-3f);
    const float gain =
        std::clamp(static_cast<float>(kAutoExposureTarget) / bright, 1.0f, static_cast<float>(kAutoExposureMaxGain));
    float* normalizedOut = out.data_ptr<float>() + b * 3 * pixels;  // height, width, channel
    const float* channels[3] = {red, green, blue};
    for (int64_t i = 0; i < pixels; ++i)
      for (int c = 0; c < 3; ++c)
        normalizedOut[3 * i + c] = (std::clamp(channels[c][i] * gain, 0.0f, 1.0f) - kChannelMean[c]) / kChannelStd[c];
  }
  return out;
}

}  // namespace

torch::Tensor ObserverNetImpl::forward(const torch::Tensor& images) {
  return head_->forward(backbone_->forward(networkInput(images)));
}

torch::Tensor ObserverNetImpl::networkInput(const torch::Tensor& images) const {
  const bool inferenceOnCpu = frozen_ && images.device().is_cpu() && images.scalar_type() == torch::kFloat32 &&
                              images.dim() == 4 && images.size(1) == 3 && !images.requires_grad();
  return inferenceOnCpu ? standardizedChannelsLast(images) : standardized(images);
}

void ObserverNetImpl::freezeForInference() {
  eval();
  torch::NoGradGuard noGrad;
  for (const std::shared_ptr<nn::Module>& m : modules(/*include_self=*/false)) {
    if (auto block = std::dynamic_pointer_cast<ConvBnReluImpl>(m))
      block->fold();
    else if (auto conv = std::dynamic_pointer_cast<nn::Conv2dImpl>(m))
      conv->weight.set_data(conv->weight.contiguous(torch::MemoryFormat::ChannelsLast));
  }
  frozen_ = true;
}

torch::Tensor ObserverNetImpl::forwardWindow(const torch::Tensor& images, HeatmapWindow window) {
  const int64_t cellsX = images.size(3) / spec_.stride, cellsY = images.size(2) / spec_.stride;
  window.x0 = std::clamp<int64_t>(window.x0, 0, cellsX), window.x1 = std::clamp<int64_t>(window.x1, window.x0, cellsX);
  window.y0 = std::clamp<int64_t>(window.y0, 0, cellsY), window.y1 = std::clamp<int64_t>(window.y1, window.y0, cellsY);
  const std::shared_ptr<LightBackboneImpl> light =
      spec_.backbone == "light" ? std::dynamic_pointer_cast<LightBackboneImpl>(backbone_->ptr(0)) : nullptr;
  if (!light || window.x0 >= window.x1 || window.y0 >= window.y1) {
    torch::Tensor heatmaps = forward(images);
    torch::Tensor masked = torch::zeros_like(heatmaps);
    masked.slice(3, window.x0, window.x1).slice(2, window.y0, window.y1) =
        heatmaps.slice(3, window.x0, window.x1).slice(2, window.y0, window.y1);
    return masked;
  }
  // The window in stride-8 cells, widened by the margin and clamped to the
  // features' extent (an image edge is an edge in forward() too).
  const int64_t perCell = spec_.stride == 4 ? 2 : 1;  // heatmap cells per stride-8 cell
  const int64_t featureX = (images.size(3) + 7) / 8, featureY = (images.size(2) + 7) / 8;
  const int64_t x0 = std::max<int64_t>(0, window.x0 / perCell - kWindowMarginCells);
  const int64_t y0 = std::max<int64_t>(0, window.y0 / perCell - kWindowMarginCells);
  const int64_t x1 = std::min(featureX, (window.x1 + perCell - 1) / perCell + kWindowMarginCells);
  const int64_t y1 = std::min(featureY, (window.y1 + perCell - 1) / perCell + kWindowMarginCells);
  const torch::Tensor region = head_->forward(light->forwardRegion(networkInput(images), x0, y0, x1, y1));
  torch::Tensor heatmaps = torch::zeros({images.size(0), spec_.keypoints, cellsY, cellsX}, images.options());
  const int64_t ox = perCell * x0, oy = perCell * y0;  // the region's first heatmap cell
  heatmaps.slice(3, window.x0, window.x1).slice(2, window.y0, window.y1) =
      region.slice(3, window.x0 - ox, window.x1 - ox).slice(2, window.y0 - oy, window.y1 - oy);
  return heatmaps;
}

void ObserverNetImpl::exportTo(ModelFile& file) { exportModuleTensors(*this, file); }

void ObserverNetImpl::importFrom(const ModelFile& file) { importModuleTensors(*this, file, "observer"); }

ObserverSpec observerSpecFromMetadata(const nlohmann::json& metadata, const std::string& file) {
  if (metadata.value("format", "") != "hyperservo-observer") {
    throw InputError(file + ": not an observer model (format \"" + metadata.value("format", "") + "\")");
  }
  ObserverSpec spec;
  spec.backbone = metadata.value("backbone", "light");
  spec.keypoints = metadata.value("keypoints", 0);
  spec.inputWidth = metadata.value("input_width", 320);
  spec.inputHeight = metadata.value("input_height", 240);
  spec.stride = metadata.value("stride", 8);
  if (spec.keypoints < 1) throw InputError(file + ": metadata.keypoints: expected a positive count");
  return spec;
}

}  // namespace hyperservo
