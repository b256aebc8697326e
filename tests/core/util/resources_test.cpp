// resources.cpp: the shipped resources are found, or where $HYPERSERVO_RESOURCES says.
#include "util/resources.h"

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

}  // namespace
}  // namespace hyperservo
