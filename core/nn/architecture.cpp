#include "nn/architecture.h"

#include "geometry/camera.h"

#include "util/errors.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hyperservo {

std::string architectureName(Architecture architecture) {
  switch (architecture) {
    case Architecture::Fcn:
      return "fcn";
    case Architecture::Hpn:
      return "hpn";
    case Architecture::DenseNet:
      return "densenet";
    case Architecture::Ae:
      return "ae";
    case Architecture::ObjectHpn:
      return "ohpn";
  }
  return "?";
}

std::string architectureLongName(Architecture architecture) {
  switch (architecture) {
    case Architecture::Fcn:
      return "FCN-NC";
    case Architecture::Hpn:
      return "HPN-NC";
    case Architecture::DenseNet:
      return "DenseNet-NC";
    case Architecture::Ae:
      return "AE-NC";
    case Architecture::ObjectHpn:
      return "Object-HPN-NC";
  }
  return "?";
}

Architecture parseArchitecture(const std::string& name) {
  for (Architecture architecture :
       {Architecture::Fcn, Architecture::Hpn, Architecture::DenseNet, Architecture::Ae, Architecture::ObjectHpn}) {
    if (architectureName(architecture) == name) return architecture;
  }
  throw InputError("unknown architecture \"" + name + "\" (known: hpn, fcn, densenet, ae, ohpn)");
}

std::string ibvsInteractionName(IbvsInteraction interaction) {
  return interaction == IbvsInteraction::Desired ? "desired" : "mean";
}

IbvsInteraction parseIbvsInteraction(const std::string& name) {
  for (IbvsInteraction interaction : {IbvsInteraction::Desired, IbvsInteraction::Mean}) {
    if (ibvsInteractionName(interaction) == name) return interaction;
  }
  throw InputError("unknown IBVS interaction \"" + name + "\" (known: desired, mean)");
}

namespace {
void linear(std::vector<std::pair<std::string, std::vector<std::int64_t>>>& out, const std::string& name,
            std::int64_t in, std::int64_t outSize) {
  out.push_back({name + ".weight", {outSize, in}});
  out.push_back({name + ".bias", {outSize}});
}
}  // namespace

std::vector<std::pair<std::string, std::vector<std::int64_t>>> parameterLayout(const ArchitectureSpec& spec) {
  std::vector<std::pair<std::string, std::vector<std::int64_t>>> out;
  const std::int64_t in = spec.inputSize(), hidden = spec.hidden;
  switch (spec.architecture) {
    case Architecture::Fcn:
      linear(out, "nc.0", in, hidden);
      linear(out, "nc.1", hidden, hidden);
      linear(out, "nc.2", hidden, 6);
      break;
    case Architecture::Hpn:
    case Architecture::ObjectHpn:
      if (spec.architecture == Architecture::Hpn) linear(out, "nc.0", in, hidden);  // ObjectHpn generates it
      linear(out, "nc.1", hidden, hidden);
      linear(out, "hyper.0", spec.conditionSize(), hidden);
      linear(out, "hyper.1", hidden, hidden);
      linear(out, "hyper.2", hidden, spec.generatedSize());
      break;
    case Architecture::DenseNet: {
      std::int64_t width = 2 * in;  // concat(s*, s)
      for (int i = 0; i < spec.denseLayers; ++i) {
        linear(out, "dense." + std::to_string(i), width, spec.denseGrowth);
        width += spec.denseGrowth;
      }
      linear(out, "out", width, 6);
      break;
    }
    case Architecture::Ae:
      linear(out, "encoder.0", in, spec.aeHidden);
      linear(out, "encoder.1", spec.aeHidden, spec.latent);
      linear(out, "decoder.0", spec.latent, spec.aeHidden);
      linear(out, "decoder.1", spec.aeHidden, in);
      linear(out, "nc.0", in + spec.latent, hidden);
      linear(out, "nc.1", hidden, hidden);
      linear(out, "nc.2", hidden, 6);
      break;
  }
  return out;
}

ParameterCounts countParameters(const ArchitectureSpec& spec) {
  ParameterCounts counts;
  for (const auto& [name, shape] : parameterLayout(spec)) {
    std::int64_t values = 1;
    for (std::int64_t d : shape) values *= d;
    const bool autoEncoder = name.rfind("encoder.", 0) == 0 || name.rfind("decoder.", 0) == 0;
    const bool hyper = name.rfind("hyper.", 0) == 0;
    if (autoEncoder)
      counts.frozen += values;
    else
      counts.trainable += values;
    if (!autoEncoder && !hyper) counts.inLoop += values;
  }
  // HPN's loop runs the generated last layer instead of the hyper net.
  if (spec.hasHyperNet()) counts.inLoop += spec.generatedSize();
  // With the desired interaction, ObjectHpn's loop runs its generated gain folded into the IBVS step:
  // 6 x inputs, not 6 x 6.
  if (spec.architecture == Architecture::ObjectHpn && spec.ibvsInteraction == IbvsInteraction::Desired)
    counts.inLoop += 6 * spec.inputSize() - ArchitectureSpec::kGeneratedGainSize;
  return counts;
}

Eigen::VectorXf objectCondition(const ArchitectureSpec& spec, const Eigen::VectorXf& sStarNormalized,
                                const std::vector<Eigen::Vector3d>& objectPoints) {
  const auto count = static_cast<Eigen::Index>(objectPoints.size());
  if (sStarNormalized.size() != 2 * count || count > spec.keypoints || count == 0) {
    throw std::invalid_argument("object condition: " + std::to_string(sStarNormalized.size() / 2) +
                                " desired keypoints for " + std::to_string(count) + " object keypoints in " +
                                std::to_string(spec.keypoints) + " slots");
  }
  const Eigen::Index slots = spec.keypoints;
  Eigen::VectorXf condition = Eigen::VectorXf::Zero(kObjectConditionPerSlot * slots);
  condition.head(2 * count) = sStarNormalized;
  for (Eigen::Index k = 0; k < count; ++k) {
    const Eigen::Vector3d scaled = kObjectPointScale * objectPoints[static_cast<std::size_t>(k)];
    condition.segment<3>(2 * slots + 3 * k) = scaled.cast<float>();
    condition(5 * slots + k) = 1.0f;
  }
  return condition;
}

Eigen::MatrixXd objectDesiredInteraction(const ArchitectureSpec& spec, const Eigen::VectorXf& condition) {
  const Eigen::Index slots = spec.keypoints;
  Eigen::MatrixXd interaction = Eigen::MatrixXd::Zero(2 * slots, 6);
  for (Eigen::Index k = 0; k < slots; ++k) {
    if (condition(5 * slots + k) <= 0.0f) continue;
    interaction.block<2, 6>(2 * k, 0) = pointInteractionMatrix(condition(2 * k), condition(2 * k + 1),
                                                               condition(2 * slots + 3 * k + 2) / kObjectPointScale);
  }
  return interaction;
}

Eigen::MatrixXf objectDesiredIbvsStep(const ArchitectureSpec& spec, const Eigen::VectorXf& condition) {
  return objectDesiredInteraction(spec, condition).completeOrthogonalDecomposition().pseudoInverse().cast<float>();
}

double objectDepthRatio(const float* sStar, const float* current, const float* mask, int slots) {
  double count = 0.0, meanStar[2] = {0.0, 0.0}, mean[2] = {0.0, 0.0};
  for (int k = 0; k < slots; ++k) {
    if (mask[k] <= 0.0f) continue;
    count += 1.0;
    for (int a = 0; a < 2; ++a) {
      meanStar[a] += sStar[2 * k + a];
      mean[a] += current[2 * k + a];
    }
  }
  if (count == 0.0) return 1.0;
  double spreadStar = 0.0, spread = 0.0;
  for (int k = 0; k < slots; ++k) {
    if (mask[k] <= 0.0f) continue;
    for (int a = 0; a < 2; ++a) {
      spreadStar += std::pow(sStar[2 * k + a] - meanStar[a] / count, 2);
      spread += std::pow(current[2 * k + a] - mean[a] / count, 2);
    }
  }
  if (spread <= 0.0) return 4.0;
  return std::clamp(std::sqrt(spreadStar / spread), 0.25, 4.0);
}

Eigen::Matrix<float, 6, 1> objectMeanIbvsStep(const ArchitectureSpec& spec, const Eigen::VectorXf& condition,
                                              const Eigen::MatrixXd& desiredInteraction,
                                              const Eigen::VectorXf& current) {
  const int slots = spec.keypoints;
  const float* sStar = condition.data();
  const float* mask = condition.data() + 5 * slots;
  const double ratio = objectDepthRatio(sStar, current.data(), mask, slots);
  // Normal equations on fixed-size matrices: no heap allocation in the servo loop.
  Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> projected = Eigen::Matrix<double, 6, 1>::Zero();
  for (int k = 0; k < slots; ++k) {
    if (mask[k] <= 0.0f) continue;
    const double depth = ratio * condition(2 * slots + 3 * k + 2) / kObjectPointScale;
    const Eigen::Matrix<double, 2, 6> rows = 0.5 * (pointInteractionMatrix(current(2 * k), current(2 * k + 1), depth) +
                                                    desiredInteraction.block<2, 6>(2 * k, 0));
    const Eigen::Vector2d error(sStar[2 * k] - current(2 * k), sStar[2 * k + 1] - current(2 * k + 1));
    normal.noalias() += rows.transpose() * rows;
    projected.noalias() += rows.transpose() * error;
  }
  normal.diagonal().array() += 1e-9 * (1.0 + normal.trace());
  return normal.ldlt().solve(projected).cast<float>();
}

Eigen::VectorXf paddedKeypoints(const ArchitectureSpec& spec, const Eigen::VectorXf& normalized) {
  if (spec.architecture != Architecture::ObjectHpn || normalized.size() == spec.inputSize()) return normalized;
  if (normalized.size() > spec.inputSize())
    throw std::invalid_argument("padded keypoints: " + std::to_string(normalized.size() / 2) + " keypoints in " +
                                std::to_string(spec.keypoints) + " slots");
  Eigen::VectorXf padded = Eigen::VectorXf::Zero(spec.inputSize());
  padded.head(normalized.size()) = normalized;
  return padded;
}

}  // namespace hyperservo
