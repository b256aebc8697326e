// progress.cpp: the --progress modes by name, JSON lines on stdout for the
// workbench (and nothing else there), and the last word: done exits 0,
// stopped 130.
#include "progress.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>

#include "util/errors.h"

namespace hyperservo::cli {
namespace {

std::vector<nlohmann::json> jsonLines(const std::string& text) {
  std::vector<nlohmann::json> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(nlohmann::json::parse(line));
  return lines;
}

TEST(Progress, ModesByNameAndAnUnknownOneNamed) {
  EXPECT_EQ(parseProgressMode("jsonl"), ProgressMode::JsonLines);
  EXPECT_EQ(parseProgressMode("bar"), ProgressMode::Auto);
  EXPECT_EQ(parseProgressMode("none"), ProgressMode::None);
  try {
    parseProgressMode("verbose");
    FAIL() << "an unknown mode was accepted";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("--progress: expected jsonl, bar or none, got \"verbose\""),
              std::string::npos);
  }
}

TEST(Progress, JsonLinesModeWritesOneObjectPerLineAndConcludes) {
  testing::internal::CaptureStdout();
  int code = -1;
  {
    ProgressReporter progress(ProgressMode::JsonLines, "eval");
    progress.update(1, 4, 10);
    progress.event({{"event", "episode"}, {"index", 0}});
    progress.line("an epoch's losses, for people");
    code = progress.conclude({{"successes", 3}}, false);
    progress.finish();
  }
  const std::vector<nlohmann::json> lines = jsonLines(testing::internal::GetCapturedStdout());
  EXPECT_EQ(code, 0);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back().at("event"), "done");
  EXPECT_EQ(lines.back().at("successes"), 3);
  bool episode = false;
  for (const nlohmann::json& line : lines) episode = episode || line.value("event", "") == "episode";
  EXPECT_TRUE(episode);
}

TEST(Progress, AStoppedRunExits130AndSaysSo) {
  testing::internal::CaptureStdout();
  int code = -1;
  {
    ProgressReporter progress(ProgressMode::JsonLines, "train");
    code = progress.conclude({{"epochs", 2}}, true);
  }
  const std::vector<nlohmann::json> lines = jsonLines(testing::internal::GetCapturedStdout());
  EXPECT_EQ(code, 130);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back().at("event"), "stopped");
}

TEST(Progress, NoneModeWritesNoJsonLines) {
  testing::internal::CaptureStdout();
  {
    ProgressReporter progress(ProgressMode::None, "render");
    progress.update(2, 2);
    progress.event({{"event", "image"}});
    progress.finish();
  }
  EXPECT_EQ(testing::internal::GetCapturedStdout(), "");
}

}  // namespace
}  // namespace hyperservo::cli
