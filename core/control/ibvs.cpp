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
  Eigen::VectorXd x(pixels.size());
  for (Eigen::Index i = 0; i + 1 < pixels.size(); i += 2) {
    x.segment<2>(i) = camera_.pixelToNormalized(pixels.segment<2>(i));
  }
  return x;
}

Eigen::MatrixXd IbvsController::interactionMatrix(const Eigen::VectorXd& x, const Eigen::VectorXd& Z) {
  const Eigen::Index n = Z.size();
  Eigen::MatrixXd L(2 * n, 6);
  for (Eigen::Index i = 0; i < n; ++i) {
    L.block<2, 6>(2 * i, 0) = pointInteractionMatrix(x(2 * i), x(2 * i + 1), Z(i));
  }
  return L;
}

void IbvsController::setDesired(const DesiredObservation& desired) {
  xStar_ = normalize(desired.sStar);
  LStar_ = interactionMatrix(xStar_, desired.ZStar);
}

Twist IbvsController::velocity(const ServoState& state) {
  const Eigen::VectorXd x = normalize(state.s);
  Eigen::MatrixXd L;
  switch (depth_) {
    case InteractionDepth::Current:
      L = interactionMatrix(x, state.Z);
      break;
    case InteractionDepth::Desired:
      L = LStar_;
      break;
    case InteractionDepth::Mean:
      L = 0.5 * (interactionMatrix(x, state.Z) + LStar_);
      break;
  }
  // Pseudo-inverse by SVD, small singular values dropped as ViSP does.
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(L, Eigen::ComputeThinU | Eigen::ComputeThinV);
  svd.setThreshold(1e-6);
  return -lambda_ * svd.solve(x - xStar_);
}

}  // namespace hyperservo
