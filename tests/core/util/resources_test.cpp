// resources.cpp and build_info.cpp: the shipped resources are found (or where
// $HYPERSERVO_RESOURCES says), and the build knows its version and commit.
#include "util/resources.h"
#include "util/build_info.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

namespace hyperservo {
namespace {

TEST(Resources, TheDefaultCameraIsFoundAndTheEnvironmentOverridesTheFolder) {
  EXPECT_TRUE(std::filesystem::exists(resourcePath("cameras/default.json"))) << resourceDir();
  setenv("HYPERSERVO_RESOURCES", "/opt/elsewhere", 1);
  EXPECT_EQ(resourceDir(), "/opt/elsewhere");
  EXPECT_EQ(resourcePath("cameras/default.json"), "/opt/elsewhere/cameras/default.json");
  unsetenv("HYPERSERVO_RESOURCES");
  EXPECT_NE(resourceDir(), "/opt/elsewhere");
}

TEST(BuildInfo, TheVersionAndCommitAreRecorded) {
  EXPECT_STREQ(projectVersion(), "0.1.0");
  EXPECT_GT(std::string(sourceCommit()).size(), 0u);
  const nlohmann::json info = buildInfoJson();
  EXPECT_EQ(info["version"], projectVersion());
  EXPECT_EQ(info["commit"], sourceCommit());
}

}  // namespace
}  // namespace hyperservo
