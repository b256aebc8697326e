// Camera files of OpenCV, ROS and ViSP: read as those tools write them,
// written so that they read back, and refused by name when a field is wrong.
#include "geometry/camera_files.h"

#include "scratch_folder.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

// Made once per process: scratchFolder empties the folder it names.
fs::path scratch() {
  static const fs::path dir = [] {
    const fs::path d = test_support::scratchFolder("hyperservo_camera_files");
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

fs::path write(const std::string& name, const std::string& text) {
  const fs::path p = scratch() / name;
  std::ofstream(p) << text;
  return p;
}

std::string readText(const fs::path& file) {
  std::ifstream in(file);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string errorOf(const fs::path& file) {
  try {
    loadCameraFile(file.string());
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

CameraModel calibrated() {
  CameraModel c;
  c.width = 1280, c.height = 720, c.fx = 912.5, c.fy = 910.25, c.cx = 641.5, c.cy = 362.75;
  c.distortion = {-0.12, 0.05, 0.001, -0.002, 0.01};
  return c;
}

void expectSame(const CameraModel& a, const CameraModel& b, bool distortion = true) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_DOUBLE_EQ(a.fx, b.fx);
  EXPECT_DOUBLE_EQ(a.fy, b.fy);
  EXPECT_DOUBLE_EQ(a.cx, b.cx);
  EXPECT_DOUBLE_EQ(a.cy, b.cy);
  if (distortion)
    for (std::size_t i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(a.distortion[i], b.distortion[i]) << i;
}

TEST(CameraFiles, ARosCameraInfoAsCameraCalibrationWritesIt) {
  const fs::path file = write("head_camera.yaml", R"(image_width: 640
image_height: 480
camera_name: head_camera
camera_matrix:
  rows: 3
  cols: 3
  data: [612.3, 0, 318.9,
         0, 611.8, 241.2, 0, 0, 1]
# distortion_model: equidistant   (a comment, not the model)
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.101, -0.23, 0.0011, -0.0007, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [612.3, 0, 318.9, 0, 0, 611.8, 241.2, 0, 0, 0, 1, 0]
)");
  const CameraModel c = CameraModel::load(file.string());  // every --camera flag reads it
  EXPECT_EQ(c.width, 640);
  EXPECT_DOUBLE_EQ(c.fx, 612.3);
  EXPECT_DOUBLE_EQ(c.fy, 611.8);
  EXPECT_DOUBLE_EQ(c.cx, 318.9);
  EXPECT_DOUBLE_EQ(c.cy, 241.2);
  EXPECT_DOUBLE_EQ(c.distortion[0], 0.101);
  EXPECT_DOUBLE_EQ(c.distortion[3], -0.0007);
}

TEST(CameraFiles, AnOpenCvCalibrationAsItsSampleWritesIt) {
  const fs::path yaml = write("out_camera_data.yml", R"(%YAML:1.0
---
calibration_time: "Thu 17 Dec 2026"
image_width: 800
image_height: 600
board_width: 9
board_height: 6
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 700.5, 0., 401.25, 0., 699.75, 298.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.2, 0.1, 0., 0., -0.01 ]
avg_reprojection_error: 0.21
)");
  const CameraModel c = loadCameraFile(yaml.string());
  EXPECT_EQ(c.width, 800);
  EXPECT_EQ(c.height, 600);
  EXPECT_DOUBLE_EQ(c.fx, 700.5);
  EXPECT_DOUBLE_EQ(c.cy, 298.5);
  EXPECT_DOUBLE_EQ(c.distortion[4], -0.01);
}

TEST(CameraFiles, AVispCameraAsVpXmlParserCameraWritesIt) {
  const fs::path file = write("camera.xml", R"(<?xml version="1.0"?>
<root>
  <camera>
    <name>Camera</name>
    <image_width>640</image_width>
    <image_height>480</image_height>
    <model>
      <type>perspectiveProjWithoutDistortion</type>
      <px>600.4</px>
      <py>600.1</py>
      <u0>320.5</u0>
      <v0>240.2</v0>
    </model>
    <model>
      <type>perspectiveProjWithDistortion</type>
      <px>601.0</px>
      <py>600.9</py>
      <u0>321.5</u0>
      <v0>239.8</v0>
      <kud>-0.19</kud>
      <kdu>0.2</kdu>
    </model>
  </camera>
</root>
)");
  const CameraModel c = loadCameraFile(file.string());
  EXPECT_DOUBLE_EQ(c.fx, 601.0);  // the model with distortion, whose kud is OpenCV's k1
  EXPECT_DOUBLE_EQ(c.cy, 239.8);
  EXPECT_DOUBLE_EQ(c.distortion[0], -0.19);
  EXPECT_DOUBLE_EQ(c.distortion[1], 0.0);
}

TEST(CameraFiles, EveryFormatReadsBackWhatItWrote) {
  const CameraModel camera = calibrated();
  for (const auto& [name, format] :
       std::vector<std::pair<std::string, CameraFormat>>{{"a.json", CameraFormat::Json},
                                                         {"a.yml", CameraFormat::OpenCvYaml},
                                                         {"a.xml", CameraFormat::OpenCvXml},
                                                         {"ros.yaml", CameraFormat::Ros},
                                                         {"visp.xml", CameraFormat::Visp}}) {
    const fs::path file = scratch() / name;
    const std::vector<std::string> dropped = saveCameraFile(camera, file.string(), format);
    const std::string text = readText(file);
    EXPECT_EQ(detectCameraFormat(file.string(), text), format) << name;
    const CameraModel back = loadCameraFile(file.string());
    SCOPED_TRACE(name);
    if (format == CameraFormat::Visp) {
      // One radial coefficient only, and the writer says what it left out.
      expectSame(back, camera, false);
      EXPECT_DOUBLE_EQ(back.distortion[0], camera.distortion[0]);
      ASSERT_EQ(dropped.size(), 1u);
      EXPECT_NE(dropped[0].find("k2, p1, p2 and k3"), std::string::npos);
    } else {
      expectSame(back, camera);
      EXPECT_TRUE(dropped.empty());
    }
  }
}

TEST(CameraFiles, BadFilesAreRefusedWithTheFieldNamed) {
  EXPECT_NE(errorOf(write("no_k.yaml", "image_width: 640\nimage_height: 480\n"))
                .find("no_k.yaml: camera_matrix: missing field"),
            std::string::npos);
  EXPECT_NE(
      errorOf(write("short_k.yaml",
                    "image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 2]\n"))
          .find("camera_matrix.data: expected 9 numbers, got 3"),
      std::string::npos);
  EXPECT_NE(
      errorOf(write("fisheye.yaml",
                    "image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n"
                    "distortion_model: equidistant\n"))
          .find("distortion_model: \"equidistant\" is not supported"),
      std::string::npos);
  EXPECT_NE(
      errorOf(write("zero_f.yaml",
                    "image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [0, 0, 320, 0, 500, 240, 0, 0, 1]\n"))
          .find("fx: expected a positive focal length"),
      std::string::npos);
  EXPECT_NE(errorOf(write("no_size.yml",
                          "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                          "   data: [ 700., 0., 400., 0., 700., 300., 0., 0., 1. ]\n"))
                .find("image_width: missing field"),
            std::string::npos);
  EXPECT_NE(errorOf(write("v.xml",
                          "<root><camera><image_width>640</image_width><image_height>480</image_height><model>"
                          "<type>perspectiveProjWithoutDistortion</type><px>six hundred</px><py>600</py><u0>320</u0>"
                          "<v0>240</v0></model></camera></root>"))
                .find("v.xml: px: expected a number, got \"six hundred\""),
            std::string::npos);
  EXPECT_NE(errorOf(scratch() / "missing.yaml").find("cannot open"), std::string::npos);
}

}  // namespace
}  // namespace hyperservo
