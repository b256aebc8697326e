// warnings.cpp: one sink for core's warnings, and the suites' strict main
// that fails a test during which core warns.
#include "util/warnings.h"

#include "expected_warnings.h"

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <thread>

namespace hyperservo {
namespace {

TEST(Warnings, AWarningFailsTheTestThatLogsIt) {
  EXPECT_NONFATAL_FAILURE(warn("the camera dropped a frame"), "core warned: the camera dropped a frame");
}

TEST(Warnings, ATestThatExpectsWarningsCollectsThemFromAnyThread) {
  test_support::ExpectedWarnings warnings;
  warn("first");
  std::thread([] { warn("from a worker"); }).join();
  ASSERT_EQ(warnings.seen().size(), 2u);
  EXPECT_EQ(warnings.seen()[0], "first");
  EXPECT_EQ(warnings.seen()[1], "from a worker");
}

TEST(Warnings, SettingASinkGivesBackTheOneItReplaces) {
  std::string got;
  WarningSink previous = setWarningSink([&](const std::string& m) { got = m; });
  warn("to the new sink");
  EXPECT_EQ(got, "to the new sink");
  WarningSink mine = setWarningSink(previous);
  ASSERT_TRUE(mine);
  EXPECT_NONFATAL_FAILURE(warn("after"), "core warned: after");  // the strict sink is back
}

}  // namespace
}  // namespace hyperservo
