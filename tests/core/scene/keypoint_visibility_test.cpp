// keypoint_visibility.cpp: the labeller's click cycle and COCO's names.
#include "scene/keypoint_visibility.h"

#include <gtest/gtest.h>

#include <string>

namespace hyperservo {
namespace {

TEST(Visibility, AClickCyclesVisibleOccludedUnlabelled) {
  EXPECT_EQ(nextVisibility(Visibility::Visible), Visibility::Occluded);
  EXPECT_EQ(nextVisibility(Visibility::Occluded), Visibility::Unlabeled);
  EXPECT_EQ(nextVisibility(Visibility::Unlabeled), Visibility::Visible);
  EXPECT_EQ(static_cast<int>(Visibility::Visible), 2);  // COCO's v
}

TEST(Visibility, EachStateHasItsOwnName) {
  const std::string v = visibilityName(Visibility::Visible), o = visibilityName(Visibility::Occluded),
                    u = visibilityName(Visibility::Unlabeled);
  EXPECT_NE(v, o);
  EXPECT_NE(o, u);
  EXPECT_NE(v, u);
}

}  // namespace
}  // namespace hyperservo
