#pragma once
#include "control/controller.h"

namespace hyperservo {

// PBVS on the true pose (the paper's teacher, λ = 0.4).
class PbvsController : public Controller {
 public:
  explicit PbvsController(double lambda) : lambda_(lambda) {}
  std::string name() const override { return "pbvs"; }
  void setDesired(const DesiredObservation& desired) override { dMo_ = desired.oMd.inverse(); }
  Twist velocity(const ServoState& state) override;

 private:
  double lambda_;
  Pose dMo_ = Pose::Identity();
};

// PBVS on s = (c t_o, θu) with o at the keypoint centroid (Chaumette &
// Hutchinson 2006, Sec. V-B): the object's image moves on a straight line.
//   v = -λ ((d t_o - c t_o) + [c t_o]x θu),  w = -λ θu,  θu of dRc.
class PbvsCentroidController : public Controller {
 public:
  PbvsCentroidController(const ObjectModel& object, double lambda);
  std::string name() const override { return "pbvs-centroid"; }
  void setDesired(const DesiredObservation& desired) override;
  Twist velocity(const ServoState& state) override;

 private:
  double lambda_;
  Eigen::Vector3d oCentroid_;
  Pose dMo_ = Pose::Identity();
};

}  // namespace hyperservo
