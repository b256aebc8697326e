#include "nn/neural_controller.h"

#include "util/errors.h"
#include "util/json_io.h"

#include <algorithm>
#include <cmath>

namespace hyperservo {

namespace {

constexpr float kOutputScale = 0.15f;
constexpr int kMaxLayerWidth = 4096;

Eigen::VectorXf relu(const Eigen::VectorXf& x) { return x.cwiseMax(0.0f); }

Eigen::VectorXf apply(const NeuralNetwork::Layer& l, const Eigen::VectorXf& x) { return l.weight * x + l.bias; }

Eigen::Matrix<float, 6, 1> squash(const Eigen::Matrix<float, 6, 1>& z) {
  return (kOutputScale * z.array().tanh()).matrix();
}

}  // namespace

ArchitectureSpec NeuralNetwork::specFromMetadata(const nlohmann::json& m, const std::string& file) {
  if (!m.is_object() || m.value("format", "") != "hyperservo-controller") {
    throw InputError(file + ": not a controller model (metadata.format is not \"hyperservo-controller\")");
  }
  const JsonField root(m, file, "metadata");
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
  if (object) {
    if (static_cast<std::size_t>(net.spec_.keypoints) != object->size()) {
      throw InputError(file.sourceFile + ": model has " + std::to_string(net.spec_.keypoints) +
                       " keypoints but object \"" + object->name + "\" has " + std::to_string(object->size()));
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
    const NamedTensor& w = file.tensor(weightName);
    const NamedTensor& b = file.tensor(biasName);
    if (w.shape != weightShape || b.shape != biasShape) {
      throw InputError(file.sourceFile + ": tensor " + weightName + " or " + biasName + " has the wrong shape for a " +
                       architectureName(net.spec_.architecture) + " with " + std::to_string(net.spec_.keypoints) +
                       " keypoints");
    }
    Layer l;
    l.weight = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        w.values.data(), weightShape[0], weightShape[1]);
    l.bias = Eigen::Map<const Eigen::VectorXf>(b.values.data(), biasShape[0]);
    if (!l.weight.allFinite() || !l.bias.allFinite()) {
      throw InputError(file.sourceFile + ": tensor " + weightName + " holds non-finite values");
    }
    const std::string layerName = weightName.substr(0, weightName.size() - std::string(".weight").size());
    net.layers_.emplace_back(layerName, std::move(l));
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
  Prepared p;
  p.sStar = sStar;
  if (spec_.architecture == Architecture::Hpn) {
    const Eigen::VectorXf h = relu(apply(layer("hyper.1"), relu(apply(layer("hyper.0"), sStar))));
    const Eigen::VectorXf generated = apply(layer("hyper.2"), h);
    const int H = spec_.hidden;
    // Generated vector = 6 x H weights (row-major) then 6 biases.
    p.generated.weight =
        Eigen::Map<const Eigen::Matrix<float, 6, Eigen::Dynamic, Eigen::RowMajor>>(generated.data(), 6, H);
    p.generated.bias = generated.tail(6);
  } else if (spec_.architecture == Architecture::Ae) {
    p.latent = apply(layer("encoder.1"), relu(apply(layer("encoder.0"), sStar)));
  }
  return p;
}

Eigen::VectorXf NeuralNetwork::reconstruct(const Eigen::VectorXf& sStar) const {
  const Eigen::VectorXf latent = apply(layer("encoder.1"), relu(apply(layer("encoder.0"), sStar)));
  return apply(layer("decoder.1"), relu(apply(layer("decoder.0"), latent)));
}

namespace {

// y = W x + b for a column-major W [out x in], skipping the zero inputs that a
// ReLU leaves (about half of them) and adding four columns per pass over y, so
// y stays in registers longer. The AVX2 clone runs where the CPU has it.
__attribute__((target_clones("avx2", "default"))) void denseLayer(const float* W, const float* b, const float* x,
                                                                  float* y, int out, int in) {
  int active[kMaxLayerWidth];
  int count = 0;
  for (int j = 0; j < in; ++j)
    if (x[j] != 0.0f) active[count++] = j;
  for (int i = 0; i < out; ++i) y[i] = b[i];
  int k = 0;
  for (; k + 4 <= count; k += 4) {
    const float* c0 = W + static_cast<std::ptrdiff_t>(active[k]) * out;
    const float* c1 = W + static_cast<std::ptrdiff_t>(active[k + 1]) * out;
    const float* c2 = W + static_cast<std::ptrdiff_t>(active[k + 2]) * out;
    const float* c3 = W + static_cast<std::ptrdiff_t>(active[k + 3]) * out;
    const float x0 = x[active[k]], x1 = x[active[k + 1]], x2 = x[active[k + 2]], x3 = x[active[k + 3]];
    for (int i = 0; i < out; ++i) y[i] += (c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3);
  }
  for (; k < count; ++k) {
    const float* c = W + static_cast<std::ptrdiff_t>(active[k]) * out;
    const float xk = x[active[k]];
    for (int i = 0; i < out; ++i) y[i] += c[i] * xk;
  }
}

void reluInPlace(float* x, int n) {
  for (int i = 0; i < n; ++i) x[i] = x[i] > 0.0f ? x[i] : 0.0f;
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
    case Architecture::DenseNet:
      for (int i = 0; i < spec_.denseLayers; ++i) loop_.push_back(layerIndex("dense." + std::to_string(i)));
      loop_.push_back(layerIndex("out"));
      break;
  }
}

Eigen::Matrix<float, 6, 1> NeuralNetwork::forward(const Prepared& p, const Eigen::VectorXf& s) const {
  auto run = [](const Layer& l, const float* x, float* y) {
    denseLayer(l.weight.data(), l.bias.data(), x, y, static_cast<int>(l.weight.rows()),
               static_cast<int>(l.weight.cols()));
  };
  auto loopLayer = [&](int k) -> const Layer& { return layers_[loop_[k]].second; };
  const int H = spec_.hidden;
  const int d = spec_.inputSize();
  Eigen::Matrix<float, 6, 1> z;
  // Scratch on the stack keeps the loop free of heap allocations.
  float a[kMaxLayerWidth], h[kMaxLayerWidth];
  switch (spec_.architecture) {
    case Architecture::Fcn:
    case Architecture::Hpn:
    case Architecture::Ae: {
      int in = 0;
      if (spec_.architecture == Architecture::Ae) {
        for (Eigen::Index i = 0; i < p.latent.size(); ++i) a[in++] = p.latent(i);
      }
      for (int i = 0; i < d; ++i) a[in++] = p.sStar(i) - s(i);
      run(loopLayer(0), a, h);
      reluInPlace(h, H);
      run(loopLayer(1), h, a);
      reluInPlace(a, H);
      run(spec_.architecture == Architecture::Hpn ? p.generated : loopLayer(2), a, z.data());
      break;
    }
    case Architecture::DenseNet: {
      // Each dense layer sees the input and every earlier layer's output.
      const int in = 2 * d;
      for (int i = 0; i < d; ++i) {
        a[i] = p.sStar(i);
        a[d + i] = s(i);
      }
      int used = in;
      for (int i = 0; i < spec_.denseLayers; ++i) {
        run(loopLayer(i), a, a + used);
        reluInPlace(a + used, spec_.denseGrowth);
        used += spec_.denseGrowth;
      }
      run(loopLayer(spec_.denseLayers), a, z.data());
      break;
    }
  }
  return squash(z);
}

Eigen::VectorXf normalizeKeypoints(const CameraModel& camera, const Eigen::VectorXd& pixels) {
  Eigen::VectorXf x(pixels.size());
  for (Eigen::Index i = 0; i + 1 < pixels.size(); i += 2) {
    x(i) = static_cast<float>((pixels(i) - camera.cx) / camera.fx);
    x(i + 1) = static_cast<float>((pixels(i + 1) - camera.cy) / camera.fy);
  }
  return x;
}

NeuralController::NeuralController(NeuralNetwork network, const CameraModel& camera)
    : network_(std::move(network)), camera_(camera) {}

void NeuralController::setDesired(const DesiredObservation& desired) {
  prepared_ = network_.prepare(normalizeKeypoints(camera_, desired.sStar));
}

Twist NeuralController::velocity(const ServoState& state) {
  return network_.forward(prepared_, normalizeKeypoints(camera_, state.s)).cast<double>();
}

}  // namespace hyperservo

namespace hyperservo {

std::vector<std::string> neuralControllerNames() {
  return {architectureName(Architecture::Hpn), architectureName(Architecture::Fcn),
          architectureName(Architecture::DenseNet), architectureName(Architecture::Ae)};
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
  return std::make_unique<NeuralController>(std::move(network), context.camera);
}

}  // namespace hyperservo
