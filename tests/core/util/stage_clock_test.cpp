// stage_clock.cpp: wall time per named stage, kept only while enabled, and
// the Stopwatch the trainers time their phases with.
#include "util/stage_clock.h"

#include <gtest/gtest.h>

#include <thread>

namespace hyperservo {
namespace {

TEST(StageClock, TimersAddUpPerStageOnlyWhileEnabled) {
  StageClock::reset();
  StageClock::enable(false);
  { StageTimer t("off"); }
  EXPECT_EQ(StageClock::totals().count("off"), 0u);
  StageClock::enable(true);
  for (int i = 0; i < 3; ++i) {
    StageTimer t("render");
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  StageClock::add("render", 1.0);
  StageClock::enable(false);
  const auto totals = StageClock::totals();
  ASSERT_EQ(totals.count("render"), 1u);
  EXPECT_EQ(totals.at("render").calls, 4);
  EXPECT_GE(totals.at("render").seconds, 1.006);
  StageClock::reset();
  EXPECT_TRUE(StageClock::totals().empty());
}

TEST(Stopwatch, CountsFromItsStartAndAgainFromARestart) {
  Stopwatch watch;
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const double first = watch.seconds();
  EXPECT_GE(first, 0.02);
  watch.restart();
  EXPECT_LT(watch.seconds(), first);
}

}  // namespace
}  // namespace hyperservo
