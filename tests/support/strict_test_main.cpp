// The core suites' main: a test during which core warns fails, as MuJoCo's
// MujocoTest fails one that logs a warning. A test that expects a warning
// collects it with test_support::ExpectedWarnings.
#include "util/warnings.h"

#include <gtest/gtest.h>

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  hyperservo::setWarningSink([](const std::string& message) { ADD_FAILURE() << "core warned: " << message; });
  return RUN_ALL_TESTS();
}
