// protocol.cpp: the paper's simulation and real-robot presets, files that
// override fields, bad fields named, the workspace.
#include "scene/protocol.h"

#include "util/errors.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

std::string writeTemp(const std::string& text) {
  // One file per test: ctest runs the tests of this file side by side.
  const auto path =
      std::filesystem::temp_directory_path() /
      ("hyperservo_protocol_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + ".json");
  std::ofstream(path) << text;
  return path.string();
}

TEST(Protocol, DefaultsAreThePapersSimulationValues) {
  const ProtocolConfig p = ProtocolConfig::simulation();
  EXPECT_DOUBLE_EQ(p.velocityLimit, 0.15);
  EXPECT_DOUBLE_EQ(p.keypointTolerancePx, 10.0);
  EXPECT_EQ(p.maxSteps, 600);
  EXPECT_DOUBLE_EQ(p.rotationToleranceRad, M_PI / 36.0);
  EXPECT_DOUBLE_EQ(p.translationToleranceCm, 0.866);
  EXPECT_DOUBLE_EQ(p.stepSeconds, 0.1);
  EXPECT_DOUBLE_EQ(p.desiredZ, 0.15);
  EXPECT_DOUBLE_EQ(p.initialXY, 0.10);
}

TEST(Protocol, RealRobotThresholds) {
  const ProtocolConfig p = ProtocolConfig::loadByNameOrPath("real");
  EXPECT_EQ(p.maxSteps, 200);
  EXPECT_DOUBLE_EQ(p.translationToleranceCm, 1.732);
  EXPECT_DOUBLE_EQ(p.rotationToleranceRad, M_PI / 36.0);
  EXPECT_DOUBLE_EQ(p.keypointTolerancePx, 10.0);
}

TEST(Protocol, PaperRealIsTheRealThresholdsOnShortEpisodesJudgedByWhatIsObserved) {
  const ProtocolConfig p = ProtocolConfig::loadByNameOrPath("paper-real");
  EXPECT_EQ(p.maxSteps, 200);
  EXPECT_DOUBLE_EQ(p.translationToleranceCm, 1.732);
  EXPECT_DOUBLE_EQ(p.keypointTolerancePx, 10.0);
  EXPECT_TRUE(p.convergeOnObserved);
  EXPECT_LT(p.initialRollOffsetRad, M_PI);
  EXPECT_FALSE(ProtocolConfig::simulation().convergeOnObserved);
  EXPECT_DOUBLE_EQ(ProtocolConfig::simulation().initialRollOffsetRad, M_PI);
  // A file's preset and its fields: paper-real with a longer budget.
  const ProtocolConfig longer =
      ProtocolConfig::load(writeTemp(R"({"preset": "paper-real", "max_steps": 600, "converge_on_observed": false})"));
  EXPECT_EQ(longer.maxSteps, 600);
  EXPECT_FALSE(longer.convergeOnObserved);
  EXPECT_DOUBLE_EQ(longer.initialXY, p.initialXY);
  const ProtocolConfig back = ProtocolConfig::load(writeTemp(p.toJson()));
  EXPECT_TRUE(back.convergeOnObserved);
  EXPECT_DOUBLE_EQ(back.initialRollOffsetRad, p.initialRollOffsetRad);
}

TEST(Protocol, FileOverridesFieldsAndRoundTrips) {
  const ProtocolConfig p = ProtocolConfig::load(writeTemp(R"({"max_steps": 300, "velocity_limit": 0.1})"));
  EXPECT_EQ(p.maxSteps, 300);
  EXPECT_DOUBLE_EQ(p.velocityLimit, 0.1);
  EXPECT_DOUBLE_EQ(p.keypointTolerancePx, 10.0);
  const ProtocolConfig back = ProtocolConfig::load(writeTemp(p.toJson()));
  EXPECT_EQ(back.maxSteps, 300);
  EXPECT_DOUBLE_EQ(back.workspaceZMax, 0.60);
  const ProtocolConfig realBased = ProtocolConfig::load(writeTemp(R"({"preset": "real", "max_steps": 250})"));
  EXPECT_EQ(realBased.maxSteps, 250);
  EXPECT_DOUBLE_EQ(realBased.translationToleranceCm, 1.732);
}

TEST(Protocol, BadFieldsAreNamed) {
  auto message = [](const std::string& text) {
    try {
      ProtocolConfig::load(writeTemp(text));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(R"({"max_step": 3})").find("max_step: unknown protocol field"), std::string::npos);
  EXPECT_NE(message(R"({"max_steps": 2.5})").find("max_steps: expected a whole number"), std::string::npos);
  EXPECT_NE(message(R"({"velocity_limit": "fast"})").find("velocity_limit: expected a number"), std::string::npos);
  EXPECT_NE(message(R"({"step_s": 0})").find("step_s: must be positive"), std::string::npos);
  EXPECT_NE(message(R"({"workspace_z_min_m": 0.7})").find("workspace_z_min_m"), std::string::npos);
  EXPECT_NE(message(R"({"preset": "rea1"})").find("preset: unknown preset 'rea1'"), std::string::npos);
  EXPECT_NE(message(R"({"converge_on_observed": 1})").find("converge_on_observed: expected true or false"),
            std::string::npos);
  EXPECT_NE(message(R"({"initial_roll_offset_rad": 4})").find("initial_roll_offset_rad: must be at most pi"),
            std::string::npos);
}

TEST(Protocol, Workspace) {
  const ProtocolConfig p = ProtocolConfig::simulation();
  EXPECT_TRUE(p.insideWorkspace({0.0, 0.0, 0.3}));
  EXPECT_TRUE(p.insideWorkspace({0.35, -0.35, 0.03}));
  EXPECT_FALSE(p.insideWorkspace({0.36, 0.0, 0.3}));
  EXPECT_FALSE(p.insideWorkspace({0.0, 0.0, 0.02}));
  EXPECT_FALSE(p.insideWorkspace({0.0, 0.0, 0.61}));
}

}  // namespace
}  // namespace hyperservo
