#include "nn/neural_controller.h"

#include "geometry/pnp.h"

#include "util/errors.h"
#include "util/json_io.h"
#include "util/resources.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace hyperservo {

namespace {

constexpr float kOutputScale = 0.15f;
constexpr int kMaxLayerWidth = 4096;

Eigen::VectorXf relu(const Eigen::VectorXf& values) { return values.cwiseMax(0.0f); }

Eigen::VectorXf apply(const NeuralNetwork::Layer& layer, const Eigen::VectorXf& input) {
  return layer.weight * input + layer.bias;
}

Eigen::Matrix<float, 6, 1> squash(const Eigen::Matrix<float, 6, 1>& raw) {
  return (kOutputScale * raw.array().tanh()).matrix();
}

}  // namespace

ArchitectureSpec NeuralNetwork::specFromMetadata(const nlohmann::json& metadata, const std::string& file) {
  if (!metadata.is_object() || metadata.value("format", "") != "hyperservo-controller") {
    throw InputError(file + ": not a controller model (metadata.format is not \"hyperservo-controller\")");
  }
  const JsonField root(metadata, file, "metadata");
  ArchitectureSpec spec;
  try {
    spec.architecture = parseArchitecture(root.string("architecture"));
  } catch (const InputError& e) {
    root.member("architecture").fail(e.what());
  }
  spec.keypoints = root.positiveInteger("keypoints");
  spec.hidden = root.positiveInteger("hidden");
  if (root.has("dense_growth")) spec.denseGrowth = root.positiveInteger("dense_growth");
  if (root.has("dense_layers")) spec.denseLayers = root.positiveInteger("dense_layers");
  if (root.has("latent")) spec.latent = root.positiveInteger("latent");
  if (root.has("ae_hidden")) spec.aeHidden = root.positiveInteger("ae_hidden");
  // Models from before the mean interaction have no field and used the desired one.
  spec.ibvsInteraction = IbvsInteraction::Desired;
  if (root.has("ibvs_interaction")) {
    try {
      spec.ibvsInteraction = parseIbvsInteraction(root.string("ibvs_interaction"));
    } catch (const InputError& e) {
      root.member("ibvs_interaction").fail(e.what());
    }
  }
  // The servo loop's scratch buffers hold at most kMaxLayerWidth activations.
  const int widest = std::max(
      {spec.hidden, spec.inputSize() + spec.latent, 2 * spec.inputSize() + spec.denseLayers * spec.denseGrowth});
  if (widest > kMaxLayerWidth) {
    root.fail("layers wider than " + std::to_string(kMaxLayerWidth) + " units are not supported");
  }
  return spec;
}

NeuralNetwork NeuralNetwork::fromModel(const ModelFile& file, const ObjectModel* object) {
  NeuralNetwork net;
  net.spec_ = specFromMetadata(file.metadata, file.sourceFile);
  // A controller trained on an unsupervised observer's keypoints reads those, not the object's.
  if (object && !file.metadata.contains("keypoint_observer")) {
    const bool slotted = net.spec_.architecture == Architecture::ObjectHpn;
    const auto modelKeypoints = static_cast<std::size_t>(net.spec_.keypoints);
    if (slotted ? object->size() > modelKeypoints : object->size() != modelKeypoints) {
      throw InputError(file.sourceFile + (slotted ? ": model takes up to " : ": model has ") +
                       std::to_string(net.spec_.keypoints) + " keypoints but object \"" + object->name + "\" has " +
                       std::to_string(object->size()));
    }
    const auto names = file.metadata.find("keypoint_names");
    if (names != file.metadata.end() && names->is_array()) {
      for (std::size_t i = 0; i < object->size() && i < names->size(); ++i) {
        if ((*names)[i] != object->keypoints[i].name) {
          throw InputError(file.sourceFile + ": model keypoint " + std::to_string(i) + " is \"" + (*names)[i].dump() +
                           "\" but object \"" + object->name + "\" has \"" + object->keypoints[i].name + "\" there");
        }
      }
    }
  }
  const auto layout = parameterLayout(net.spec_);
  for (std::size_t i = 0; i < layout.size(); i += 2) {
    const auto& [weightName, weightShape] = layout[i];
    const auto& [biasName, biasShape] = layout[i + 1];
    const NamedTensor& weightTensor = file.tensor(weightName);
    const NamedTensor& biasTensor = file.tensor(biasName);
    if (weightTensor.shape != weightShape || biasTensor.shape != biasShape) {
      throw InputError(file.sourceFile + ": tensor " + weightName + " or " + biasName + " has the wrong shape for a " +
                       architectureName(net.spec_.architecture) + " with " + std::to_string(net.spec_.keypoints) +
                       " keypoints");
    }
    Layer loaded;
    loaded.weight = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        weightTensor.values.data(), weightShape[0], weightShape[1]);
    loaded.bias = Eigen::Map<const Eigen::VectorXf>(biasTensor.values.data(), biasShape[0]);
    if (!loaded.weight.allFinite() || !loaded.bias.allFinite()) {
      throw InputError(file.sourceFile + ": tensor " + weightName + " holds non-finite values");
    }
    const std::string layerName = weightName.substr(0, weightName.size() - std::string(".weight").size());
    net.layers_.emplace_back(layerName, std::move(loaded));
  }
  net.resolveLoopLayers();
  return net;
}

int NeuralNetwork::layerIndex(const std::string& name) const {
  for (std::size_t i = 0; i < layers_.size(); ++i)
    if (layers_[i].first == name) return static_cast<int>(i);
  throw std::logic_error("no layer " + name);
}

NeuralNetwork::Prepared NeuralNetwork::prepare(const Eigen::VectorXf& sStar) const {
  Prepared prepared;
  // ObjectHpn: `sStar` is the condition, which opens with the padded s*.
  prepared.sStar = sStar.head(spec_.inputSize());
  if (spec_.hasHyperNet()) {
    const Eigen::VectorXf hyperHidden = relu(apply(layer("hyper.1"), relu(apply(layer("hyper.0"), sStar))));
    const Eigen::VectorXf generated = apply(layer("hyper.2"), hyperHidden);
    const int hidden = spec_.hidden;
    // Generated vector = 6 x H weights (row-major) then 6 biases.
    prepared.generated.weight =
        Eigen::Map<const Eigen::Matrix<float, 6, Eigen::Dynamic, Eigen::RowMajor>>(generated.data(), 6, hidden);
    prepared.generated.bias = generated.segment(6 * hidden, 6);
    if (spec_.architecture == Architecture::ObjectHpn) {
      const int in = spec_.firstLayerInputs(), offset = spec_.generatedLastSize();
      prepared.generatedFirst.weight =
          Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
              generated.data() + offset, hidden, in);
      prepared.generatedFirst.bias = generated.segment(offset + hidden * in, hidden);
      const Eigen::VectorXf restHidden = relu(apply(layer("nc.1"), relu(prepared.generatedFirst.bias)));
      prepared.atRest = apply(prepared.generated, restHidden);
      const Eigen::Map<const Eigen::Matrix<float, 6, 6, Eigen::RowMajor>> gain(generated.data() + offset +
                                                                               spec_.generatedFirstSize());
      if (spec_.ibvsInteraction == IbvsInteraction::Desired) {
        prepared.ibvs = gain * objectDesiredIbvsStep(spec_, sStar);
      } else {
        prepared.gain = gain;
        prepared.desiredInteraction = objectDesiredInteraction(spec_, sStar);
        prepared.condition = sStar;
      }
    }
  } else if (spec_.architecture == Architecture::Ae) {
    prepared.latent = apply(layer("encoder.1"), relu(apply(layer("encoder.0"), sStar)));
  }
  return prepared;
}

Eigen::VectorXf NeuralNetwork::reconstruct(const Eigen::VectorXf& sStar) const {
  const Eigen::VectorXf latent = apply(layer("encoder.1"), relu(apply(layer("encoder.0"), sStar)));
  return apply(layer("decoder.1"), relu(apply(layer("decoder.0"), latent)));
}

namespace {

// y = W x + b for a column-major W [out x in], skipping the zero inputs that a
// ReLU leaves (about half of them) and adding four columns per pass over y, so
// y stays in registers longer. The AVX2 clone runs where the CPU has it.
__attribute__((target_clones("avx2", "default"))) void denseLayer(const float* weights, const float* bias,
                                                                  const float* input, float* output, int out, int in) {
  int active[kMaxLayerWidth];
  int count = 0;
  for (int j = 0; j < in; ++j)
    if (input[j] != 0.0f) active[count++] = j;
  for (int i = 0; i < out; ++i) output[i] = bias[i];
  int column = 0;
  for (; column + 4 <= count; column += 4) {
    const float* c0 = weights + static_cast<std::ptrdiff_t>(active[column]) * out;
    const float* c1 = weights + static_cast<std::ptrdiff_t>(active[column + 1]) * out;
    const float* c2 = weights + static_cast<std::ptrdiff_t>(active[column + 2]) * out;
    const float* c3 = weights + static_cast<std::ptrdiff_t>(active[column + 3]) * out;
    const float x0 = input[active[column]], x1 = input[active[column + 1]], x2 = input[active[column + 2]],
                x3 = input[active[column + 3]];
    for (int i = 0; i < out; ++i) output[i] += (c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3);
  }
  for (; column < count; ++column) {
    const float* weightColumn = weights + static_cast<std::ptrdiff_t>(active[column]) * out;
    const float xk = input[active[column]];
    for (int i = 0; i < out; ++i) output[i] += weightColumn[i] * xk;
  }
}

void reluInPlace(float* values, int count) {
  for (int i = 0; i < count; ++i) values[i] = values[i] > 0.0f ? values[i] : 0.0f;
}

}  // namespace

void NeuralNetwork::resolveLoopLayers() {
  loop_.clear();
  switch (spec_.architecture) {
    case Architecture::Fcn:
    case Architecture::Ae:
      loop_ = {layerIndex("nc.0"), layerIndex("nc.1"), layerIndex("nc.2")};
      break;
    case Architecture::Hpn:
      loop_ = {layerIndex("nc.0"), layerIndex("nc.1")};
      break;
    case Architecture::ObjectHpn:  // its first layer is generated
      loop_ = {layerIndex("nc.1")};
      break;
    case Architecture::DenseNet:
      for (int i = 0; i < spec_.denseLayers; ++i) loop_.push_back(layerIndex("dense." + std::to_string(i)));
      loop_.push_back(layerIndex("out"));
      break;
  }
}

Eigen::Matrix<float, 6, 1> NeuralNetwork::forward(const Prepared& prepared, const Eigen::VectorXf& keypoints) const {
  auto run = [](const Layer& layer, const float* input, float* output) {
    denseLayer(layer.weight.data(), layer.bias.data(), input, output, static_cast<int>(layer.weight.rows()),
               static_cast<int>(layer.weight.cols()));
  };
  auto loopLayer = [&](int position) -> const Layer& { return layers_[loop_[position]].second; };
  const int hidden = spec_.hidden;
  const int featureCount = spec_.inputSize();
  Eigen::Matrix<float, 6, 1> raw;
  // Scratch on the stack keeps the loop free of heap allocations.
  float features[kMaxLayerWidth], scratch[kMaxLayerWidth];
  switch (spec_.architecture) {
    case Architecture::Fcn:
    case Architecture::Hpn:
    case Architecture::ObjectHpn:
    case Architecture::Ae: {
      int in = 0;
      if (spec_.architecture == Architecture::Ae) {
        for (Eigen::Index i = 0; i < prepared.latent.size(); ++i) features[in++] = prepared.latent(i);
      }
      for (int i = 0; i < featureCount; ++i) features[in++] = prepared.sStar(i) - keypoints(i);
      const bool generatedFirst = spec_.architecture == Architecture::ObjectHpn;
      Eigen::Matrix<float, 6, 1> ibvs = Eigen::Matrix<float, 6, 1>::Zero();
      if (generatedFirst && spec_.ibvsInteraction == IbvsInteraction::Desired) {
        ibvs = prepared.ibvs * Eigen::Map<const Eigen::VectorXf>(features, featureCount);
      } else if (generatedFirst) {
        // The step is both added, through the generated gain, and read by the first layer.
        const Eigen::Matrix<float, 6, 1> step =
            objectMeanIbvsStep(spec_, prepared.condition, prepared.desiredInteraction, keypoints);
        ibvs = prepared.gain * step;
        for (int k = 0; k < 6; ++k) features[in++] = step(k);
      }
      run(generatedFirst ? prepared.generatedFirst : loopLayer(0), features, scratch);
      reluInPlace(scratch, hidden);
      run(loopLayer(generatedFirst ? 0 : 1), scratch, features);
      reluInPlace(features, hidden);
      run(spec_.hasHyperNet() ? prepared.generated : loopLayer(2), features, raw.data());
      if (generatedFirst) raw += ibvs - prepared.atRest;
      break;
    }
    case Architecture::DenseNet: {
      // Each dense layer sees the input and every earlier layer's output.
      const int in = 2 * featureCount;
      for (int i = 0; i < featureCount; ++i) {
        features[i] = prepared.sStar(i);
        features[featureCount + i] = keypoints(i);
      }
      int used = in;
      for (int i = 0; i < spec_.denseLayers; ++i) {
        run(loopLayer(i), features, features + used);
        reluInPlace(features + used, spec_.denseGrowth);
        used += spec_.denseGrowth;
      }
      run(loopLayer(spec_.denseLayers), features, raw.data());
      break;
    }
  }
  return squash(raw);
}

Eigen::VectorXf normalizeKeypoints(const CameraModel& camera, const Eigen::VectorXd& pixels) {
  Eigen::VectorXf normalized(pixels.size());
  for (Eigen::Index i = 0; i + 1 < pixels.size(); i += 2) {
    normalized(i) = static_cast<float>((pixels(i) - camera.cx) / camera.fx);
    normalized(i + 1) = static_cast<float>((pixels(i + 1) - camera.cy) / camera.fy);
  }
  return normalized;
}

std::optional<Eigen::VectorXf> objectConditionForView(const ArchitectureSpec& spec, const CameraModel& camera,
                                                      const std::vector<Eigen::Vector3d>& objectPoints,
                                                      const Eigen::VectorXd& desiredPixels) {
  const std::vector<Pose> candidates = estimatePoses(camera, objectPoints, desiredPixels);
  if (candidates.empty()) return std::nullopt;
  // Three keypoints allow up to four poses: the one that puts the keypoints'
  // centroid nearest the optical axis, as a desired view frames its object.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& point : objectPoints) centroid += point / static_cast<double>(objectPoints.size());
  auto offAxis = [&](const Pose& cMo) {
    const Eigen::Vector3d seen = cMo * centroid;
    return seen.head<2>().norm() / std::max(seen.z(), 1e-9);
  };
  const Pose* best = &candidates.front();
  for (const Pose& cMo : candidates)
    if (offAxis(cMo) < offAxis(*best)) best = &cMo;
  std::vector<Eigen::Vector3d> seen;
  for (const Eigen::Vector3d& point : objectPoints) seen.push_back(*best * point);
  return objectCondition(spec, normalizeKeypoints(camera, desiredPixels), seen);
}

NeuralController::NeuralController(NeuralNetwork network, const CameraModel& camera,
                                   std::vector<Eigen::Vector3d> objectPoints)
    : network_(std::move(network)), camera_(camera), objectPoints_(std::move(objectPoints)) {
  if (network_.spec().architecture == Architecture::ObjectHpn && objectPoints_.empty())
    throw std::invalid_argument("an ohpn controller needs the object's keypoints");
}

namespace {

// The keypoints an observer gave, against those the network reads (ohpn: up
// to its slots): a mismatch is a wrong observer for this model, named here
// rather than read out of bounds.
void checkKeypointCount(const ArchitectureSpec& spec, const Eigen::VectorXd& pixels) {
  const auto given = pixels.size() / 2;
  const bool fits = spec.architecture == Architecture::ObjectHpn ? given <= spec.keypoints : given == spec.keypoints;
  if (!fits) {
    throw InputError("the " + architectureName(spec.architecture) + " controller reads " +
                     std::to_string(spec.keypoints) + " keypoints, the observer gave " + std::to_string(given));
  }
}

}  // namespace

void NeuralController::setDesired(const DesiredObservation& desired) {
  checkKeypointCount(network_.spec(), desired.sStar);
  if (network_.spec().architecture != Architecture::ObjectHpn) {
    prepared_ = network_.prepare(normalizeKeypoints(camera_, desired.sStar));
    return;
  }
  const std::optional<Eigen::VectorXf> condition =
      objectConditionForView(network_.spec(), camera_, objectPoints_, desired.sStar);
  prepared_ok_ = condition.has_value();
  if (prepared_ok_) prepared_ = network_.prepare(*condition);
}

Twist NeuralController::velocity(const ServoState& state) {
  if (!prepared_ok_) return Twist::Zero();
  if (state.s.size() != prepared_.sStar.size()) checkKeypointCount(network_.spec(), state.s);
  const Eigen::VectorXf keypoints = normalizeKeypoints(camera_, state.s);
  if (network_.spec().architecture != Architecture::ObjectHpn)
    return network_.forward(prepared_, keypoints).cast<double>();
  return network_.forward(prepared_, paddedKeypoints(network_.spec(), keypoints)).cast<double>();
}

}  // namespace hyperservo

namespace hyperservo {

std::string anyObjectModelFor(const ObjectModel& object) {
  if (object.size() > static_cast<std::size_t>(kObjectKeypointSlots)) return "";
  const std::string model = resourcePath("models/any_object_ohpn.hsm");
  return std::filesystem::exists(model) ? model : "";
}

std::vector<std::string> neuralControllerNames() {
  return {architectureName(Architecture::Hpn), architectureName(Architecture::Fcn),
          architectureName(Architecture::DenseNet), architectureName(Architecture::Ae),
          architectureName(Architecture::ObjectHpn)};
}

bool isNeuralControllerName(const std::string& name) {
  const std::vector<std::string> names = neuralControllerNames();
  return std::find(names.begin(), names.end(), name) != names.end();
}

std::unique_ptr<Controller> makeAnyController(const std::string& name, const ControllerContext& context,
                                              const std::string& modelPath) {
  if (!isNeuralControllerName(name)) {
    if (!modelPath.empty()) throw InputError::ofField("model", ": controller \"" + name + "\" takes no model");
    return makeController(name, context);
  }
  if (modelPath.empty()) throw InputError::ofField("model", ": controller \"" + name + "\" needs a model file");
  const ModelFile file = ModelFile::load(modelPath);
  NeuralNetwork network = NeuralNetwork::fromModel(file, &context.object);
  if (architectureName(network.spec().architecture) != name) {
    throw InputError(modelPath + ": model is a " + architectureName(network.spec().architecture) + " controller, not " +
                     name);
  }
  return std::make_unique<NeuralController>(std::move(network), context.camera, context.object.points());
}

}  // namespace hyperservo
