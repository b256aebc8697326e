// image.cpp: images saved and loaded, a camera image of the wrong size
// refused naming both sizes, image folders listed or refused by field.
#include "render/image.h"

#include "scratch_folder.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

TEST(Image, SavedThenLoadedPixelForPixel) {
  const fs::path dir = test_support::scratchFolder("image_io");
  fs::create_directories(dir);
  RgbImage image(8, 6);
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 8; ++x) {
      std::uint8_t* p = image.pixel(x, y);
      p[0] = static_cast<std::uint8_t>(30 * x);
      p[1] = static_cast<std::uint8_t>(40 * y);
      p[2] = 7;
    }
  saveImage(image, (dir / "a.png").string());
  const RgbImage back = loadImage((dir / "a.png").string());
  EXPECT_EQ(back.width, 8);
  EXPECT_EQ(back.height, 6);
  EXPECT_EQ(back.data, image.data);
}

TEST(Image, ACameraImageOfAnotherSizeNamesBoth) {
  const fs::path dir = test_support::scratchFolder("image_size");
  fs::create_directories(dir);
  saveImage(RgbImage(20, 10), (dir / "small.png").string());
  try {
    loadCameraImage((dir / "small.png").string(), CameraModel::defaultCamera());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("image is 20x10, the camera is 640x480"), std::string::npos) << e.what();
  }
}

TEST(Image, FoldersListTheirImagesSortedAndABadOneNamesItsField) {
  const fs::path dir = test_support::scratchFolder("image_folder");
  fs::create_directories(dir);
  saveImage(RgbImage(2, 2), (dir / "b.png").string());
  saveImage(RgbImage(2, 2), (dir / "a.jpg").string());
  std::ofstream(dir / "notes.txt") << "not an image";
  const std::vector<std::string> files = listImageFiles(dir.string(), "folder");
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(fs::path(files[0]).filename(), "a.jpg");
  EXPECT_TRUE(isImageFileName("x.PNG"));  // any case
  EXPECT_FALSE(isImageFileName("x.txt"));
  try {
    listBackgroundImages((dir / "missing").string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "backgrounds");
    EXPECT_NE(e.rest().find("not a folder"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hyperservo
