#pragma once
// Inside a test that expects core to warn: the warnings are collected here
// instead of failing the test (tests/support/strict_test_main.cpp).
//
//   test_support::ExpectedWarnings warnings;
//   ... ;
//   EXPECT_EQ(warnings.seen().size(), 1u);

#include "util/warnings.h"

#include <mutex>
#include <string>
#include <vector>

namespace test_support {

class ExpectedWarnings {
 public:
  ExpectedWarnings()
      : previous_(hyperservo::setWarningSink([this](const std::string& message) {
          std::lock_guard<std::mutex> lock(mutex_);
          seen_.push_back(message);
        })) {}
  ~ExpectedWarnings() { hyperservo::setWarningSink(previous_); }
  ExpectedWarnings(const ExpectedWarnings&) = delete;
  ExpectedWarnings& operator=(const ExpectedWarnings&) = delete;

  std::vector<std::string> seen() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return seen_;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<std::string> seen_;
  hyperservo::WarningSink previous_;
};

}  // namespace test_support
