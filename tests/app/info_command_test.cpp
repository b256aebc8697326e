// `hyperservo info` as a user runs it: what a model file holds.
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

TEST(InfoCommand, DescribesTheShippedObserver) {
  const CommandResult r =
      hyperservo(std::string("info ") + HYPERSERVO_SOURCE_DIR + "/resources/models/apriltag_observer.hsm");
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("light backbone"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("hyperservo train observer"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("corner_1 corner_2 corner_3 corner_4"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace hyperservo::cli_test
