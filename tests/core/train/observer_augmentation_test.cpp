#include "train/observer_augmentation.h"

#include "render/image.h"
#include "scratch_folder.h"
#include "util/errors.h"

#include <opencv2/imgproc.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

ObserverSample squareSample() {
  ObserverSample s;
  s.image = cv::Mat(240, 320, CV_8UC3, cv::Scalar(40, 40, 40));
  cv::rectangle(s.image, cv::Rect(140, 100, 40, 40), cv::Scalar(255, 255, 255), cv::FILLED);
  s.keypoints = {{140, 100}, {179, 100}, {179, 139}, {140, 139}};
  s.labeled = {true, true, true, true};
  return s;
}

TEST(ObserverAugmentation, LeavesTheTrainingSampleUntouched) {
  // Regression: a shallow cv::Mat copy let the warp write into the training set,
  // which degraded epoch after epoch until the network gave up.
  const ObserverSample original = squareSample();
  const cv::Mat pristine = original.image.clone();
  SeededRandom random(3);
  for (int i = 0; i < 20; ++i) augmentSample(original, random);
  EXPECT_EQ(cv::norm(original.image, pristine, cv::NORM_INF), 0.0);
}

TEST(ObserverAugmentation, KeypointsMoveWithTheImage) {
  const ObserverSample original = squareSample();
  SeededRandom random(5);
  for (int i = 0; i < 20; ++i) {
    const ObserverSample a = augmentSample(original, random);
    for (std::size_t k = 0; k < a.keypoints.size(); ++k) {
      if (!a.labeled[k]) continue;
      // Each corner of the white square stays on a bright pixel next to the darker outside.
      const cv::Point p(cvRound(a.keypoints[k].x), cvRound(a.keypoints[k].y));
      cv::Mat gray;
      cv::cvtColor(a.image, gray, cv::COLOR_RGB2GRAY);
      const cv::Rect window(p.x - 3, p.y - 3, 7, 7);
      if ((window & cv::Rect(0, 0, gray.cols, gray.rows)) != window) continue;
      double lo, hi;
      cv::minMaxLoc(gray(window), &lo, &hi);
      EXPECT_GT(hi - lo, 60) << "sample " << i << " keypoint " << k;
    }
  }
}

TEST(ObserverAugmentation, PhotographsFromNestedFoldersReplaceHalfTheBackgrounds) {
  // A "wallpaper package": one pure red photo in NAME/contents/images/.
  const std::filesystem::path dir = test_support::scratchFolder("hyperservo_background_photos");
  std::filesystem::create_directories(dir / "Red/contents/images");
  RgbImage red;
  red.width = 1200, red.height = 700;
  red.data.resize(static_cast<std::size_t>(red.width) * red.height * 3);
  for (std::size_t i = 0; i < red.data.size(); i += 3) red.data[i] = 230, red.data[i + 1] = 20, red.data[i + 2] = 20;
  saveImage(red, (dir / "Red/contents/images/1200x700.png").string());
  const std::vector<std::string> files = listImageFilesRecursively(dir.string(), "--background-photos");
  ASSERT_EQ(files.size(), 1u);
  const BackgroundPhotos photos(files);
  EXPECT_EQ(photos.size(), 1u);

  // The image's corner (outside the object's widened hull) is red where a
  // photo replaced the background: in about a quarter of the samples (half
  // are replaced, half of those by a photo), and never without photos.
  auto redCorners = [](const BackgroundPhotos* with) {
    SeededRandom random(11);
    const ObserverSample original = squareSample();
    int red = 0;
    for (int i = 0; i < 200; ++i) {
      const ObserverSample a = augmentSample(original, random, with);
      const cv::Scalar corner = cv::mean(a.image(cv::Rect(0, 0, 30, 30)));
      if (corner[0] > 120 && corner[1] < 70 && corner[2] < 70) ++red;
    }
    return red;
  };
  const int withPhotos = redCorners(&photos);
  EXPECT_GT(withPhotos, 25);
  EXPECT_LT(withPhotos, 80);
  EXPECT_LT(redCorners(nullptr), 10);

  // A photo that cannot be read is named.
  std::ofstream(dir / "broken.jpg") << "not a jpeg";
  try {
    BackgroundPhotos broken(std::vector<std::string>{(dir / "broken.jpg").string()});
    FAIL() << "a broken photo was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.jpg"), std::string::npos) << e.what();
  }
  EXPECT_THROW(listImageFilesRecursively((dir / "Red/metadata").string(), "--background-photos"), InputError);
}

}  // namespace
}  // namespace hyperservo
