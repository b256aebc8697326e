#include "nn/neural_controller.h"

#include "util/errors.h"
#include "util/json_io.h"

#include <cmath>

namespace hyperservo {

namespace {

constexpr float kOutputScale = 0.15f;

Eigen::VectorXf relu(const Eigen::VectorXf& x) { return x.cwiseMax(0.0f); }

Eigen::VectorXf apply(const NeuralNetwork::Layer& l, const Eigen::VectorXf& x) {
  return l.weight * x + l.bias;
}

Eigen::Matrix<float, 6, 1> squash(const Eigen::VectorXf& z) {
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
          throw InputError(file.sourceFile + ": model keypoint " + std::to_string(i) + " is \"" +
                           (*names)[i].dump() + "\" but object \"" + object->name + "\" has \"" +
                           object->keypoints[i].name + "\" there");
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
      throw InputError(file.sourceFile + ": tensor " + weightName + " or " + biasName +
                       " has the wrong shape for a " + architectureName(net.spec_.architecture) +
                       " with " + std::to_string(net.spec_.keypoints) + " keypoints");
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
  return net;
}

const NeuralNetwork::Layer& NeuralNetwork::layer(const std::string& name) const {
  for (const auto& [n, l] : layers_)
    if (n == name) return l;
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
    p.generated.weight = Eigen::Map<const Eigen::Matrix<float, 6, Eigen::Dynamic, Eigen::RowMajor>>(generated.data(), 6, H);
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

Eigen::Matrix<float, 6, 1> NeuralNetwork::forward(const Prepared& p, const Eigen::VectorXf& s) const {
  const Eigen::VectorXf e = p.sStar - s;
  switch (spec_.architecture) {
    case Architecture::Fcn: {
      const Eigen::VectorXf h = relu(apply(layer("nc.1"), relu(apply(layer("nc.0"), e))));
      return squash(apply(layer("nc.2"), h));
    }
    case Architecture::Hpn: {
      const Eigen::VectorXf h = relu(apply(layer("nc.1"), relu(apply(layer("nc.0"), e))));
      return squash(apply(p.generated, h));
    }
    case Architecture::Ae: {
      Eigen::VectorXf input(e.size() + p.latent.size());
      input << p.latent, e;
      const Eigen::VectorXf h = relu(apply(layer("nc.1"), relu(apply(layer("nc.0"), input))));
      return squash(apply(layer("nc.2"), h));
    }
    case Architecture::DenseNet: {
      // Each dense layer sees the input and every earlier layer's output.
      const int in = 2 * spec_.inputSize();
      Eigen::VectorXf features(in + spec_.denseLayers * spec_.denseGrowth);
      features.head(in) << p.sStar, s;
      int width = in;
      for (int i = 0; i < spec_.denseLayers; ++i) {
        features.segment(width, spec_.denseGrowth) =
            relu(apply(layer("dense." + std::to_string(i)), features.head(width)));
        width += spec_.denseGrowth;
      }
      return squash(apply(layer("out"), features));
    }
  }
  return Eigen::Matrix<float, 6, 1>::Zero();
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

bool isNeuralControllerName(const std::string& name) {
  return name == "hpn" || name == "fcn" || name == "densenet" || name == "ae";
}

std::unique_ptr<Controller> makeAnyController(const std::string& name, const ControllerContext& context,
                                              const std::string& modelPath) {
  if (!isNeuralControllerName(name)) {
    if (!modelPath.empty()) throw InputError("--model: controller \"" + name + "\" takes no model");
    return makeController(name, context);
  }
  if (modelPath.empty()) throw InputError("--model: controller \"" + name + "\" needs a model file");
  const ModelFile file = ModelFile::load(modelPath);
  NeuralNetwork network = NeuralNetwork::fromModel(file, &context.object);
  if (architectureName(network.spec().architecture) != name) {
    throw InputError(modelPath + ": model is a " + architectureName(network.spec().architecture) +
                     " controller, not " + name);
  }
  return std::make_unique<NeuralController>(std::move(network), context.camera);
}

}  // namespace hyperservo
