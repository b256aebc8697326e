// build_info.cpp: the build knows its version and the commit it was built from.
#include "util/build_info.h"

#include <gtest/gtest.h>

#include <string>

namespace hyperservo {
namespace {

TEST(BuildInfo, TheVersionAndCommitAreRecorded) {
  EXPECT_STREQ(projectVersion(), "0.1.0");
  EXPECT_GT(std::string(sourceCommit()).size(), 0u);
  const nlohmann::json info = buildInfoJson();
  EXPECT_EQ(info["version"], projectVersion());
  EXPECT_EQ(info["commit"], sourceCommit());
}

}  // namespace
}  // namespace hyperservo
