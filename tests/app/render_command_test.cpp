// `hyperservo render` as a user runs it: images, COCO labels and poses, views over the faces asked for.
#include "cli_runner.h"
#include "scratch_folder.h"

#include "data/annotations.h"
#include "scene/object_model.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <fstream>
#include <utility>
#include <vector>

namespace hyperservo::cli_test {
namespace {

namespace fs = std::filesystem;

using test_support::scratchFolder;

TEST(RenderCommand, WritesImagesCocoAndPoses) {
  const fs::path out = scratchFolder("hyperservo_render");
  const CommandResult r =
      hyperservo("render --object apriltag --count 6 --scene unseen --seed 4 --progress none --out " + out.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const AnnotationSet set =
      AnnotationSet::loadCoco((out / "annotations.json").string(), ObjectModel::loadByNameOrPath("apriltag"));
  EXPECT_EQ(set.size(), 6);
  EXPECT_EQ(set.labeledImages(), 6);
  for (int i = 0; i < set.size(); ++i) EXPECT_TRUE(fs::exists(out / "images" / set.image(i).file));
  std::ifstream poses(out / "poses.jsonl");
  int lines = 0;
  for (std::string line; std::getline(poses, line); ++lines) EXPECT_EQ(nlohmann::json::parse(line)["oMc"].size(), 16u);
  EXPECT_EQ(lines, 6);
  EXPECT_TRUE(fs::exists(out / "camera.json"));
}

TEST(RenderCommand, ViewsFromAllRoundOverTheFacesAskedAndClearErrorsForBadOnes) {
  const fs::path out = scratchFolder("hyperservo_render_all_round");
  const CommandResult r = hyperservo(
      "render --object toy_horse --count 4 --scene plain --seed 2 --rest-on -y,-z --view-angles 50:70"
      " --progress none --out " +
      out.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::ifstream poses(out / "poses.jsonl");
  int lines = 0;
  for (std::string line; std::getline(poses, line); ++lines) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j["resting_face"].size(), 3u);
    // Off the normal of the table under that face, measured to the centroid (the camera looks within 2 cm of it).
    EXPECT_GT(j["off_table_normal_deg"].get<double>(), 40.0);
    EXPECT_LT(j["off_table_normal_deg"].get<double>(), 80.0);
  }
  EXPECT_EQ(lines, 4);
  for (const auto& [flags, named] : std::vector<std::pair<std::string, std::string>>{
           {"--view-angles 70", "--view-angles: expected MIN:MAX"},
           {"--view-angles 10:95", "--view-angles: expected MIN:MAX"},
           {"--view-angles a:20", "--view-angles: expected MIN:MAX"},
           {"--rest-on -y,up", "--rest-on: expected a list of -z, +z, -y, +y, -x, +x"},
           {"--rest-on -y", "--rest-on -y needs --view-angles MIN:MAX"}}) {
    const fs::path bad = scratchFolder("hyperservo_render_bad");
    const CommandResult e =
        hyperservo("render --object toy_horse --count 1 --progress none " + flags + " --out " + bad.string());
    EXPECT_EQ(e.exitCode, 2) << flags;
    EXPECT_NE(e.err.find(named), std::string::npos) << e.err;
    EXPECT_FALSE(fs::exists(bad / "annotations.json")) << flags;
  }
}

}  // namespace
}  // namespace hyperservo::cli_test
