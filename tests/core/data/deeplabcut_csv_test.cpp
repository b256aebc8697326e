// DeepLabCut's labelled-data CSV, both index layouts, into an AnnotationSet;
// bad files refused with the row named.
#include "data/deeplabcut_csv.h"

#include "render/image.h"
#include "scratch_folder.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

fs::path folder() {
  static const fs::path dir = [] {
    const fs::path d = test_support::scratchFolder("hyperservo_deeplabcut");
    fs::create_directories(d / "images");
    for (const char* name : {"img000.png", "img001.png"}) saveImage(RgbImage(64, 48), (d / "images" / name).string());
    return d;
  }();
  return dir;
}

fs::path write(const std::string& name, const std::string& text) {
  std::ofstream(folder() / name) << text;
  return folder() / name;
}

std::string errorOf(const std::string& text, const ObjectModel& object) {
  try {
    loadDeepLabCutCsv(write("bad.csv", text).string(), object, (folder() / "images").string());
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(DeepLabCutCsv, ThreeIndexColumnsAsDeepLabCut22WritesThem) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const fs::path good = write("CollectedData_bob.csv",
                              "scorer,,,bob,bob,bob,bob\n"
                              "bodyparts,,,corner_3,corner_3,corner_1,corner_1\n"
                              "coords,,,x,y,x,y\n"
                              "labeled-data,video1,img000.png,30.5,20.25,10,12\n"
                              "labeled-data,video1,img001.png,NaN,NaN,11.5,13.5\n");
  const AnnotationSet set = loadDeepLabCutCsv(good.string(), tag, (folder() / "images").string());
  ASSERT_EQ(set.size(), 2);
  const AnnotatedImage& first = set.image(set.indexOf("img000.png"));
  EXPECT_EQ(first.width, 64);
  EXPECT_EQ(first.height, 48);
  EXPECT_EQ(first.keypoints[2].visibility, Visibility::Visible);  // corner_3, matched by name
  EXPECT_DOUBLE_EQ(first.keypoints[2].u, 30.5);
  EXPECT_DOUBLE_EQ(first.keypoints[2].v, 20.25);
  EXPECT_DOUBLE_EQ(first.keypoints[0].u, 10);
  EXPECT_EQ(first.keypoints[1].visibility, Visibility::Unlabeled);  // not in the file
  const AnnotatedImage& second = set.image(set.indexOf("img001.png"));
  EXPECT_EQ(second.keypoints[2].visibility, Visibility::Unlabeled);  // NaN
  EXPECT_DOUBLE_EQ(second.keypoints[0].v, 13.5);
  // It merges into a project's set and round-trips through COCO.
  AnnotationSet project(tag);
  EXPECT_EQ(project.merge(set), 2);
  const AnnotationSet back = AnnotationSet::fromCoco(project.toCoco(), tag, "memory");
  EXPECT_DOUBLE_EQ(back.image(back.indexOf("img000.png")).keypoints[2].u, 30.5);
}

TEST(DeepLabCutCsv, OneIndexColumnAsOlderDeepLabCutWritesIt) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  const fs::path csv = write("old.csv",
                             "scorer,carol,carol\n"
                             "bodyparts,corner_2,corner_2\n"
                             "coords,x,y\n"
                             "labeled-data/video1/img001.png,5.5,6.5\n");
  const AnnotationSet set = loadDeepLabCutCsv(csv.string(), tag, (folder() / "images").string());
  ASSERT_EQ(set.size(), 1);
  EXPECT_DOUBLE_EQ(set.image(0).keypoints[1].u, 5.5);
  EXPECT_EQ(set.image(0).file, "img001.png");
}

TEST(DeepLabCutCsv, BadFilesNameTheRow) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  EXPECT_NE(errorOf("{\"images\": []}\n", tag).find("not a DeepLabCut labelled-data CSV"), std::string::npos);
  EXPECT_NE(
      errorOf("scorer,a,a\nbodyparts,nose,nose\ncoords,x,y\nimg000.png,1,2\n", tag)
          .find("row 2: body part \"nose\" is not a keypoint of apriltag (corner_1, corner_2, corner_3, corner_4)"),
      std::string::npos);
  EXPECT_NE(errorOf("scorer,a,a\nbodyparts,corner_1,corner_1\ncoords,x,y\nimg000.png,1,two\n", tag)
                .find("row 4: column 2: expected numbers"),
            std::string::npos);
  EXPECT_NE(errorOf("scorer,a,a\nbodyparts,corner_1,corner_1\ncoords,x,y\nimg000.png,1\n", tag)
                .find("row 4: expected 3 cells, got 2"),
            std::string::npos);
  EXPECT_NE(errorOf("scorer,a,a\nbodyparts,corner_1,corner_1\ncoords,x,y\nmissing.png,1,2\n", tag)
                .find("row 4: image missing.png is not a readable image"),
            std::string::npos);
  EXPECT_NE(errorOf("scorer,a,a\nbodyparts,corner_1,corner_1\ncoords,x,y\nv1/img000.png,1,2\nv2/img000.png,3,4\n", tag)
                .find("row 5: image img000.png is also on row 4"),
            std::string::npos);
  EXPECT_NE(
      errorOf("scorer,a,a\nindividuals,m1,m1\nbodyparts,corner_1,corner_1\ncoords,x,y\n", tag).find("multi-animal"),
      std::string::npos);
}

}  // namespace
}  // namespace hyperservo
