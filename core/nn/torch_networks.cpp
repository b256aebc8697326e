#include "nn/torch_networks.h"

#include "util/errors.h"

namespace hyperservo {

namespace {
torch::Tensor squash(const torch::Tensor& raw) { return 0.15 * torch::tanh(raw); }

// The stacked interaction matrices [B, 2 slots, 6] of normalized points
// xs, ys [B, slots] at inverse depths [B, slots]; `on` zeroes empty slots' rows.
torch::Tensor interactionMatrices(const torch::Tensor& xs, const torch::Tensor& ys, const torch::Tensor& inverse,
                                  const torch::Tensor& on) {
  const torch::Tensor zero = torch::zeros_like(xs);
  const torch::Tensor rowU =
      torch::stack({-inverse, zero, xs * inverse, xs * ys * on, -(1.0 + xs * xs) * on, ys * on}, 2);
  const torch::Tensor rowV =
      torch::stack({zero, -inverse, ys * inverse, (1.0 + ys * ys) * on, -xs * ys * on, -xs * on}, 2);
  return torch::stack({rowU, rowV}, 2).reshape({xs.size(0), 2 * xs.size(1), 6});
}

// ObjectHpn's IBVS step as a matrix per sample, [B, 6, 2 slots], for
// conditions [B, 6 slots] and padded current keypoints [B, 2 slots]: the
// batched objectDesiredIbvsStep or objectMeanIbvsStep. Held outside the
// gradient: it is the geometry of the views, not a weight, and stage 3's
// gradient still reaches the keypoints through the error it multiplies.
torch::Tensor objectIbvsSteps(const torch::Tensor& condition, const torch::Tensor& keypoints, int64_t slots,
                              IbvsInteraction interaction) {
  torch::NoGradGuard noGrad;
  const torch::Tensor values = condition.detach().to(torch::kDouble);
  const int64_t batch = values.size(0);
  const torch::Tensor xy = values.narrow(1, 0, 2 * slots).view({batch, slots, 2});
  const torch::Tensor filled = values.narrow(1, 5 * slots, slots) > 0;
  const torch::Tensor on = filled.to(torch::kDouble);
  const torch::Tensor depth =
      values.narrow(1, 2 * slots, 3 * slots).reshape({batch, slots, 3}).select(2, 2) / kObjectPointScale;
  const torch::Tensor safeDepth = torch::where(filled, depth, torch::ones_like(depth));
  const torch::Tensor desired = interactionMatrices(xy.select(2, 0), xy.select(2, 1), on / safeDepth, on);
  if (interaction == IbvsInteraction::Desired) return torch::linalg_pinv(desired).to(torch::kFloat32);
  // objectDepthRatio, batched.
  const torch::Tensor current = keypoints.detach().to(torch::kDouble).view({batch, slots, 2});
  const torch::Tensor count = on.sum(1, true).clamp_min(1.0);
  auto spread = [&](const torch::Tensor& points) {
    const torch::Tensor mean = (points * on.unsqueeze(2)).sum(1, true) / count.unsqueeze(2);
    return ((points - mean).pow(2).sum(2) * on).sum(1, true);
  };
  const torch::Tensor currentSpread = spread(current);
  const torch::Tensor ratio = torch::where(currentSpread > 0, (spread(xy) / currentSpread.clamp_min(1e-300)).sqrt(),
                                           torch::full_like(currentSpread, 4.0))
                                  .clamp(0.25, 4.0);
  const torch::Tensor mean =
      0.5 * (desired + interactionMatrices(current.select(2, 0), current.select(2, 1), on / (ratio * safeDepth), on));
  const torch::Tensor transposed = mean.transpose(1, 2);
  torch::Tensor normal = torch::bmm(transposed, mean);
  const torch::Tensor trace = normal.diagonal(0, 1, 2).sum(1).view({batch, 1, 1});
  normal = normal + 1e-9 * (1.0 + trace) * torch::eye(6, normal.options()).unsqueeze(0);
  return torch::linalg_solve(normal, transposed).to(torch::kFloat32);
}
}  // namespace

ControllerNetImpl::ControllerNetImpl(const ArchitectureSpec& spec) : spec_(spec) {
  const auto layout = parameterLayout(spec);
  for (std::size_t i = 0; i < layout.size(); i += 2) {
    const auto& [weightName, shape] = layout[i];
    const std::string name = weightName.substr(0, weightName.size() - std::string(".weight").size());
    std::string registered = name;
    std::replace(registered.begin(), registered.end(), '.', '_');
    layers_.emplace(name, register_module(registered, torch::nn::Linear(shape[1], shape[0])));
  }
  if (spec.hasHyperNet()) {
    // Small generated weights at the start keep the low-level NC out of tanh
    // saturation (the usual hyper-network initialization).
    torch::NoGradGuard noGrad;
    layers_.at("hyper.2")->weight.mul_(0.1);
    layers_.at("hyper.2")->bias.zero_();
    if (spec.architecture == Architecture::ObjectHpn) {
      // The generated first layer starts as a usual fresh layer, whatever the condition.
      const torch::nn::Linear first(spec.firstLayerInputs(), spec.hidden);
      layers_.at("hyper.2")
          ->bias.narrow(0, spec.generatedLastSize(), spec.hidden * spec.firstLayerInputs())
          .copy_(first->weight.flatten());
      layers_.at("hyper.2")
          ->bias.narrow(0, spec.generatedLastSize() + spec.hidden * spec.firstLayerInputs(), spec.hidden)
          .copy_(first->bias);
      // The gain on the IBVS step starts as λ = 0.4 before the 0.15 tanh.
      layers_.at("hyper.2")
          ->bias.narrow(0, spec.generatedLastSize() + spec.generatedFirstSize(), ArchitectureSpec::kGeneratedGainSize)
          .copy_(torch::eye(6).flatten() * (0.4 / 0.15));
    }
  }
}

torch::Tensor ControllerNetImpl::encode(const torch::Tensor& sStar) {
  return layers_.at("encoder.1")(torch::relu(layers_.at("encoder.0")(sStar)));
}

torch::Tensor ControllerNetImpl::reconstruct(const torch::Tensor& sStar) {
  return layers_.at("decoder.1")(torch::relu(layers_.at("decoder.0")(encode(sStar))));
}

torch::Tensor ControllerNetImpl::forward(const torch::Tensor& sStar, const torch::Tensor& keypoints) {
  auto linear = [&](const char* name) -> torch::nn::Linear& { return layers_.at(name); };
  // ObjectHpn's s* is its condition, which opens with the padded s*.
  const torch::Tensor error = sStar.narrow(1, 0, spec_.inputSize()) - keypoints;
  switch (spec_.architecture) {
    case Architecture::Fcn:
      return squash(linear("nc.2")(torch::relu(linear("nc.1")(torch::relu(linear("nc.0")(error))))));
    case Architecture::Hpn:
    case Architecture::ObjectHpn: {
      const torch::Tensor generated =
          linear("hyper.2")(torch::relu(linear("hyper.1")(torch::relu(linear("hyper.0")(sStar)))));
      const int64_t hiddenWidth = spec_.hidden;
      const torch::Tensor weights = generated.narrow(1, 0, 6 * hiddenWidth).view({-1, 6, hiddenWidth});
      if (spec_.architecture == Architecture::Hpn) {
        const torch::Tensor hidden = torch::relu(linear("nc.1")(torch::relu(linear("nc.0")(error))));
        return squash(torch::bmm(weights, hidden.unsqueeze(2)).squeeze(2) + generated.narrow(1, 6 * hiddenWidth, 6));
      }
      // ObjectHpn's generated first layer: [H x in] weights row-major, then H biases, after the last layer.
      // With the mean interaction it reads the IBVS step after the error.
      const torch::Tensor step =
          torch::bmm(objectIbvsSteps(sStar, keypoints, spec_.keypoints, spec_.ibvsInteraction), error.unsqueeze(2))
              .squeeze(2);
      const torch::Tensor read = spec_.ibvsInteraction == IbvsInteraction::Mean ? torch::cat({error, step}, 1) : error;
      const int64_t in = spec_.firstLayerInputs(), offset = spec_.generatedLastSize();
      const torch::Tensor firstWeights = generated.narrow(1, offset, hiddenWidth * in).view({-1, hiddenWidth, in});
      const torch::Tensor firstBias = generated.narrow(1, offset + hiddenWidth * in, hiddenWidth);
      const torch::Tensor first = torch::bmm(firstWeights, read.unsqueeze(2)).squeeze(2) + firstBias;
      const torch::Tensor hidden = torch::relu(linear("nc.1")(torch::relu(first)));
      // Zero error, zero motion, for every object and desired view: the output
      // less the network's at e = 0 (where the first layer gives its biases).
      const torch::Tensor atRest = torch::relu(linear("nc.1")(torch::relu(firstBias)));
      const torch::Tensor gain =
          generated.narrow(1, offset + spec_.generatedFirstSize(), ArchitectureSpec::kGeneratedGainSize)
              .view({-1, 6, 6});
      return squash(torch::bmm(weights, (hidden - atRest).unsqueeze(2)).squeeze(2) +
                    torch::bmm(gain, step.unsqueeze(2)).squeeze(2));
    }
    case Architecture::Ae: {
      // The auto-encoder is frozen in stage 1: no gradient flows into it.
      const torch::Tensor latent = encode(sStar).detach();
      const torch::Tensor hidden =
          torch::relu(linear("nc.1")(torch::relu(linear("nc.0")(torch::cat({latent, error}, 1)))));
      return squash(linear("nc.2")(hidden));
    }
    case Architecture::DenseNet: {
      std::vector<torch::Tensor> features{sStar, keypoints};
      for (int i = 0; i < spec_.denseLayers; ++i) {
        features.push_back(torch::relu(layers_.at("dense." + std::to_string(i))(torch::cat(features, 1))));
      }
      return squash(linear("out")(torch::cat(features, 1)));
    }
  }
  throw std::logic_error("unknown architecture");
}

std::vector<torch::Tensor> ControllerNetImpl::controllerParameters() {
  std::vector<torch::Tensor> out;
  for (auto& [name, layer] : layers_) {
    if (name.rfind("encoder.", 0) == 0 || name.rfind("decoder.", 0) == 0) continue;
    for (auto& p : layer->parameters()) out.push_back(p);
  }
  return out;
}

std::vector<torch::Tensor> ControllerNetImpl::autoEncoderParameters() {
  std::vector<torch::Tensor> out;
  for (auto& [name, layer] : layers_) {
    if (name.rfind("encoder.", 0) != 0 && name.rfind("decoder.", 0) != 0) continue;
    for (auto& p : layer->parameters()) out.push_back(p);
  }
  return out;
}

void ControllerNetImpl::exportTo(ModelFile& file) const {
  file.tensors.clear();
  for (const auto& [name, shape] : parameterLayout(spec_)) {
    const bool isWeight = name.size() > 7 && name.compare(name.size() - 7, 7, ".weight") == 0;
    const std::string layerName = name.substr(0, name.rfind('.'));
    const torch::nn::Linear& layer = layers_.at(layerName);
    const torch::Tensor tensor = (isWeight ? layer->weight : layer->bias).detach().to(torch::kCPU).contiguous();
    NamedTensor out;
    out.name = name;
    out.shape = shape;
    out.values.assign(tensor.data_ptr<float>(), tensor.data_ptr<float>() + tensor.numel());
    file.tensors.push_back(std::move(out));
  }
}

void ControllerNetImpl::importFrom(const ModelFile& file) {
  torch::NoGradGuard noGrad;
  for (const auto& [name, shape] : parameterLayout(spec_)) {
    const NamedTensor& tensor = file.tensor(name);
    if (tensor.shape != shape) throw InputError(file.sourceFile + ": tensor " + name + " has the wrong shape");
    const bool isWeight = name.size() > 7 && name.compare(name.size() - 7, 7, ".weight") == 0;
    torch::nn::Linear& layer = layers_.at(name.substr(0, name.rfind('.')));
    torch::Tensor& target = isWeight ? layer->weight : layer->bias;
    target.copy_(torch::from_blob(const_cast<float*>(tensor.values.data()), shape, torch::kFloat32));
  }
}

torch::Tensor controllerImitationLoss(const torch::Tensor& prediction, const torch::Tensor& target,
                                      const std::string& loss, double relativeFloor) {
  if (loss == "relative") {
    return ((prediction - target).pow(2) / (target.pow(2).sum(1, true) + relativeFloor * relativeFloor)).mean();
  }
  return torch::mse_loss(prediction, target);
}

void checkImitationLossName(const std::string& loss, const std::string& field) {
  if (loss != "mse" && loss != "relative") {
    throw InputError::ofField(field, ": expected mse or relative, got \"" + loss + "\"");
  }
}

}  // namespace hyperservo
