// architecture.cpp: parameter counts against the paper's, names, and the
// object-conditioned HPN's condition and padding.
#include "nn/architecture.h"

#include "geometry/camera.h"

#include "util/errors.h"

#include <Eigen/Dense>

#include <gtest/gtest.h>

namespace hyperservo {
namespace {

ParameterCounts count(Architecture a, int n) {
  ArchitectureSpec spec;
  spec.architecture = a;
  spec.keypoints = n;
  return countParameters(spec);
}

TEST(Architecture, ParameterCountsForFourKeypointsMatchThePaper) {
  EXPECT_EQ(count(Architecture::Fcn, 4).trainable, 69638);
  EXPECT_EQ(count(Architecture::Fcn, 4).inLoop, 69638);
  EXPECT_EQ(count(Architecture::Hpn, 4).trainable, 532486);
  EXPECT_EQ(count(Architecture::Hpn, 4).inLoop, 69638);
  EXPECT_EQ(count(Architecture::Ae, 4).trainable, 71686);
  EXPECT_EQ(count(Architecture::Ae, 4).inLoop, 71686);
  EXPECT_GT(count(Architecture::Ae, 4).frozen, 0);
  // The paper: ~281k (281,558) for its DenseNet-NC.
  EXPECT_NEAR(count(Architecture::DenseNet, 4).trainable, 281558, 1000);
}

TEST(Architecture, ParameterCountsForFiveKeypoints) {
  // FCN: 10*256+256 + 256*256+256 + 256*6+6.
  EXPECT_EQ(count(Architecture::Fcn, 5).trainable, 2816 + 65792 + 1542);
  // HPN: the low-level NC's first two layers plus the hyper net 10 -> 256 -> 256 -> 1542.
  EXPECT_EQ(count(Architecture::Hpn, 5).trainable, 2816 + 65792 + 2816 + 65792 + 256 * 1542 + 1542);
  EXPECT_EQ(count(Architecture::Hpn, 5).inLoop, 70150);
  EXPECT_EQ(count(Architecture::Ae, 5).trainable, 18 * 256 + 256 + 65792 + 1542);
}

TEST(Architecture, NamesRoundTrip) {
  for (Architecture architecture :
       {Architecture::Fcn, Architecture::Hpn, Architecture::DenseNet, Architecture::Ae, Architecture::ObjectHpn}) {
    EXPECT_EQ(parseArchitecture(architectureName(architecture)), architecture);
  }
  EXPECT_THROW(parseArchitecture("resnet"), InputError);
}

// The hyper network reads 48 numbers whatever the object; the loop runs HPN's
// low-level NC on 16 and the IBVS step, so the servo loop costs about what HPN-NC's does.
TEST(Architecture, ObjectHpnReadsEightSlotsAndLoopsLikeHpn) {
  ArchitectureSpec objectHpn{Architecture::ObjectHpn, kObjectKeypointSlots};
  objectHpn.ibvsInteraction = IbvsInteraction::Desired;
  EXPECT_EQ(objectHpn.inputSize(), 16);
  EXPECT_EQ(objectHpn.conditionSize(), 48);
  const ArchitectureSpec hpn{Architecture::Hpn, kObjectKeypointSlots};
  // The loop adds the IBVS step's 6 x 16 to HPN-NC's.
  EXPECT_EQ(countParameters(objectHpn).inLoop, countParameters(hpn).inLoop + 6 * 16);
  // Its hyper net reads 32 more numbers and generates the first layer too (weights and biases), which HPN trains.
  EXPECT_EQ(countParameters(objectHpn).trainable - countParameters(hpn).trainable,
            (48 - 16) * 256 + (256 + 1) * (16 * 256 + 256 + 36) - (16 * 256 + 256));
  // With the mean interaction the first layer also reads the step's six numbers, and the loop runs the 6 x 6 gain.
  objectHpn.ibvsInteraction = IbvsInteraction::Mean;
  EXPECT_EQ(objectHpn.firstLayerInputs(), 22);
  EXPECT_EQ(countParameters(objectHpn).inLoop, countParameters(hpn).inLoop + 6 * 256 + 36);
  EXPECT_EQ(countParameters(objectHpn).trainable - countParameters(hpn).trainable,
            (48 - 16) * 256 + (256 + 1) * (22 * 256 + 256 + 36) - (16 * 256 + 256));
}

TEST(Architecture, TheObjectConditionFillsSlotsInOrder) {
  const ArchitectureSpec spec{Architecture::ObjectHpn, kObjectKeypointSlots};
  const std::vector<Eigen::Vector3d> points = {{0.1, 0.0, 0.0}, {0.0, 0.1, 0.0}, {-0.1, -0.1, 0.03}};
  Eigen::VectorXf sStar(6);
  sStar << 0.1f, -0.2f, 0.3f, 0.05f, -0.1f, 0.2f;
  const Eigen::VectorXf condition = objectCondition(spec, sStar, points);
  ASSERT_EQ(condition.size(), 48);
  EXPECT_TRUE(condition.head(6).isApprox(sStar));
  EXPECT_TRUE(condition.segment(6, 10).isZero());  // empty slots' s*
  // Slot 3's point, (-0.1, -0.1, 0.03) m, in decimetres.
  EXPECT_TRUE(condition.segment<3>(16 + 6).isApprox(Eigen::Vector3f(-1.0f, -1.0f, 0.3f), 1e-6f));
  EXPECT_TRUE(condition.segment(16 + 9, 15).isZero());
  EXPECT_EQ(condition.tail(8), (Eigen::VectorXf(8) << 1, 1, 1, 0, 0, 0, 0, 0).finished());
  EXPECT_EQ(paddedKeypoints(spec, sStar).head(6), sStar);
  EXPECT_TRUE(paddedKeypoints(spec, sStar).tail(10).isZero());
  const std::vector<Eigen::Vector3d> nine(9, Eigen::Vector3d::Zero());
  EXPECT_THROW(objectCondition(spec, Eigen::VectorXf::Zero(18), nine), std::invalid_argument);
  EXPECT_THROW(objectCondition(spec, sStar, {points[0], points[1]}), std::invalid_argument);
}

// The mean step's current depths come from the image's scale: exact for a
// flat object facing the camera that only moved back along its axis.
TEST(Architecture, TheMeanIbvsStepIsViSpsMeanWhereTheImageScaleGivesTheDepth) {
  const ArchitectureSpec spec{Architecture::ObjectHpn, kObjectKeypointSlots};
  const std::vector<Eigen::Vector3d> desiredView = {
      {0.03, 0.01, 0.2}, {-0.02, 0.04, 0.2}, {-0.01, -0.03, 0.2}, {0.04, -0.02, 0.2}};
  const double back = 0.1;
  Eigen::VectorXf sStar(8), s = Eigen::VectorXf::Zero(16);
  Eigen::MatrixXd mean(8, 6);
  Eigen::VectorXd error(8);
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d& p = desiredView[k];
    const Eigen::Vector2d desired = p.head<2>() / p.z(), current = p.head<2>() / (p.z() + back);
    sStar.segment<2>(2 * k) = desired.cast<float>();
    s.segment<2>(2 * k) = current.cast<float>();
    mean.block<2, 6>(2 * k, 0) = 0.5 * (pointInteractionMatrix(desired.x(), desired.y(), p.z()) +
                                        pointInteractionMatrix(current.x(), current.y(), p.z() + back));
    error.segment<2>(2 * k) = desired - current;
  }
  const Eigen::VectorXf condition = objectCondition(spec, sStar, desiredView);
  EXPECT_NEAR(objectDepthRatio(condition.data(), s.data(), condition.data() + 5 * 8, 8), 1.5, 1e-6);
  const Eigen::Matrix<double, 6, 1> expected = mean.completeOrthogonalDecomposition().solve(error);
  const Eigen::Matrix<float, 6, 1> step =
      objectMeanIbvsStep(spec, condition, objectDesiredInteraction(spec, condition), s);
  EXPECT_TRUE(step.cast<double>().isApprox(expected, 1e-4)) << step.transpose() << " vs " << expected.transpose();
  EXPECT_GT(step(2), 0.0) << "the camera moved back, so the step moves it forward";
  EXPECT_TRUE(
      objectMeanIbvsStep(spec, condition, objectDesiredInteraction(spec, condition), paddedKeypoints(spec, sStar))
          .isZero());
  // The estimate is held to [1/4, 4]: keypoints all in one place give 4, not infinity.
  const Eigen::VectorXf collapsed = Eigen::VectorXf::Zero(16);
  EXPECT_EQ(objectDepthRatio(condition.data(), collapsed.data(), condition.data() + 40, 8), 4.0);
}

}  // namespace
}  // namespace hyperservo
