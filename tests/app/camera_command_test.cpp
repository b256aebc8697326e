// `hyperservo camera convert` as a user runs it: our JSON to ROS, OpenCV and
// ViSP files and back with the same intrinsics; a name that says no format, or
// a file that is not there, refused with its name.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_runner.h"

namespace hyperservo::cli_test {
namespace {

namespace fs = std::filesystem;

const std::string kCamera = std::string(HYPERSERVO_SOURCE_DIR) + "/tests/app/data/camera_320x240.json";

TEST(CameraCommand, ConvertsToEachFormatAndBackWithTheSameIntrinsics) {
  const fs::path dir = fs::temp_directory_path() / ("hyperservo_camera_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const nlohmann::json original = nlohmann::json::parse(readFile(kCamera));
  for (const std::string& target : {"camera_info.yaml", "opencv.yml", "opencv.xml", "visp.xml --format visp"}) {
    const std::string file = (dir / target.substr(0, target.find(' '))).string();
    const std::string flags = target.find(' ') == std::string::npos ? "" : target.substr(target.find(' '));
    const CommandResult there = hyperservo("camera convert " + kCamera + " --out " + file + flags);
    ASSERT_EQ(there.exitCode, 0) << target << ": " << there.err;
    const std::string back = (dir / ("back_" + std::to_string(target.size()) + ".json")).string();
    const CommandResult again = hyperservo("camera convert " + file + " --out " + back);
    ASSERT_EQ(again.exitCode, 0) << target << ": " << again.err;
    const nlohmann::json converted = nlohmann::json::parse(readFile(back));
    for (const char* field : {"width", "height", "fx", "fy", "cx", "cy"})
      EXPECT_NEAR(converted.at(field).get<double>(), original.at(field).get<double>(), 1e-9) << target << " " << field;
    EXPECT_EQ(nlohmann::json::parse(there.out).at("camera"), nlohmann::json::parse(again.out).at("camera")) << target;
  }
  fs::remove_all(dir);
}

TEST(CameraCommand, BadInputIsRefusedWithItsName) {
  expectRefused({
      {"camera convert " + kCamera + " --out /tmp/camera.txt", "--out: /tmp/camera.txt: cannot tell the format"},
      {"camera convert /nonexistent.json --out /tmp/camera.json", "/nonexistent.json: cannot open file"},
      {"camera convert " + kCamera + " --out /tmp/camera.json --format png", "--format"},
      {"camera rotate", "expected convert"},
  });
}

}  // namespace
}  // namespace hyperservo::cli_test
