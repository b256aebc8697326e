// architecture.cpp: parameter counts against the paper's, names, and the
// object-conditioned HPN's condition and padding.
#include "nn/architecture.h"

#include "util/errors.h"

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
  const ArchitectureSpec objectHpn{Architecture::ObjectHpn, kObjectKeypointSlots};
  EXPECT_EQ(objectHpn.inputSize(), 16);
  EXPECT_EQ(objectHpn.conditionSize(), 48);
  const ArchitectureSpec hpn{Architecture::Hpn, kObjectKeypointSlots};
  // The loop adds the IBVS step's 6 x 16 to HPN-NC's.
  EXPECT_EQ(countParameters(objectHpn).inLoop, countParameters(hpn).inLoop + 6 * 16);
  // Its hyper net reads 32 more numbers and generates the first layer too (weights and biases), which HPN trains.
  EXPECT_EQ(countParameters(objectHpn).trainable - countParameters(hpn).trainable,
            (48 - 16) * 256 + (256 + 1) * (16 * 256 + 256 + 36) - (16 * 256 + 256));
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

}  // namespace
}  // namespace hyperservo
