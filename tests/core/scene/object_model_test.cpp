// object_model.cpp: the built-in objects, a user's file, keypoint colours and
// every kind of bad file.
#include "scene/object_model.h"

#include "util/errors.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

std::string writeTemp(const std::string& text) {
  // One file per process: CTest runs this file's tests side by side.
  const auto path =
      std::filesystem::temp_directory_path() / ("hyperservo_object_bad_" + std::to_string(::getpid()) + ".json");
  std::ofstream(path) << text;
  return path.string();
}

// The message of loading `text` as an object file ("" when it loads).
std::string errorOf(const std::string& text) {
  const std::string file = writeTemp(text);
  try {
    ObjectModel::load(file);
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(file), std::string::npos) << "message must name the file: " << message;
    return message;
  }
  return "";
}

const char* kGood = R"({"name": "tri", "keypoints": [
  {"name": "a", "position": [0, 0, 0], "color": "#ff0000"},
  {"name": "b", "position": [0.05, 0, 0], "color": "#00ff00"},
  {"name": "c", "position": [0, 0.05, 0.01], "color": "#0000ff"}]})";

TEST(ObjectModel, BuiltInsCarryThePapersCoordinates) {
  const ObjectModel tag = ObjectModel::loadByNameOrPath("apriltag");
  ASSERT_EQ(tag.size(), 4u);
  EXPECT_EQ(tag.keypoints[0].position, Eigen::Vector3d(-0.03, -0.03, 0));
  EXPECT_EQ(tag.keypoints[2].position, Eigen::Vector3d(0.03, 0.03, 0));
  EXPECT_EQ(tag.appearance.at("family"), "tag36h11");
  EXPECT_NEAR(tag.centroid().norm(), 0.0, 1e-15);

  const ObjectModel port = ObjectModel::loadByNameOrPath("charging_port");
  ASSERT_EQ(port.size(), 5u);
  EXPECT_EQ(port.keypoints[2].position, Eigen::Vector3d(0.0325, 0, 0));
  EXPECT_EQ(port.keypoints[3].position, Eigen::Vector3d(0.075, -0.015, 0));
  EXPECT_EQ(port.keypoints[4].position, Eigen::Vector3d(0.024, -0.015, 0));

  const ObjectModel horse = ObjectModel::loadByNameOrPath("toy_horse");
  ASSERT_EQ(horse.size(), 4u);
  EXPECT_EQ(horse.keypoints[0].position, Eigen::Vector3d(0.032, 0.003, 0.025));
  EXPECT_EQ(horse.keypoints[2].position, Eigen::Vector3d(0.114, 0.085, 0.035));
  EXPECT_EQ(horse.keypoints[3].position, Eigen::Vector3d(0.041, 0.068, 0.023));
}

TEST(ObjectModel, LoadsAUsersFileByPath) {
  const ObjectModel m = ObjectModel::loadByNameOrPath(writeTemp(kGood));
  EXPECT_EQ(m.name, "tri");
  EXPECT_EQ(m.size(), 3u);
  EXPECT_EQ(m.keypoints[1].color, "#00ff00");
  // Default collision box: the keypoints' box, padded, resting on the table.
  EXPECT_DOUBLE_EQ(m.collisionMin.z(), 0.0);
  EXPECT_GT(m.collisionMax.x(), 0.05);
}

TEST(ObjectModel, AKeypointWithoutAColourGetsOneOfTheLabelersPalette) {
  const ObjectModel m = ObjectModel::loadByNameOrPath(writeTemp(R"({"name": "plain", "keypoints": [
      {"name": "a", "position": [0, 0, 0]},
      {"name": "b", "position": [0.05, 0, 0], "color": "#00ff00"},
      {"name": "c", "position": [0, 0.05, 0]}]})"));
  EXPECT_EQ(m.keypoints[0].color, defaultKeypointColor(0));
  EXPECT_EQ(m.keypoints[1].color, "#00ff00");
  EXPECT_EQ(m.keypoints[2].color, defaultKeypointColor(2));
  EXPECT_NE(defaultKeypointColor(0), defaultKeypointColor(2));
  // Written back with the colours it was given, so the file reads the same next time.
  EXPECT_EQ(m.toJson()["keypoints"][2]["color"], defaultKeypointColor(2));
}

TEST(ObjectModel, UnknownNameSaysWhatIsBuiltIn) {
  try {
    ObjectModel::loadByNameOrPath("teapot");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("apriltag, charging_port, toy_horse, water_cup"), std::string::npos);
  }
}

TEST(ObjectModel, EveryKindOfBadFileGetsItsError) {
  EXPECT_EQ(errorOf(kGood), "");
  EXPECT_NE(errorOf("{\"name\": ").find("not valid JSON"), std::string::npos);
  EXPECT_NE(errorOf("[1, 2]").find("expected an object"), std::string::npos);
  EXPECT_NE(errorOf(R"({"keypoints": []})").find("name: missing field"), std::string::npos);
  EXPECT_NE(errorOf(R"({"name": 3, "keypoints": []})").find("name: expected a string"), std::string::npos);
  EXPECT_NE(errorOf(R"({"name": "x"})").find("keypoints: missing field"), std::string::npos);
  EXPECT_NE(errorOf(R"({"name": "x", "keypoints": {}})").find("keypoints: expected an array"), std::string::npos);
  EXPECT_NE(errorOf(R"({"name": "x", "keypoints": [
      {"name": "a", "position": [0, 0, 0], "color": "#ff0000"},
      {"name": "b", "position": [1, 0, 0], "color": "#ff0000"}]})")
                .find("at least 3 keypoints, got 2"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"name": "x", "keypoints": [
      {"name": "a", "position": [0, 0, 0], "color": "#ff0000"},
      {"name": "b", "position": [1, 0], "color": "#ff0000"},
      {"name": "c", "position": [0, 1, 0], "color": "#ff0000"}]})")
                .find("keypoints[1].position: expected 3 numbers, got 2"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"name": "x", "keypoints": [
      {"name": "a", "position": [0, 0, 0], "color": "#ff0000"},
      {"name": "b", "position": [1, "0", 0], "color": "#ff0000"},
      {"name": "c", "position": [0, 1, 0], "color": "#ff0000"}]})")
                .find("keypoints[1].position[1]: expected a number, got string"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"name": "x", "keypoints": [
      {"name": "a", "position": [0, 0, 0], "color": "#ff0000"},
      {"name": "b", "position": [1, 0, 1e400], "color": "#ff0000"},
      {"name": "c", "position": [0, 1, 0], "color": "#ff0000"}]})")
                .find("keypoints[1].position[2]: expected a finite number"),
            std::string::npos);
  // NaN is not JSON; a file that writes it anyway is refused as not JSON.
  EXPECT_NE(errorOf(R"({"name": "x", "keypoints": [
      {"name": "a", "position": [NaN, 0, 0], "color": "#ff0000"}]})")
                .find("not valid JSON"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"name": "x", "keypoints": [
      {"name": "a", "position": [0, 0, 0], "color": "#ff0000"},
      {"name": "a", "position": [1, 0, 0], "color": "#ff0000"},
      {"name": "c", "position": [0, 1, 0], "color": "#ff0000"}]})")
                .find("keypoints[1].name: duplicate keypoint name \"a\""),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"name": "x", "keypoints": [
      {"name": "a", "position": [0, 0, 0], "color": "red"},
      {"name": "b", "position": [1, 0, 0], "color": "#ff0000"},
      {"name": "c", "position": [0, 1, 0], "color": "#ff0000"}]})")
                .find("keypoints[0].color: expected \"#rrggbb\""),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"name": "x", "keypoints": [
      {"name": "a", "position": [0, 0, 0], "color": "#ff0000"},
      {"name": "b", "position": [1, 0, 0], "color": "#ff0000"},
      {"name": "c", "position": [2, 0, 0], "color": "#ff0000"}]})")
                .find("all lie on one line"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"name": "x", "appearance": 5, "keypoints": [
      {"name": "a", "position": [0, 0, 0], "color": "#ff0000"},
      {"name": "b", "position": [1, 0, 0], "color": "#ff0000"},
      {"name": "c", "position": [0, 1, 0], "color": "#ff0000"}]})")
                .find("appearance: expected an object"),
            std::string::npos);
  EXPECT_THROW(ObjectModel::load("/nonexistent/object.json"), InputError);
}

}  // namespace
}  // namespace hyperservo
