// observer_rules.cpp: rule files read field by field, bad ones named.
#include "observe/observer_rules.h"

#include "data/synthetic_dataset.h"
#include "observe/heatmap_decoding.h"
#include "observe/neural_observer.h"
#include "render/renderer.h"
#include "scene/episode_sampler.h"
#include "scratch_folder.h"
#include "train/observer_trainer.h"
#include "util/errors.h"

#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>

namespace hyperservo {
namespace {

namespace fs = std::filesystem;

using test_support::scratchFolder;

TEST(ObserverRules, BadFilesAreNamedFieldByField) {
  auto message = [](const std::string& text) {
    const auto file = std::filesystem::temp_directory_path() / "hyperservo_bad_rules.json";
    std::ofstream(file) << text;
    try {
      ObserverRules::load(file.string());
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(R"({"tracking_radius": 30})").find("tracking_radius: unknown observer rule"), std::string::npos);
  EXPECT_NE(message(R"({"minimum_peak": 2})").find("minimum_peak: must be in [0, 1.0]"), std::string::npos);
  EXPECT_NE(message(R"({"search_peak": "low"})").find("search_peak: expected a number"), std::string::npos);
  EXPECT_NE(message(R"({"visible_peak": -0.5})").find("visible_peak: must be in [0, 1.0]"), std::string::npos);
  // What the model file records is not the rules file's to set.
  EXPECT_NE(message(R"({"learnt_occluded_peak": 0.4})").find("unknown observer rule"), std::string::npos);
  // Every rule round-trips through its file.
  ObserverRules changed;
  changed.completionRadiusPx = 20.0;
  const auto file = std::filesystem::temp_directory_path() / "hyperservo_rules_back.json";
  std::ofstream(file) << changed.toJson().dump();
  EXPECT_DOUBLE_EQ(ObserverRules::load(file.string()).completionRadiusPx, 20.0);
}

}  // namespace
}  // namespace hyperservo
