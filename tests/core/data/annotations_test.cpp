// annotations.cpp: labels counted on every edit, COCO round trips and imports by
// keypoint name, bad files named by field, atomic saves, the visibility cycle.
#include "data/annotations.h"

#include "util/errors.h"
#include "util/json_io.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace hyperservo {
namespace {

ObjectModel tag() { return ObjectModel::loadByNameOrPath("apriltag"); }

TEST(Annotations, CountsLabelledImagesOnEveryEdit) {
  AnnotationSet set(tag());
  set.addImage("a.png", 640, 480);
  set.addImage("b.png", 640, 480);
  EXPECT_EQ(set.addImage("a.png", 640, 480), 0);  // no duplicates
  EXPECT_EQ(set.labeledImages(), 0);
  set.setLabel(1, 2, {10, 20, Visibility::Visible});
  set.setLabel(1, 3, {11, 21, Visibility::Occluded});
  EXPECT_EQ(set.labeledImages(), 1);
  EXPECT_EQ(set.nextUnlabeled(1), 0);
  set.setLabel(1, 2, {});
  set.setLabel(1, 3, {});
  EXPECT_EQ(set.labeledImages(), 0);
}

TEST(Annotations, CocoRoundTripKeepsLabelsStatesAndSplit) {
  AnnotationSet set(tag());
  for (int i = 0; i < 20; ++i) set.addImage("img_" + std::to_string(i) + ".png", 640, 480);
  set.setLabel(3, 0, {100.5, 200.25, Visibility::Visible});
  set.setLabel(3, 1, {300, 210, Visibility::Occluded});
  const nlohmann::json coco = set.toCoco();
  ASSERT_EQ(coco["annotations"].size(), 1u);
  const auto& a = coco["annotations"][0];
  EXPECT_EQ(a["num_keypoints"], 2);
  EXPECT_EQ(a["keypoints"].size(), 12u);
  EXPECT_EQ(a["keypoints"][2], 2);
  EXPECT_EQ(a["keypoints"][5], 1);
  EXPECT_EQ(a["keypoints"][8], 0);
  EXPECT_EQ(coco["categories"][0]["keypoints"].size(), 4u);

  const AnnotationSet back = AnnotationSet::fromCoco(coco, tag(), "mem.json");
  ASSERT_EQ(back.size(), 20);
  EXPECT_EQ(back.labeledImages(), 1);
  EXPECT_EQ(back.image(3).keypoints[0].u, 100.5);
  EXPECT_EQ(back.image(3).keypoints[1].visibility, Visibility::Occluded);
  int validation = 0;
  for (int i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back.image(i).split, set.image(i).split);
    validation += back.image(i).split == Split::Validation;
  }
  EXPECT_GT(validation, 0);
  EXPECT_LT(validation, 20);
}

TEST(Annotations, ImportMapsKeypointsByName) {
  AnnotationSet set(tag());
  set.addImage("a.png", 640, 480);
  set.setLabel(0, 0, {1, 2, Visibility::Visible});
  nlohmann::json coco = set.toCoco();
  // Another tool wrote the keypoints in reverse order.
  auto& names = coco["categories"][0]["keypoints"];
  std::reverse(names.begin(), names.end());
  auto& k = coco["annotations"][0]["keypoints"];
  nlohmann::json reversed = nlohmann::json::array();
  for (int i = 3; i >= 0; --i)
    for (int c = 0; c < 3; ++c) reversed.push_back(k[3 * i + c]);
  k = reversed;
  const AnnotationSet back = AnnotationSet::fromCoco(coco, tag(), "mem.json");
  EXPECT_EQ(back.image(0).keypoints[0].u, 1);
  EXPECT_EQ(back.image(0).keypoints[0].visibility, Visibility::Visible);
}

TEST(Annotations, BadCocoIsRefusedNamingTheField) {
  AnnotationSet set(tag());
  set.addImage("a.png", 640, 480);
  set.setLabel(0, 0, {1, 2, Visibility::Visible});
  auto expectError = [](const nlohmann::json& coco, const std::string& fragment) {
    try {
      AnnotationSet::fromCoco(coco, tag(), "ann.json");
      FAIL() << "accepted; expected " << fragment;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  nlohmann::json c = set.toCoco();
  c["categories"][0]["keypoints"][1] = "nose";
  expectError(c, "categories[0].keypoints[1]");
  c = set.toCoco();
  c["annotations"][0]["keypoints"].erase(0);
  expectError(c, "annotations[0].keypoints");
  c = set.toCoco();
  c["annotations"][0]["keypoints"][2] = 7;
  expectError(c, "visibility must be 0, 1 or 2");
  c = set.toCoco();
  c["annotations"][0]["image_id"] = 99;
  expectError(c, "no image has id 99");
  c = set.toCoco();
  c.erase("images");
  expectError(c, "images");
}

TEST(Annotations, SaveIsAtomicAndLoadable) {
  const std::string file = (std::filesystem::temp_directory_path() / "hyperservo_annotations.json").string();
  AnnotationSet set(tag());
  set.addImage("a.png", 640, 480);
  set.setLabel(0, 2, {5, 6, Visibility::Visible});
  set.saveCoco(file);
  EXPECT_FALSE(std::filesystem::exists(file + ".tmp"));
  const AnnotationSet back = AnnotationSet::loadCoco(file, tag());
  EXPECT_EQ(back.image(0).keypoints[2].v, 6);
}

TEST(Annotations, VisibilityCyclesThroughTheThreeCocoStates) {
  EXPECT_EQ(nextVisibility(Visibility::Visible), Visibility::Occluded);
  EXPECT_EQ(nextVisibility(Visibility::Occluded), Visibility::Unlabeled);
  EXPECT_EQ(nextVisibility(Visibility::Unlabeled), Visibility::Visible);
}

}  // namespace
}  // namespace hyperservo
