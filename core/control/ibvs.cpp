#include "control/ibvs.h"

#include <Eigen/SVD>

namespace hyperservo {

IbvsController::IbvsController(const CameraModel& camera, InteractionDepth depth, double lambda)
    : camera_(camera), depth_(depth), lambda_(lambda) {}

std::string IbvsController::name() const {
  switch (depth_) {
    case InteractionDepth::Current:
      return "ibvs-current";
    case InteractionDepth::Desired:
      return "ibvs-desired";
    case InteractionDepth::Mean:
      return "ibvs-mean";
  }
  return "ibvs";
}

Eigen::VectorXd IbvsController::normalize(const Eigen::VectorXd& pixels) const {
  Eigen::VectorXd normalized(pixels.size());
  for (Eigen::Index i = 0; i + 1 < pixels.size(); i += 2) {
    normalized.segment<2>(i) = camera_.pixelToNormalized(pixels.segment<2>(i));
  }
  return normalized;
}

Eigen::MatrixXd IbvsController::interactionMatrix(const Eigen::VectorXd& normalized, const Eigen::VectorXd& depths) {
  const Eigen::Index count = depths.size();
  Eigen::MatrixXd interaction(2 * count, 6);
  for (Eigen::Index i = 0; i < count; ++i) {
    interaction.block<2, 6>(2 * i, 0) = pointInteractionMatrix(normalized(2 * i), normalized(2 * i + 1), depths(i));
  }
  return interaction;
}

void IbvsController::setDesired(const DesiredObservation& desired) {
  xStar_ = normalize(desired.sStar);
  LStar_ = interactionMatrix(xStar_, desired.ZStar);
}

Twist IbvsController::velocity(const ServoState& state) {
  const Eigen::VectorXd normalized = normalize(state.s);
  Eigen::MatrixXd interaction;
  switch (depth_) {
    case InteractionDepth::Current:
      interaction = interactionMatrix(normalized, state.Z);
      break;
    case InteractionDepth::Desired:
      interaction = LStar_;
      break;
    case InteractionDepth::Mean:
      interaction = 0.5 * (interactionMatrix(normalized, state.Z) + LStar_);
      break;
  }
  // Pseudo-inverse by SVD, small singular values dropped as ViSP does.
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(interaction, Eigen::ComputeThinU | Eigen::ComputeThinV);
  svd.setThreshold(1e-6);
  return -lambda_ * svd.solve(normalized - xStar_);
}

}  // namespace hyperservo
