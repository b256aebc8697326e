// procedural_object.cpp: every drawn object meets the rules (3 to 8
// keypoints, extents 3 to 15 cm, heights up to 5 cm, no two within 1 cm, no
// three on a line), both planar and 3D ones come out, and a seed is an object.
#include "scene/procedural_object.h"

#include <gtest/gtest.h>

#include <set>

namespace hyperservo {
namespace {

TEST(ProceduralObject, EveryDrawnObjectMeetsTheRules) {
  std::set<std::size_t> counts;
  int planar = 0, solid = 0;
  double smallest = 1.0, largest = 0.0;
  for (std::uint64_t seed = 0; seed < 400; ++seed) {
    const ObjectModel object = proceduralObject(seed);
    std::string why;
    ASSERT_TRUE(meetsProceduralRules(object, {}, &why)) << "seed " << seed << ": " << why;
    counts.insert(object.size());
    (object.planeNormal() ? planar : solid) += 1;
    Eigen::Vector2d low = object.keypoints[0].position.head<2>(), high = low;
    for (const Keypoint& keypoint : object.keypoints) {
      low = low.cwiseMin(keypoint.position.head<2>());
      high = high.cwiseMax(keypoint.position.head<2>());
    }
    smallest = std::min(smallest, (high - low).maxCoeff());
    largest = std::max(largest, (high - low).maxCoeff());
  }
  EXPECT_EQ(counts, (std::set<std::size_t>{3, 4, 5, 6, 7, 8}));
  EXPECT_GT(planar, 120);
  EXPECT_GT(solid, 120);
  EXPECT_LT(smallest, 0.045);  // the whole range of sizes is drawn
  EXPECT_GT(largest, 0.135);
}

TEST(ProceduralObject, TheSameSeedGivesTheSameObjectAndAnotherAnother) {
  const ObjectModel first = proceduralObject(42), again = proceduralObject(42), other = proceduralObject(43);
  ASSERT_EQ(first.size(), again.size());
  for (std::size_t k = 0; k < first.size(); ++k) EXPECT_EQ(first.keypoints[k].position, again.keypoints[k].position);
  EXPECT_EQ(first.name, "procedural_42");
  EXPECT_TRUE(first.size() != other.size() || !first.keypoints[0].position.isApprox(other.keypoints[0].position));
}

TEST(ProceduralObject, TheRulesRejectWhatTheyForbid) {
  ObjectModel object = proceduralObject(7);
  std::string why;
  ObjectModel crowded = object;
  crowded.keypoints[1].position = crowded.keypoints[0].position + Eigen::Vector3d(0.005, 0, 0);
  EXPECT_FALSE(meetsProceduralRules(crowded, {}, &why));
  EXPECT_NE(why.find("too close"), std::string::npos) << why;
  ObjectModel tall = object;
  tall.keypoints[0].position.z() = 0.08;
  EXPECT_FALSE(meetsProceduralRules(tall, {}, &why));
  EXPECT_NE(why.find("height"), std::string::npos) << why;
  ObjectModel lined = object;
  lined.keypoints[2].position = 0.5 * (lined.keypoints[0].position + lined.keypoints[1].position);
  EXPECT_FALSE(meetsProceduralRules(lined, {}, &why));
}

TEST(ProceduralObject, ImpossibleOptionsAreRefused) {
  ProceduralObjectOptions options;
  options.minKeypoints = 2;
  EXPECT_THROW(proceduralObject(1, options), std::invalid_argument);
  options = {};
  options.maxExtent = 0.03;
  options.maxHeight = 0.0;
  options.minSpacing = 0.05;  // 5 cm apart in a 3 cm square, on the table: no room
  EXPECT_THROW(proceduralObject(1, options), std::invalid_argument);
}

}  // namespace
}  // namespace hyperservo
