// `hyperservo gui --headless --screenshot DIR` works with no display at all.

#include "cli_runner.h"
#include "scratch_folder.h"

#include <gtest/gtest.h>

namespace hyperservo::cli_test {
namespace {

namespace fs = std::filesystem;

bool isPng(const fs::path& p) {
  const std::string bytes = readFile(p);
  return bytes.size() > 10000 && bytes.compare(1, 3, "PNG") == 0;
}

TEST(GuiCommand, HeadlessScreenshotsOfEveryPageOnTheSampleProject) {
  const fs::path dir = test_support::scratchFolder("hyperservo_shots");
  const CommandResult r = hyperservo("gui --headless --screenshot " + dir.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* page : {"annotate", "servo", "train", "robot"})
    EXPECT_TRUE(isPng(dir / (std::string(page) + ".png"))) << page;
}

TEST(GuiCommand, HeadlessScreenshotsOfAGivenProject) {
  const fs::path root = test_support::scratchFolder("hyperservo_shots_project");
  fs::create_directories(root / "p" / "images");
  // A project of the user's own points, written by hand.
  std::ofstream(root / "p" / "project.json") << R"({"format": "hyperservo-project", "version": 1,
    "object": {"name": "bracket", "keypoints": [
      {"name": "a", "position": [0, 0, 0], "color": "#ff0000"},
      {"name": "b", "position": [0.05, 0, 0], "color": "#00ff00"},
      {"name": "c", "position": [0, 0.04, 0.01], "color": "#0000ff"}]},
    "camera": {"width": 640, "height": 480, "fx": 415.7, "fy": 415.7, "cx": 320, "cy": 240}})";
  const CommandResult r =
      hyperservo("gui --headless --screenshot " + (root / "shots").string() + " --project " + (root / "p").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(isPng(root / "shots" / "servo.png"));
  EXPECT_TRUE(fs::exists(root / "p" / "annotations.json"));
}

TEST(GuiCommand, BadArgumentsAndProjectsAreRefused) {
  expectRefused({{"gui --screenshot /tmp/x", "--screenshot: needs --headless"},
                 {"gui --headless", "--headless: needs --screenshot DIR"},
                 {"gui --headless --screenshot /tmp/x --project /nonexistent/p", "not a HyperServo project"},
                 {"gui --bogus", "--bogus"}});
}

TEST(GuiCommand, NoArgumentsWithoutADisplayExplainsWhatToDo) {
  const CommandResult r = hyperservo("");  // DISPLAY is unset under CTest here
  if (const char* d = std::getenv("DISPLAY"); d && *d) GTEST_SKIP() << "a display is available";
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("no display"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace hyperservo::cli_test
