// architecture.cpp: parameter counts against the paper's, and names.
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
  for (Architecture a : {Architecture::Fcn, Architecture::Hpn, Architecture::DenseNet, Architecture::Ae}) {
    EXPECT_EQ(parseArchitecture(architectureName(a)), a);
  }
  EXPECT_THROW(parseArchitecture("resnet"), InputError);
}

}  // namespace
}  // namespace hyperservo
