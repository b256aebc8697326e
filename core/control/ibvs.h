#pragma once
#include "control/controller.h"

namespace hyperservo {

// Which depths build the interaction matrix (ViSP's vpServo CURRENT,
// DESIRED and MEAN, the last being (L(s, Z) + L(s*, Z*)) / 2).
enum class InteractionDepth { Current, Desired, Mean };

// IBVS on normalized point coordinates: v = -λ L^+ (x - x*).
class IbvsController : public Controller {
 public:
  IbvsController(const CameraModel& camera, InteractionDepth depth, double lambda);
  std::string name() const override;
  void setDesired(const DesiredObservation& desired) override;
  Twist velocity(const ServoState& state) override;

  // The stacked 2n x 6 interaction matrix of normalized points (the paper's x) at depths Z.
  static Eigen::MatrixXd interactionMatrix(const Eigen::VectorXd& normalized, const Eigen::VectorXd& depths);

 private:
  Eigen::VectorXd normalize(const Eigen::VectorXd& pixels) const;

  CameraModel camera_;
  InteractionDepth depth_;
  double lambda_;
  Eigen::VectorXd xStar_;
  Eigen::MatrixXd LStar_;
};

}  // namespace hyperservo
