// camera_source.cpp: image folders, video files, wrong-sized frames and bad specs.
#include "robot/camera_source.h"

#include "scratch_folder.h"
#include "util/errors.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <gtest/gtest.h>

#include <fstream>

namespace hyperservo {
namespace {

cv::Mat frameWithValue(int value, int width = 640, int height = 480) {
  return cv::Mat(height, width, CV_8UC3, cv::Scalar(value, value / 2, 255 - value));
}

TEST(CameraSource, ImageFolderInNameOrderThenEnds) {
  const auto dir = test_support::scratchFolder("camera_folder");
  std::filesystem::create_directories(dir);
  cv::imwrite((dir / "b.png").string(), frameWithValue(20));
  cv::imwrite((dir / "a.png").string(), frameWithValue(200));
  std::ofstream(dir / "notes.txt") << "not an image";
  auto source = makeCameraSource("folder:" + dir.string(), CameraModel::defaultCamera());
  const auto first = source->grab();
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->data[2], 200);  // a.png first; BGR (200, 100, 55) read as RGB: blue is the third byte
  const auto second = source->grab();
  ASSERT_TRUE(second.has_value());
  EXPECT_EQ(second->data[2], 20);
  EXPECT_FALSE(source->grab().has_value());
}

TEST(CameraSource, AFrameOfTheWrongSizeNamesBothSizes) {
  const auto dir = test_support::scratchFolder("camera_size");
  std::filesystem::create_directories(dir);
  cv::imwrite((dir / "small.png").string(), frameWithValue(50, 320, 240));
  auto source = makeCameraSource("folder:" + dir.string(), CameraModel::defaultCamera());
  try {
    source->grab();
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("320x240"), std::string::npos) << m;
    EXPECT_NE(m.find("640x480"), std::string::npos) << m;
  }
}

TEST(CameraSource, VideoFileFrames) {
  const auto dir = test_support::scratchFolder("camera_video");
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "clip.avi").string();
  {
    cv::VideoWriter writer(file, cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10,
                           cv::Size(640, 480));
    ASSERT_TRUE(writer.isOpened());
    for (int i = 0; i < 3; ++i) writer.write(frameWithValue(60 * i + 30));
  }
  auto source = makeCameraSource("file:" + file, CameraModel::defaultCamera());
  int frames = 0;
  while (auto f = source->grab()) {
    EXPECT_EQ(f->width, 640);
    ++frames;
  }
  EXPECT_EQ(frames, 3);
}

TEST(CameraSource, BadSpecsAreRefused) {
  const CameraModel camera = CameraModel::defaultCamera();
  EXPECT_THROW(makeCameraSource("webcam", camera), InputError);
  EXPECT_THROW(makeCameraSource("v4l2:x", camera), InputError);
  EXPECT_THROW(makeCameraSource("file:/nonexistent.avi", camera), InputError);
  EXPECT_THROW(makeCameraSource("folder:/nonexistent", camera), InputError);
  EXPECT_THROW(makeCameraSource("sim", camera), InputError);  // no robot to ride on
}

}  // namespace
}  // namespace hyperservo
